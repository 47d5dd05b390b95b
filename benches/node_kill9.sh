#!/usr/bin/env bash
# The recording's loss on `kill -9` (issue 18): `corrmon run --record` fed by a real-time
# `corrmon play` of the demo bag inside tests/netns.sh, killed with SIGKILL after SECS
# seconds; prints how long before the kill the last recorded message was received (the loss
# bound is record.flush_interval_s, 1 s, plus one 0.1 s tick) and how many messages the cut
# recording holds (read with Python mcap's non-seeking reader, which stops at the cut).
# Usage: bash benches/node_kill9.sh [SECS=15]; needs .venv (tests/all.sh) or PYTHON.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
SECS=${1:-15}
PY=${PYTHON:-.venv/bin/python}
OUT=out/bench/node_kill9
rm -rf "$OUT" && mkdir -p "$OUT"
cargo build --release --quiet --bin corrmon
cat >"$OUT/params.yaml" <<YEOF
corrmon:
  ros__parameters:
    line: bags/demo_line.yaml
    output_dir: $OUT/node
    modes: "off"
    qos: {inputs: reliable}
YEOF
tests/netns.sh bash -c '
OUT=$1; SECS=$2
./target/release/corrmon run --params "$OUT/params.yaml" --record "$OUT/rec" >"$OUT/run.log" 2>&1 &
RUN=$!
timeout 120 ./target/release/corrmon play bags/demo.mcap >"$OUT/play.log" 2>&1 &
PLAY=$!
sleep "$SECS"
date +%s%N >"$OUT/killtime"
kill -9 $RUN
kill $PLAY 2>/dev/null; wait $PLAY 2>/dev/null
true' sh "$OUT" "$SECS"
"$PY" - "$OUT" <<'PYEOF'
import glob, sys
from mcap.records import Message
from mcap.stream_reader import StreamReader
out = sys.argv[1]
kill = int(open(f"{out}/killtime").read())
last, n = 0, 0
for f in sorted(glob.glob(f"{out}/rec/*/*.mcap")):
    try:
        for r in StreamReader(open(f, "rb")).records:
            if isinstance(r, Message):
                n, last = n + 1, max(last, r.log_time)
    except Exception as e:  # the cut file ends without a footer
        print(f"{f}: reading stopped at the cut ({type(e).__name__})")
print(f"recorded {n} messages; the last received {(kill - last) / 1e9:.2f} s before the kill -9")
PYEOF
