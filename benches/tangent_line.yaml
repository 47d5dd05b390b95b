# The demo line cut to its tangent short-sleeper section S01 (617 basis modes, the largest
# model of the demo): one model, so `corrmon modes` computes it on one core.
# Usage: corrmon modes --line benches/tangent_line.yaml --no-cache --json (timings_s)
line_id: demo-line
vehicle: metro_b
friction_coefficient: 0.4
sections:
  - id: S01
    start_m: 0.0
    end_m: 250.0
    track_form: dtvi2_short_sleeper
    traction: coasting
    speed_limit_kmh: 80
