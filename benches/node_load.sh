#!/usr/bin/env bash
# Load benchmark of the live node (issue 18): N accelerometers at 25.6 kHz in 2048-sample
# chunks plus 50 Hz positions, published by `corrmon play` at real time over loopback under
# reliable QoS into `corrmon run`, all inside tests/netns.sh. Measures
#   - loss: messages the node took vs messages play published (and the node's gap and
#     duplicate counts per sensor from /diagnostics),
#   - the node's CPU (user + system, % of one core) and peak RSS over the playing time,
#   - the alert latency after the train leaves a section (examples/node_probe.rs: from the
#     position fix with the last wheelset out of the section to the alert's arrival; negative
#     when the alert, decided from an earlier wheelset's passages, comes first), p50/p99, and
#     the same after the leading wheelset left.
# Usage: bash benches/node_load.sh [SENSORS=16] [SECONDS=300] [record]
#   record: the node also records everything (rosbag2 directory) into out/bench/node_load/rec.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
N=${1:-16}
SECS=${2:-300}
REC=${3:-}
OUT=out/bench/node_load
mkdir -p "$OUT"
cargo build --release --quiet --bin corrmon --example node_probe
BAG="$OUT/load_${N}x${SECS}s.mcap"
LINE=benches/node_load/line.yaml
if [ ! -s "$BAG" ]; then
    python3 - "$N" "$SECS" >"$OUT/scenario_${N}x${SECS}s.yaml" <<'PYEOF'
import sys
n, secs = int(sys.argv[1]), float(sys.argv[2])
print("seed: 7\nstart_time_ns: 1718100000000000000\nsample_rate_hz: 25600\nchunk_len: 2048")
print("oversample: 2\nposition_rate_hz: 50\nlatency_ms: 2.0")
print(f"duration_s: {secs}\nspeed_profile:\n  - {{chainage_m: 0, speed_kmh: 60}}\nsensors:\n  axle_box:")
for i in range(n):  # spread over the 4 wheelsets x 2 sides, several per axle box
    w, side, k = i % 4 + 1, ("left", "right")[(i // 4) % 2], i // 8
    print(f"    - {{id: ab_w{w}_{side}_{k}, wheelset: {w}, side: {side}, axis: vertical, noise_rms_mps2: 0.05}}")
print("roughness:\n  grid_mm: 1.0\n  broadband: {level_db_at_100mm: 0.0, slope_db_per_decade: 10.0, min_wavelength_mm: 10, max_wavelength_mm: 1000}\n  corrugation:")
for s in (2, 4, 7, 9, 12, 14, 17, 19, 22, 24):  # the curves of benches/node_load/line.yaml
    print(f"    - {{section: L{s:02d}, rail: inner, wavelength_mm: 45, amplitude_um: 20, taper_m: 2.0}}")
PYEOF
    ./target/release/corrmon simulate --line "$LINE" --scenario "$OUT/scenario_${N}x${SECS}s.yaml" --out "$BAG" >/dev/null
fi
cat >"$OUT/params.yaml" <<YEOF
corrmon:
  ros__parameters:
    line: $LINE
    output_dir: $OUT/node
    modes: "off"
    qos:
      inputs: reliable
      depth: 1000
    record:
      dir: "${REC:+$OUT/rec}"
YEOF
rm -rf "$OUT/node" "$OUT/rec"
tests/netns.sh bash -c '
set -u
OUT=$1; BAG=$2; LINE=$3
./target/release/corrmon run --params "$OUT/params.yaml" >"$OUT/run.log" 2>&1 &
NODE=$!
./target/release/examples/node_probe --line "$LINE" >"$OUT/probe.json" 2>"$OUT/probe.log" &
PROBE=$!
sleep 2
cpu() { awk "{print \$14 + \$15}" /proc/$NODE/stat; }
c0=$(cpu); t0=$(date +%s.%N)
./target/release/corrmon play "$BAG" --wait-for-subscribers 1 >"$OUT/play.log" 2>&1
sleep 2
c1=$(cpu); t1=$(date +%s.%N)
hwm=$(awk "/VmHWM/ {print \$2}" /proc/$NODE/status)
kill -INT $NODE; wait $NODE; rc=$?
kill -INT $PROBE; wait $PROBE
echo "$c0 $c1 $t0 $t1 $hwm $(getconf CLK_TCK) $rc" >"$OUT/measure.txt"
' sh "$OUT" "$BAG" "$LINE"
python3 - "$OUT" "$N" "$SECS" <<'PYEOF'
import json, re, sys
out, n, secs = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
c0, c1, t0, t1, hwm, tck, rc = open(f"{out}/measure.txt").read().split()
cpu_s = (float(c1) - float(c0)) / float(tck)
wall = float(t1) - float(t0)
published = int(re.search(r"(\d+) messages published", open(f"{out}/play.log").read()).group(1))
taken = int(re.search(r"corrmon: (\d+) messages", open(f"{out}/run.log").read()).group(1))
probe = json.load(open(f"{out}/probe.json"))
gaps = sum(int(v.get("gaps", 0)) for k, v in probe["diagnostics"].items() if k.startswith("corrmon: sensor"))
dups = sum(int(v.get("duplicate_or_out_of_order_chunks", 0)) for k, v in probe["diagnostics"].items() if k.startswith("corrmon: sensor"))
print(f"{n} sensors x 25.6 kHz, {secs:.0f} s, reliable: published {published}, node took {taken} "
      f"(lost {published - taken}); node gaps {gaps}, duplicates {dups}; node exit {rc}")
print(f"node CPU {100 * cpu_s / wall:.1f} % of one core over {wall:.0f} s; peak RSS {int(hwm) / 1024:.0f} MB")
print(f"alert latency after the train left the section: p50 {probe['latency_p50_ms']:.0f} ms, "
      f"p99 {probe['latency_p99_ms']:.0f} ms, max {probe['latency_max_ms']:.0f} ms over {probe['alerts_timed']} alerts "
      f"(negative: before the last wheelset was out); after the leading wheelset left: "
      f"p50 {probe['after_lead_p50_ms']:.0f} ms, p99 {probe['after_lead_p99_ms']:.0f} ms")
PYEOF
