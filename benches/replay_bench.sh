#!/usr/bin/env bash
# Replay throughput benchmark (issue: replay spine, item 10). In one run, on the same simulated
# 3-minute bag (2 axle-box sensors, 20.48 kHz, 2048-sample chunks), times
#   (a) the Python baseline a user would write (benches/baseline_replay.py:
#       mcap-ros2-support reader + scipy.signal.welch per section, time and distance domain),
#   (b) just decompressing the file (examples/decompress_only.rs, the mcap crate),
#   (c) `corrmon replay` (everything: CRC-checked ingest, CDR decode, passages, both spectra,
#       peaks, roughness, signatures, judgement, run.mcap with inputs and outputs, JSONL),
#   (d) `corrmon replay --no-record` (the same without writing run.mcap),
#   (e) the default path: `corrmon replay --no-record` with `--modes auto` (the default) and every
#       FE mode table already in the cache (out/bench/fe-cache, warmed first by `corrmon modes`:
#       about 2 min once for the default mesh; FE_MESH=coarse uses the coarse mesh), against (d),
# best of N runs each (Python: best of 2), and prints the ratios; in brackets the median CPU
# time (user + system) of the runs, steadier than wall time on a shared machine. Needs the venv of
# tests/all.sh (.venv). Usage: [FE_MESH=coarse] bash benches/replay_bench.sh [N]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
N=${1:-3}
PY=${PYTHON:-.venv/bin/python}
cargo build --release --quiet --bin corrmon --example decompress_only
mkdir -p out/bench
BAG=out/bench/three_minutes.mcap
LINE=bags/demo_line.yaml
CACHE=out/bench/fe-cache
MESH_ARGS=()
[ "${FE_MESH:-default}" = coarse ] && MESH_ARGS=(--mesh coarse)
[ -s "$BAG" ] || ./target/release/corrmon simulate --line "$LINE" --scenario tests/data/scenarios/three_minutes.yaml --out "$BAG" >/dev/null
best() { # "best-wall median-cpu" (s) of $1 runs of the remaining command; CPU = user + system
    local n=$1; shift
    python3 - "$n" "$@" <<'PYEOF'
import os, statistics, subprocess, sys, time
n, cmd = int(sys.argv[1]), sys.argv[2:]
walls, cpus = [], []
for _ in range(n):
    r0 = os.times()
    t0 = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    walls.append(time.perf_counter() - t0)
    r1 = os.times()
    cpus.append(r1.children_user - r0.children_user + r1.children_system - r0.children_system)
print(min(walls), statistics.median(cpus))
PYEOF
}
dec=$(best "$N" ./target/release/examples/decompress_only "$BAG")
rep=$(best "$N" ./target/release/corrmon replay "$BAG" --line "$LINE" --out out/bench/replay --quiet --modes off)
norec=$(best "$N" ./target/release/corrmon replay "$BAG" --line "$LINE" --out out/bench/replay-norec --quiet --no-record --modes off)
# Warm the FE cache (a no-op once every table is in it), then the default path.
./target/release/corrmon modes --line "$LINE" --cache "$CACHE" "${MESH_ARGS[@]}" >/dev/null
auto=$(best "$N" ./target/release/corrmon replay "$BAG" --line "$LINE" --out out/bench/replay-auto --quiet --no-record --cache "$CACHE" "${MESH_ARGS[@]}")
py=$(best 2 "$PY" benches/baseline_replay.py "$BAG" "$LINE")
size=$(stat -c %s "$BAG")
python3 - $dec $rep $norec $auto $py "$size" "${FE_MESH:-default}" <<'PYEOF'
import sys
dec, dec_cpu, rep, rep_cpu, norec, norec_cpu, auto, auto_cpu, py, py_cpu, size = map(float, sys.argv[1:-1])
mesh = sys.argv[-1]
print(f"bag: {size/1e6:.1f} MB, 180 s of 2 x 20.48 kHz      best wall   (median CPU: user + system)")
print(f"(b) decompress only        {dec:8.3f} s                                          ({dec_cpu:.3f} s)")
print(f"(c) corrmon replay         {rep:8.3f} s   vs Python {py/rep:6.1f}x faster, {rep/dec:5.1f}x decompress ({rep_cpu:.3f} s)")
print(f"(d) replay without run.mcap{norec:8.3f} s   vs Python {py/norec:6.1f}x faster, {norec/dec:5.1f}x decompress ({norec_cpu:.3f} s)")
print(f"(e) default path, cached   {auto:8.3f} s   {auto/norec:5.2f}x (d), FE tables from the cache, {mesh} mesh ({auto_cpu:.3f} s)")
print(f"(a) Python baseline        {py:8.3f} s                                          ({py_cpu:.3f} s)")
PYEOF
