#!/usr/bin/env bash
# Seed corpora of the fuzz targets: `bash scripts/fuzz_seeds.sh [OUT]` (default fuzz/corpus),
# one directory per target (fuzz/fuzz_targets/*.rs). Small inputs only (a few KiB each):
#   mcap_replay, db3, rosbag2_metadata, cdr_messages  cut from bags/demo.mcap by
#                                   `cargo run --release --example fuzz_seeds` (its first
#                                   messages, accelerometer chunks cut to a few samples)
#   line_yaml                       bags/*line*.yaml, tests/data/fe/field/*.yaml
#   params_yaml                     config/params.yaml
# Every target also gets the crashing inputs kept as regression tests (tests/data/fuzz/<target>/).
# The corpora are not committed (fuzz/.gitignore); rerun this script to make them again.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
OUT=${1:-fuzz/corpus}
mkdir -p "$OUT"
nice -n 19 cargo run --release --quiet --example fuzz_seeds -- bags/demo.mcap "$OUT"
mkdir -p "$OUT/line_yaml" "$OUT/params_yaml"
for f in bags/*line*.yaml tests/data/fe/field/*.yaml; do
    cp "$f" "$OUT/line_yaml/$(basename "$(dirname "$f")")_$(basename "$f")"
done
cp config/params.yaml "$OUT/params_yaml/params.yaml"
for d in tests/data/fuzz/*/; do
    [ -d "$d" ] || continue
    t=$(basename "$d")
    mkdir -p "$OUT/$t"
    cp "$d"* "$OUT/$t/" 2>/dev/null || true
done
for t in "$OUT"/*/; do
    printf '%-18s %3d seeds, %7d bytes\n' "$(basename "$t")" "$(find "$t" -type f | wc -l)" \
        "$(find "$t" -type f -printf '%s\n' | awk '{s+=$1} END {print s+0}')"
done
