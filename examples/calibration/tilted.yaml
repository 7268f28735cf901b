# graspclip calibration: a camera behind the workspace, tilted 30 degrees from vertical.
#
# Robot base frame as in topdown.yaml (x forward, y left, z up, table top at z = 0). The camera
# sits 0.60 m above the table at x = 0.2036 m and looks forward and down at (0.55, 0, 0):
# optical axis z_c = (sin 30, 0, -cos 30), image right x_c = -y, image down y_c = z_c x x_c.
camera:
  image_size: [640, 480]
  intrinsics: {fx: 600.0, fy: 600.0, cx: 320.0, cy: 240.0}
  extrinsics:
    - [ 0.0, -0.8660254,  0.5,       0.2035898]
    - [-1.0,  0.0,        0.0,       0.0]
    - [ 0.0, -0.5,       -0.8660254, 0.6]
    - [ 0.0,  0.0,        0.0,       1.0]
depth:
  units: m                          # float32 depth in metres (e.g. from a simulator or a ROS 32FC1 image)
  scale: 1.0
gripper:
  stroke_m: 0.085
  jaw_size_m: 0.022
