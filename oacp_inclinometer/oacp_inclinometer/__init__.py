"""oacp_inclinometer: accelerometer inclinometer -- LP, OACP vibration filter with adaptive thresholds, fusion
and Kalman filters, LUT calibration, temperature compensation, a CRC32 calibration store and the ROS node.

Pure core (no ROS): :mod:`.params` (specs), :mod:`.tilt`, :mod:`.kernels` (numba), :mod:`.core`
(:class:`~oacp_inclinometer.core.Inclinometer`, per-sample + batch), :mod:`.metrics`, :mod:`.calibration`,
:mod:`.store`, :mod:`.cli`.  ROS adapter: :mod:`.node` (:class:`~oacp_inclinometer.node.InclinometerNode`).
"""
