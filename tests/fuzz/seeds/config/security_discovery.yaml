map: m.smap
camera_name: front
dds:
  domain: 3
  discovery_server: ["127.0.0.1:11811", "", "localhost:11813"]
  inputs:
    max_future_s: 0.5
    initial_pose_min_interval_s: 0.5
    map_margin_m: 5.0
    max_odom_past_s: 5.0
    max_odom_speed_mps: 5.0
    max_odom_turn_rate_rps: 6.0
  security:
    enable: true
    strategy: Permissive
    keystore: keys
    enclave: /sextant/sextantd
