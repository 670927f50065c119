# Template of mav0/imu0/sensor.yaml with every key the reader needs
# (`firebot slam --imu` needs it). Noise values: the continuous-time densities
# from the data sheet or an Allan variance (thesis sec. 4.2), as Kalibr's
# imu.yaml has them (`firebot import --imu-calib` reads that file too).
sensor_type: imu
comment: "IMU"

# The IMU is the body: identity.
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 200.0

gyroscope_noise_density: 0.00017     # [ rad / s / sqrt(Hz) ]
gyroscope_random_walk: 2.0e-05       # [ rad / s^2 / sqrt(Hz) ]
accelerometer_noise_density: 0.002   # [ m / s^2 / sqrt(Hz) ]
accelerometer_random_walk: 0.003     # [ m / s^3 / sqrt(Hz) ]
