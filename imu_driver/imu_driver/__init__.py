"""imu_driver: simulated and hardware IMU drivers, and the suite's shared core (:mod:`imu_driver.common`)."""
