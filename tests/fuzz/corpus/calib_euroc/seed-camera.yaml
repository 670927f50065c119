%YAML:1.0
sensor_type: camera
comment: "left"
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]
rate_hz: 30.0
resolution: [160, 128]
camera_model: pinhole
intrinsics: [100.0, 100.0, 80.0, 64.0]
distortion_model: radial-tangential
distortion_coefficients: [0.01, -0.002, 0.0, 0.0]
