# Template of a camera's mav0/camN/sensor.yaml (EuRoC layout) with every key
# the reader needs; `firebot import` writes these for you from camera_info or
# --calib. Copy it to mav0/cam0/sensor.yaml and mav0/cam1/sensor.yaml and
# replace the values. tests/test_import.cpp checks that this file reads.
sensor_type: camera
comment: "left thermal camera"

# The camera's pose in the body frame: p_body = T_BS * p_camera, row-major.
# With an IMU the body is the IMU (as in EuRoC): T_BS = inverse of Kalibr's
# T_cam_imu. Without one, use identity for cam0; cam1's T_BS then holds the
# stereo extrinsics (the right camera's pose in the left camera's frame).
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]

rate_hz: 30.0                    # frame rate, informative
resolution: [640, 512]           # width, height: must equal the images'
camera_model: pinhole
intrinsics: [400.0, 400.0, 320.0, 256.0]  # fu, fv, cu, cv [px]
# radial-tangential: k1 k2 p1 p2 [k3] (OpenCV's order; ROS plumb_bob, Kalibr radtan)
distortion_model: radial-tangential
distortion_coefficients: [0.0, 0.0, 0.0, 0.0]
