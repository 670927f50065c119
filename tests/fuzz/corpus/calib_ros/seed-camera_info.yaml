image_width: 160
image_height: 128
camera_name: left
camera_matrix:
  rows: 3
  cols: 3
  data: [100, 0, 80, 0, 100, 64, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0, 0, 0, 0, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [100, 0, 80, -10, 0, 100, 64, 0, 0, 0, 1, 0]
