"""Shared code of the suite: the single place for rotation math, parameter specs, message conversion.

* :mod:`imu_driver.common.quaternion` -- quaternions, Euler angles, world frames (pure numpy)
* :mod:`imu_driver.common.params` -- parameter-spec dataclasses (defaults, ranges, units)
* :mod:`imu_driver.common.msg_conv` -- ``sensor_msgs``/``geometry_msgs`` <-> numpy (needs ROS messages)
* :mod:`imu_driver.common.ros_node` -- node helpers: parameters from specs, diagnostics, QoS (needs rclpy)
"""
