"""oacp_inclinometer: Accelerometer inclinometer: LP, OACP vibration filter, fusion and Kalman filters, LUT calibration, temperature compensation."""
