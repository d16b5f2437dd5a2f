"""nmni_fusion: NMNI (No Motion No Integration) gyro pre-processing with Madgwick, Mahony, complementary and Kalman orientation filters."""
