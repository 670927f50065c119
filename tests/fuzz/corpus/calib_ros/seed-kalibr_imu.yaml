imu0:
  accelerometer_noise_density: 0.002
  accelerometer_random_walk: 0.003
  gyroscope_noise_density: 0.00017
  gyroscope_random_walk: 2.0e-05
  rostopic: /imu
  update_rate: 200.0
