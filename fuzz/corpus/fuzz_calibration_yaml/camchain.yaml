# Kalibr camchain (written by tptio). T_cam_imu = T_c_i maps IMU-frame points into the
# camera frame; timeshift_cam_imu in s with t_imu = t_cam + timeshift.
cam0:
  T_cam_imu:
  - [-0.01994997582689395, -0.9997680117544288, 0.008119183278100406, -0.014442096641583687]
  - [-0.012078779983714594, -0.007879195437854314, -0.9998960052692268, 0.03036184342585757]
  - [0.9997280137810542, -0.020045970962992432, -0.01191878809021718, -0.039932246472980534]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: []
  camera_model: pinhole
  distortion_coeffs: [-0.12, 0.03, 0.0002, -0.0003]
  distortion_model: radtan
  intrinsics: [29.468334176535333, 29.468334176535333, 15.66, 11.404]
  resolution: [32, 24]
  rostopic: "/thermal/image_raw"
  timeshift_cam_imu: 0.0
