#!/usr/bin/env bash
# FE eigen-solver benchmark (issue 3): faer (examples/fe_bench.rs) and scipy (benches/fe_scipy.py)
# on the same exported matrices, same run, one core each (faer Par::Seq; BLAS threads = 1).
# Usage: benches/fe_bench.sh [OUT_DIR] [bays | suzhou | suzhou-coarse]  (suzhou: the real
# coupled section model of the README field table; default: the 20-bay rails-on-supports model)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-target/fe_bench}"
bays="${2:-20}"
py="${PYTHON:-}"
if [ -z "$py" ]; then
  if [ -x .venv/bin/python ]; then py=.venv/bin/python
  elif [ -x /work/main/.venv/bin/python ]; then py=/work/main/.venv/bin/python
  else py=python3; fi
fi
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
cargo build --release --example fe_bench
./target/release/examples/fe_bench "$out" "$bays"
"$py" benches/fe_scipy.py "$out"
