# generated from oacp_inclinometer.params.InclinometerNodeParams; do not edit by hand
/**:
  ros__parameters:
    # Kalman process noise of the angle (Q_acc, scaled by Δt) [rad²/s]; [0, 1e+06]
    Q_acc: 0.05
    # Kalman process noise of the gyro bias (Q_bias, scaled by Δt) [rad²/s³]; [0, 1e+06]
    Q_bias: 0.1
    # Kalman measurement noise of the accelerometer angle [rad²]; [1e-12, 1e+06]
    R: 0.0006
    # process model, both with Q = diag(Q_acc, Q_bias)·Δt: 'rate_input' = x' = B x + [Δt, 0]ᵀ·rate (the thesis' prose: the gyro drives the prediction); 'no_input' = eq. II.12 read literally, x' = B x (rate ignored); one of 'rate_input', 'no_input'
    kalman_form: "rate_input"
    # fusion weight β: angle = β·OACP + (1 − β)·LP [1]; [0, 1]
    fusion_beta: 0.2
    # initial ΔX_th (gates pitch); setting it at run time overwrites the current adaptive value [mg]; [0.001, 1000]
    oacp_dx_th: 1.0
    # initial ΔY_th (gates roll); setting it at run time overwrites the current adaptive value [mg]; [0.001, 1000]
    oacp_dy_th: 1.0
    # Δ form: 'abs' = thesis ΔX = ||X[n]| − |X[n−1]|| (folds at 0 g: a sign change of equal size gives Δ = 0); 'signed' = |X[n] − X[n−1]|; one of 'abs', 'signed'
    oacp_delta: "abs"
    # update the thresholds per window (Table IV.1); any
    oacp_adaptive: true
    # threshold step per window [mg]; [0, 100]
    oacp_th_step: 0.2
    # lower bound of the adaptive thresholds (> 0) [mg]; [0.001, 1000]
    oacp_th_min: 0.2
    # upper bound of the adaptive thresholds [mg]; [0.001, 1000]
    oacp_th_max: 100.0
    # threshold-update window [s]; [0.01, 3600]
    oacp_window: 1.0
    # a counter qualifies at this fraction of the window's samples (ODR/3 for a 1 s window) [1]; [0, 1]
    oacp_count_fraction: 0.3333333333333333
    # 'alpha' = use lp_alpha as is; 'f_cut' = the thesis' IV.2/IV.3 form α = τ/(τ + Δt), τ = 1/lp_f_cut (its real −3 dB cut-off is far below lp_f_cut: 1.45 Hz for 10 Hz at 50 Hz ODR); 'f_3db' = α chosen so that the real −3 dB cut-off is lp_f_cut; one of 'alpha', 'f_cut', 'f_3db'
    lp_mode: "alpha"
    # low-pass α (thesis: 0.9 at 119 Hz) [1]; [0, 0.9999]
    lp_alpha: 0.9
    # where the temperature compensation acts: 'after_lp' = thesis Fig. V.7 order LP -> temperature -> LUT; 'before_lp' = on the raw channels before the LP; one of 'after_lp', 'before_lp'
    temperature_stage: "after_lp"
    # low-pass frequency for lp_mode 'f_cut' (the thesis' nominal f_cut of IV.2; §V.2.1: 10 Hz at 50 Hz ODR, α = 0.833, real −3 dB cut-off 1.45 Hz) or 'f_3db' (the real −3 dB cut-off; at or above ODR/2 the LP passes the samples through) [Hz]; [0.001, 10000]
    lp_f_cut: 10.0
    # tilt formula: 'single_axis' = thesis roll = asin(X), pitch = acos(Y) - 90 deg; 'atan2' = roll = atan2(X, Z), pitch = atan2(-Y, hypot(X, Z)); one of 'single_axis', 'atan2'
    tilt_formula: "single_axis"
    # gravity used to express acceleration in g [m/s²]; [1, 20]; read-only
    gravity: 9.80665
    # skip a sample whose | |a| − 1 g | exceeds this [g]; [0, 100]
    acc_norm_tolerance: 0.8
    # a stamp gap larger than this resets the filters [s]; [0, 1e+06]
    max_gap: 1.0
    # orientation of the sensor in the inclinometer's reference frame (roll, pitch, yaw, ZYX): acceleration and gyro are rotated into the reference frame before every filter, and roll and pitch are the reference frame's (e.g. mounted on end, x up: [0, -90, 0]); any mounting [deg]; [-360, 360]
    mount_rpy_deg: [0.0, 0.0, 0.0]
    # filter published on 'inclination'; one of 'lp', 'oacp', 'fusion', 'kalman_acc', 'kalman'
    output_filter: "oacp"
    # publish inclination/lp; any; read-only
    enable_lp: true
    # publish inclination/oacp; any; read-only
    enable_oacp: true
    # publish inclination/fusion; any; read-only
    enable_fusion: true
    # publish inclination/kalman_acc; any; read-only
    enable_kalman_acc: true
    # publish inclination/kalman (only while the input carries a gyro); any; read-only
    enable_kalman: true
    # calibration store (oacp-calibrate); empty = uncalibrated (WARN); any; read-only
    calibration_file: ""
    # LUT look-up: 'linear' interpolation (default: sub-step error), 'midpoint' = nearest key (true midpoints), 'thesis' = eq. V.3 as written (boundary a quarter step from the key nearer to 0 g); one of 'linear', 'midpoint', 'thesis'
    lut_method: "linear"
    # apply the file's temperature calibration; any
    temperature_compensation: true
    # a temperature older than this is not used [s]; [0, 1e+06]
    temperature_timeout: 5.0
    # frame_id of the outputs (empty = the input's); any; read-only
    frame_id: ""
    # expected imu/data_raw rate: FrequencyStatus checks of imu/data_raw and inclination (0 = no check) [Hz]; [0, 100000]; read-only
    expected_rate_hz: 0.0
    # diagnostics WARN when no input for this long [s]; [0.01, 1e+06]
    stale_timeout: 1.0
    # configured gyroscope full scale (LSM9DS1: 245, 500 or 2000) [deg/s]; [1, 100000]
    gyro_full_scale: 245.0
    # a gyro axis beyond this multiple of the full scale is implausible (rejected, counted, WARN) [1]; [1, 1000]
    gyro_limit_factor: 2.0
    # configured accelerometer full scale (LSM9DS1/LIS2DW12: 2, 4, 8 or 16) [g]; [0.1, 1000]
    acc_full_scale: 2.0
    # configured magnetometer full scale (LSM9DS1: 4, 8, 12 or 16) [gauss]; [0.01, 10000]
    mag_full_scale: 4.0
    # acc / mag norm beyond this × √3 × full scale is implausible [1]; [1, 1000]
    full_scale_margin: 1.1
    # lowest plausible sensor temperature (operating range) [degC]; [-273.15, 1000]
    temperature_min: -40.0
    # highest plausible sensor temperature (operating range) [degC]; [-273.15, 1000]
    temperature_max: 85.0
    # diagnostics WARN this long after the last implausible value [s]; [0, 3600]
    implausible_hold: 2.0
