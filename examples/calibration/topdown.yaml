# graspclip calibration: an RGB-D camera 0.75 m above the table, looking straight down.
#
# Robot base frame: origin at the base on the table top, x forward (away from the robot),
# y to the robot's left, z up. The camera hangs over (0.50, 0.00) with image right pointing
# to the robot's right (-y) and image down pointing back towards the robot (-x).
camera:
  image_size: [640, 480]            # width, height (pixels)
  # graspclip pixels are continuous (pixel (c, r) spans [c, c+1) x [r, r+1)): cx, cy are
  # OpenCV's / ROS camera_info's values + 0.5.
  intrinsics: {fx: 615.0, fy: 615.0, cx: 320.5, cy: 240.5}
  extrinsics:                       # camera -> robot base; columns: camera x, y, z axes in the base frame
    - [ 0.0, -1.0,  0.0, 0.50]
    - [-1.0,  0.0,  0.0, 0.00]
    - [ 0.0,  0.0, -1.0, 0.75]
    - [ 0.0,  0.0,  0.0, 1.00]
depth:
  units: mm                         # a 16-bit depth PNG in millimetres ...
  scale: 1.0                        # ... read as is (raw * scale = millimetres)
gripper:
  stroke_m: 0.085                   # Robotiq 2F-85
  jaw_size_m: 0.022                 # pad width across the closing axis
  finger_thickness_m: 0.012
workspace:
  table_z_m: 0.0
