map: house.smap
cameras:
  - name: front
    source: {type: replay, replay: {path: front/rgb.txt, pacing: max}}
    intrinsics: "525,525,319.5,239.5"
    camera_in_base: {x: 0.05, y: 0, z: 0, qx: -0.627211, qy: 0.627211, qz: -0.326506, qw: 0.326506}
  - name: back
    source: {type: v4l2, v4l2: {device: /dev/video2, fps: 15}}
    intrinsics: {model: OPENCV_FISHEYE, fx: 285, fy: 285, cx: 320, cy: 240, k1: 0.01}
    camera_frame: back_camera
    camera_in_base: {x: -0.05, y: 0, z: 0, qx: 0.5, qy: 0.5, qz: -0.5, qw: -0.5}
rig:
  name: body
  sync_window_ms: 5
  max_wait_ms: 50
tf:
  base_frame: base_link
  odom_frame: odom
