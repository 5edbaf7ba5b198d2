# Kalibr imu.yaml (written by tptio): continuous-time noise densities and random walks.
accelerometer_noise_density: 0.0008  # m/s^2/sqrt(Hz)
accelerometer_random_walk: 4.0e-05  # m/s^3/sqrt(Hz)
gyroscope_noise_density: 0.0001  # rad/s/sqrt(Hz)
gyroscope_random_walk: 2.0e-06  # rad/s^2/sqrt(Hz)
rostopic: "/imu0"
update_rate: 200.0  # Hz
