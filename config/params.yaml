# Parameters of the live node `corrmon run --params config/params.yaml` (ROS 2 parameters file:
# the same file works with `--ros-args --params-file`-style tools). Every key is optional; these
# are the defaults, except `line`, which has none. Readable at run time through the ROS 2
# parameter services (`ros2 param list /corrmon`, `ros2 param get /corrmon topics.accel`).
corrmon:
  ros__parameters:
    namespace: "/"                 # node namespace, e.g. /train1
    dds_interface: ""              # IPv4 address of the interface DDS uses ("" = all); domain: $ROS_DOMAIN_ID
    line: bags/demo_line.yaml      # line description (contract §4); `--line` overrides
    output_dir: out/live           # sections.jsonl, alerts.jsonl, modes.json (appended as it goes)
    topics:
      accel: /corrmon/accel        # corrmon_msgs/msg/AccelChunk, in
      position: /corrmon/position  # corrmon_msgs/msg/TrackPosition, in
      alerts: /corrmon/alerts      # corrmon_msgs/msg/CorrugationAlert, out (reliable, transient local)
      diagnostics: /diagnostics    # diagnostic_msgs/msg/DiagnosticArray, out, every diagnostics_period_s
      spectra: /corrmon/section_spectra  # corrmon_msgs/msg/SectionSpectrum, out
      spectrum_plot: /corrmon/spectrum_plot    # corrmon_msgs/msg/SpectrumPlot (Foxglove Plot panel), out
      alerts_geojson: /corrmon/alerts_geojson  # foxglove_msgs/msg/GeoJSON (Map panel; line with coordinates), out
    qos:
      inputs: sensor_data          # sensor_data (best effort) | reliable
      depth: 1000                  # history depth of the input subscriptions
      alerts_depth: 100            # alerts kept for late-joining subscribers
    silence_timeout_s: 2.0         # an open passage is judged after this much silence
    run_resume_s: 600.0            # restarted within this long after the last input: the same run (same alert ids)
    record:
      dir: ""                      # recording directory (rosbag2 MCAP + metadata.yaml); "" = off; `--record` overrides
      max_size_mb: 1024.0          # a new file at this size (0 = no limit)
      max_duration_s: 600.0        # a new file after this long (0 = no limit)
      flush_interval_s: 1.0        # chunks flushed at least this often (the loss bound on a crash)
    modes: auto                    # auto (FE mode tables, cached) | off
    mode_cache: ""                 # "" = $CORRMON_CACHE, else ~/.cache/corrmon/modes
    diagnostics_period_s: 1.0
    log_level: info                # env_logger filter; rustdds::network::udp_sender=error is always added
    feed:                          # maintenance feed (README "Maintenance feed")
      db: ""                       # store written before publishing: sqlite:PATH | PATH | postgres://...; "" = off
      webhooks: ""                 # webhook endpoints (YAML, see config/feed.yaml); "" = no delivery
      listen: ""                   # HTTP API address, e.g. 127.0.0.1:8686; "" = no API
      token_file: ""               # API bearer tokens, one per line (also $CORRMON_FEED_TOKEN)
      poll_s: 0.5                  # delivery looks for new events this often
