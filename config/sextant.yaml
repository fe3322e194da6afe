# sextantd configuration. Every option is listed with its default value.
# Checked at start: an unknown key, a wrong type or a value out of range stops the daemon with
# "FILE:LINE: field: problem". Relative paths are relative to this file's folder.
# Command-line overrides: --map, --replay PATH, --device DEV, --fps N|max, --dds-domain N,
# --camera-name, --wait-for-readers N, --log-level. `sextantd --check-config -c FILE` validates a
# file and exits. --replay and --device may be repeated, each followed by its --camera-name: one
# camera each.
#
# Several cameras: a `cameras:` list replaces camera_name, source, intrinsics, tf.camera_frame and
# tf.camera_in_base, each entry with its own (docs/daemon.md, "Several cameras"):
#   cameras:
#     - name: front
#       source: {type: v4l2, v4l2: {device: /dev/video0}}
#       camera_in_base: {x: 0.2, y: 0, z: 0.3, qx: -0.5, qy: 0.5, qz: -0.5, qw: 0.5}
#     - name: back
#       source: {type: v4l2, v4l2: {device: /dev/video2}}
#       intrinsics: "500,500,320,240"
#       camera_frame: back_camera
#
# Rig mode: with a `rig:` section (and tf.base_frame) the cameras are localized as one body,
# published on rt/<rig name>/pose and TF map -> base_frame (docs/daemon.md, "Rig mode"):
#   rig:
#     name: rig
#     sync_window_ms: 5    # frames whose capture times are this close make one frame set
#     max_wait_ms: 50      # a set waits at most this long for a camera late or gone

# This camera box's name on the DDS network. It prefixes every topic (rt/<name>/pose,
# rt/<name>/pose_cov, rt/<name>/map_points, <name>/camera_pose, <name>/status) and keys the rich
# CameraPose type. docs/daemon.md lists every topic with its type and QoS.
# ROS name rules: [A-Za-z][A-Za-z0-9_]*, at most 63 characters.
camera_name: sextant

# The 3D keypoint map (`sextant map build`). SIGHUP (`systemctl reload sextant`) reads this file
# again and swaps the new map in between two frames; a map that does not load is refused and
# the old one keeps serving.
map: /var/lib/sextant/map.smap

source:
  type: v4l2             # v4l2: a camera; replay: files (folder, rgb.txt list or video)
  v4l2:
    device: /dev/video0  # or fake:<frames>?key=value&... for the fake camera (tests, docs/daemon.md)
    width: 640           # the driver must give exactly this size
    height: 480
    fps: 30
    format: auto         # auto (GREY, then YUYV, then MJPEG), GREY, YUYV or MJPEG
    buffers: 4           # mmap buffers
    reopen_min_ms: 100   # a camera that disappears is reopened with backoff between these
    reopen_max_ms: 5000
  replay:
    path: ""             # a folder of images (sorted by name), a TUM-style rgb.txt, or a video
    pacing: recorded     # recorded (the list's timestamps or video's rate), fixed (fps) or max
    fps: 30              # for fixed pacing, and for folders
    loop: false
    preload: false       # decode every frame at start (no decoding on the per-frame path)
    drop_late: true      # paced, newest_wins only: when the daemon falls behind the replay's
                         # clock, frames it is late for are passed over (drops.capture), as a
                         # camera would drop them; false: each is delivered, however late
    exit_at_end: true    # stop the daemon when a replay without loop has ended

# The camera's intrinsics in OpenCV's pixel convention (centre of the top-left pixel = (0,0)),
# for the source's image size. fx: 0 uses the camera the map was trained with, which must then
# have the source's size. Without `model:` the terms choose PINHOLE, OPENCV (k1 k2 p1 p2) or
# FULL_OPENCV (k3-k6 too); a fisheye lens names its model, e.g. `model: OPENCV_FISHEYE` with
# k1-k4 of cv::fisheye (docs/calibration.md lists every model). The one line that
# `sextant calibrate` prints works too: intrinsics: "OPENCV_FISHEYE:fx,fy,cx,cy,k1,k2,k3,k4".
intrinsics:
  fx: 0
  fy: 0
  cx: 0
  cy: 0
  k1: 0
  k2: 0
  p1: 0
  p2: 0

# The feature extractor. "map": the one the map was built with (`sextant map info` shows it),
# at its first octave but never on the doubled image: a map built with `sextant map build
# --first-octave -1` is tracked at 0. The other keys then only matter for max_features and, when given,
# first_octave. Naming one (opencv-sift, sextant-sift) makes
# the daemon refuse maps of another extractor. sextant-sift is ~8x faster than opencv-sift at
# 640x480 (docs/features.md): build real-time maps with `sextant map build --extractor
# sextant-sift`.
extractor:
  implementation: map
  max_features: 0          # keep the strongest N keypoints; 0: all
  num_octave_layers: 3
  contrast_threshold: 0.04
  edge_threshold: 10
  sigma: 1.6
  normalization: sift      # sift or rootsift
  # first_octave: 0        # sextant-sift: 0 full resolution, 1 halves (1280x720 and larger),
                           # -1 doubles the image (4x the time); default: the map's, at least 0

matcher:
  index: auto              # auto, exact or kdtree (global matching, when tracking is lost)
  ratio: 0.8               # Lowe's ratio test
  mutual: false
  guided_window_px: 30     # while tracking: search radius around each predicted projection
  guided_ratio: 0.9        # while tracking: the ratio test among the window's candidates
  guided_max_keypoints: 10000  # while tracking a larger map: only the keypoints of the nearest
                               # training views (0: every keypoint, every frame)
  guided_scale_factor: 2   # while tracking: compare keypoints within this factor of the size
                           # the prediction gives them (0: every size)
  guided_views_per_keypoint: 3  # while tracking: each map keypoint's descriptors from its 3
                                # training views nearest the predicted viewpoint (0: every view)
  kd_trees: 4
  kd_checks: 32

pose:
  max_error_px: 4.0        # RANSAC inlier threshold
  confidence: 0.9999
  min_iterations: 20
  max_iterations: 10000
  robust_scale_px: 1.0     # Cauchy loss scale of the refinement
  refinement_iterations: 30
  min_inliers_ok: 30       # verdict ok: this many inliers and an RMS error of at most max_rms_ok_px
  min_inliers_weak: 12     # verdict weak: this many; fewer is lost
  max_rms_ok_px: 2.0       # at least; raised to rms_ok_per_map_error x the map's own error
  rms_ok_per_map_error: 1.5 # level (`sextant map info`: keypoints against their observations)
  guided_min_inlier_ratio: 0.25 # while tracking: RANSAC gives up on guided matches with fewer
                           # inliers than this share (585 hypotheses), then the whole map

tracking:
  constant_velocity: true  # predict the next pose from the last two (else: the last pose)
  max_prediction_gap_s: 0.5
  initial_pose_window_px: 80  # guided search radius around an initial pose (rt/initialpose)
  recovery_window_px: 60   # after lost frames: guided search radius around the track's
                           # extrapolation, then the whole map on the same frame (0: whole map)

pipeline:
  drop_policy: auto        # newest_wins (real time: a late stage skips to the newest frame,
                           # drops are counted), lossless (every frame, the source waits) or
                           # auto: lossless for a replay paced max (no clock to keep up with),
                           # newest_wins for a camera or a paced replay
  queue_capacity: 1        # frames waiting before each stage (1: lowest latency)
  extract_workers: auto    # threads extracting features, frames in turn (throughput up to the
                           # cores; each takes ~15 MB of buffers at 640x480)
  extract_threads: auto    # threads on each frame (sextant-sift; lower latency). auto: 1 worker
                           # x 2 threads; 2 x 1 gives a lossless replay the most frames per
                           # second (both numbers or both auto; docs/daemon.md measures them)
  max_keypoints: 8192      # feature buffers reserved per frame
  stall_timeout_ms: 3000   # a stage busy with one frame longer than this has stalled: the status
                           # says which, and the systemd watchdog is no longer pinged
  stop_timeout_ms: 5000    # SIGTERM: a stop still waiting for a stage after this is logged
                           # (which stage) and ends with exit code 1

# The TF tree (REP 105). Without odometry: map -> camera on rt/tf with every pose. With odom_frame
# and base_frame: map -> odom, composed with the odom -> base that the robot's odometry
# publishes on rt/tf, so the tree stays map -> odom -> base -> camera. With a base_frame the
# camera's mounting goes on rt/tf_static (base -> camera, or camera -> base without odometry).
tf:
  publish: true
  map_frame: map           # header.frame_id of every pose and transform
  camera_frame: ""         # "": <camera_name>_optical_frame (REP 103: z forward, x right, y down)
  odom_frame: ""           # e.g. odom; needs base_frame
  base_frame: ""           # e.g. base_link
  camera_in_base: {x: 0, y: 0, z: 0, qx: 0, qy: 0, qz: 0, qw: 1}  # the camera frame in the base's
  max_odom_age_s: 0.2      # odometry this much older than a frame still composes map -> odom

dds:
  domain: 0
  # Fast DDS XML profiles. The shipped one keeps all traffic on loopback; sextant-lan.xml
  # publishes on every interface (an explicit choice). Empty: built-in loopback settings.
  profiles: dds/sextant-loopback.xml  # relative: beside this file (/etc/sextant/dds/)
  allow_lan: false         # only without a profiles file
  # Fast DDS Discovery Server(s) instead of multicast discovery (a fleet, Wi-Fi):
  # "host:port" or a list of them, position = server id, as ROS_DISCOVERY_SERVER (which is
  # used when this is empty). With the built-in loopback settings only 127.x servers.
  discovery_server: ""
  deadline_ms: 200         # offered deadline of the pose writers
  # profile (what the profiles file says; shipped: reliable), reliable, or best_effort:
  # publishing then allocates nothing, but ROS 2's default (reliable) subscribers no longer
  # match; subscribe with SensorDataQoS / --qos-reliability best_effort.
  pose_reliability: profile
  initial_pose: true       # read rt/initialpose (RViz's "2D Pose Estimate"): guides the next frame
  diagnostics: true        # diagnostic_msgs on rt/diagnostics, every status period
  map_points: true         # the map's keypoints (PointCloud2) on rt/<camera_name>/map_points
  wait_for_readers: 0      # start tracking once this many pose readers matched (replays)
  wait_for_readers_s: 10   # ... waiting at most this long
  inputs:                  # checks of what is read from the network (docs/daemon.md, "Network inputs")
    max_future_s: 0.5                 # refuse initial poses and odometry stamped later than now + this
    initial_pose_min_interval_s: 0.5  # refuse valid initial poses closer together than this
    map_margin_m: 5.0                 # refuse initial poses this far outside the map's box
    max_odom_past_s: 5.0              # refuse odometry stamped earlier than now - this
    max_odom_speed_mps: 5.0           # refuse odometry moving faster than this (a jump) ...
    max_odom_turn_rate_rps: 6.0       # ... or turning faster than this
  # DDS-Security (docs/daemon.md, "Securing a box"): off unless set here, by --enclave, or by
  # ROS 2's variables (ROS_SECURITY_ENABLE, _STRATEGY, _KEYSTORE, _ENCLAVE_OVERRIDE), which
  # fill in the keys not given here.
  # security:
  #   enable: true
  #   strategy: Enforce            # Permissive: no enclave found, run unsecured with a warning
  #   keystore: /etc/sextant/keystore
  #   enclave: /sextant/sextantd   # a name in the keystore; with no keystore, a folder

status:
  period_ms: 1000          # <name>/status and the systemd STATUS line

log:
  level: info              # trace, debug, info, warn, error or off
