cam0:
  camera_model: pinhole
  intrinsics: [100, 100, 80, 64]
  distortion_model: radtan
  distortion_coeffs: [0, 0, 0, 0]
  resolution: [160, 128]
  rostopic: /left
  T_cam_imu:
  - [1, 0, 0, 0]
  - [0, 1, 0, 0]
  - [0, 0, 1, 0]
  - [0, 0, 0, 1]
cam1:
  camera_model: pinhole
  intrinsics: [100, 100, 80, 64]
  distortion_model: radtan
  distortion_coeffs: [0, 0, 0, 0]
  resolution: [160, 128]
  rostopic: /right
  T_cn_cnm1:
  - [1, 0, 0, -0.1]
  - [0, 1, 0, 0]
  - [0, 0, 1, 0]
  - [0, 0, 0, 1]
