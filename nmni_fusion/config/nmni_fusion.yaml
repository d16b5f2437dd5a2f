# generated from nmni_fusion.node.config_yaml() (NodeParams, MadgwickParams, MahonyParams, ComplementaryParams, KalmanParams, NmniParams, CommonParams, ImprovedParams, PlausibilityParams, TiltCheckParams); do not edit by hand
/**:
  ros__parameters:
    # orientation filter; one of 'madgwick', 'mahony', 'complementary', 'kalman'; read-only
    algorithm: "madgwick"
    # apply NMNI gyro gating before the filter; any; read-only
    nmni: true
    # fuse imu/mag (9D) when available; any; read-only
    use_mag: false
    # if > 0, use this Δt instead of header stamp differences [s]; [0, 10]
    constant_dt: 0.0
    # a stamp gap larger than this resets the filter [s]; [0, 1e+06]
    max_gap: 1.0
    # stddev written to orientation_covariance (diagonal) [rad]; [0, 10]
    orientation_stddev: 0.01
    # broadcast a TF world_frame_id -> child frame (needs tf2_msgs); any; read-only
    publish_tf: false
    # publish the inverse transform (sensor frame as parent); any; read-only
    reverse_tf: false
    # frame_id of the world frame for TF; any; read-only
    world_frame_id: "odom"
    # JSON file with the last gyro bias adopted at rest per sensor, keyed by the input's frame_id: the filter starts from it and the file is updated when a new bias is adopted ('' = off: start from 0); any; read-only
    bias_state_file: ""
    # diagnostics ERROR when no input for this long [s]; [0.01, 1e+06]
    stale_timeout: 1.0
    # ignore a mag sample older than this [s]; [0, 1e+06]
    mag_timeout: 1.0
    # expected imu/data_raw rate: FrequencyStatus checks of imu/data_raw and imu/data (0 = no check) [Hz]; [0, 100000]; read-only
    expected_rate_hz: 0.0
    # FrequencyStatus tolerance of the rate checks [1]; [0, 0.9]; read-only
    rate_tolerance: 0.1
    # hard-iron bias subtracted from imu/mag x (imu_tools) [T]; [-1, 1]
    mag_bias_x: 0.0
    # hard-iron bias subtracted from imu/mag y (imu_tools) [T]; [-1, 1]
    mag_bias_y: 0.0
    # hard-iron bias subtracted from imu/mag z (imu_tools) [T]; [-1, 1]
    mag_bias_z: 0.0
    # yaw added to the output orientation about the world z axis (imu_tools) [rad]; [-6.28319, 6.28319]
    yaw_offset: 0.0
    # magnetic declination, subtracted from the output yaw (imu_tools) [rad]; [-6.28319, 6.28319]
    declination: 0.0
    # subtract gravity (from the estimated orientation) from imu/data linear_acceleration (imu_tools); any
    remove_gravity_vector: false
    # publish the acc (+mag) orientation of each sample instead of the filter (imu_tools); any; read-only
    stateless: false
    # also publish imu/rpy/filtered and imu/rpy/raw (acc+mag orientation) as imu_tools does; any; read-only
    publish_debug_topics: false
    # child frame of the TF ('' = the input's frame_id, as imu_tools); e.g. base_link: world -> base_link through tf_mount_rpy; any; read-only
    tf_child_frame_id: ""
    # orientation of the sensor frame in tf_child_frame_id (the sensor's mount_rpy) [rad]; [-6.28319, 6.28319]; read-only
    tf_mount_rpy: [0.0, 0.0, 0.0]
    # Madgwick gradient-descent gain β [rad/s]; [0, 10]
    beta: 0.1
    # accelerometer gradient: 'general' = Jᵀf of f = q⁻¹ ⊗ (0, e_z) ⊗ q − â (thesis eq. II.29-II.30 as printed; the same error in every mounting); 'published' = Madgwick (2010)'s closed form with |q| = 1 substituted (ahrs, imu_tools; its part along q, and so its step, depend on the mounting); one of 'general', 'published'
    acc_gradient: "general"
    # 9D magnetometer gradient: 'general' = Jᵀf_b of f_b = q⁻¹ ⊗ (0, b) ⊗ q − m̂ with b = (0, b_h, b_z) in ENU (thesis eq. II.29-II.30 as printed; mounting-independent); 'published' = Madgwick (2010) Jᵀf_b with b = (b_x, 0, b_z) in the report's x-north frame (= ahrs, imu_tools 'nwu'); 'imu_tools_enu' = the same Jᵀf_b with b on the ENU north axis (imu_tools 'enu'); 'tangential' = the suite's earlier form (radial part dropped); one of 'general', 'published', 'imu_tools_enu', 'tangential'
    mag_gradient: "general"
    # Mahony proportional gain Kp on e = a × d (+ m × b) [rad/s]; [0, 100]
    kp: 0.7
    # Mahony integral gain Ki [rad/s²]; [0, 100]
    ki: 0.002
    # complementary weight α of the gyro angle: θ = α·θ_gyro + (1 − α)·θ_acc [1]; [0, 1]
    alpha: 0.98
    # Kalman process noise of the angle (Q_acc, scaled by Δt) [rad²/s]; [0, 1e+06]
    Q_acc: 0.05
    # Kalman process noise of the gyro bias (Q_bias, scaled by Δt) [rad²/s³]; [0, 1e+06]
    Q_bias: 0.1
    # Kalman measurement noise of the accelerometer angle [rad²]; [1e-12, 1e+06]
    R: 0.0006
    # process model, both with Q = diag(Q_acc, Q_bias)·Δt: 'rate_input' = x' = B x + [Δt, 0]ᵀ·rate (the thesis' prose: the gyro drives the prediction); 'no_input' = eq. II.12 read literally, x' = B x (rate ignored); one of 'rate_input', 'no_input'
    kalman_form: "rate_input"
    # start-up: 'first_rest' = integrate from the first sample and adopt the bias at the first real rest (gyro and accelerometer steady); 'rest_at_power_up' = the thesis: the sensor is assumed at rest at power-up, the calibration samples are output as zero rate and motion restarts the calibration; one of 'first_rest', 'rest_at_power_up'
    nmni_startup: "first_rest"
    # N as a time: start-up rest duration averaged into the gyro bias (default = the thesis' N = 100 samples at its 119 Hz) [s]; [0.001, 1000]
    nmni_bias_time: 0.84
    # n as a time: duration of the bias-removed rest samples whose max |ω| is the first threshold (default = the thesis' n = 10 samples at its 119 Hz) [s]; [0.001, 1000]
    nmni_window_time: 0.084
    # N as a sample count (the thesis: 100); 0 = nmni_bias_time [samples]; [0, 100000]
    nmni_bias_samples: 0
    # n (= W) as a sample count (the thesis: 10); 0 = nmni_window_time [samples]; [0, 100000]
    nmni_window: 0
    # ARS: angular-rate sensitivity (1 LSB) bounding each threshold renovation [deg/s]; [0, 10]
    nmni_ars: 0.00875
    # world frame of the output orientation (imu_tools' lowercase accepted); one of 'ENU', 'NED', 'NWU', 'enu', 'ned', 'nwu'
    world_frame: "ENU"
    # 'thesis' = the thesis algorithm; 'improved' = with the rest-phase extensions of ImprovedParams; one of 'thesis', 'improved'
    variant: "improved"
    # complementary and Kalman: 'quaternion' = the gyro integrates a quaternion and the tilt (9D: heading) is corrected about world axes from the accelerometer's gravity direction (magnetometer's north): any orientation; 'euler' = the thesis' per-axis roll/pitch/yaw form (singular at pitch ±90°: the Euler rates diverge and roll is undefined); one of 'quaternion', 'euler'
    tilt_form: "quaternion"
    # improved (Madgwick/Mahony): time constant of the low-pass of the raw specific force in the gyro-strapdown frame before the tilt correction (0 = off) [s]; [0, 1000]
    acc_lowpass_tau: 3.0
    # improved (Madgwick/Mahony, with NMNI): acc_lowpass_tau until a gyro bias has been adopted at a first rest (a start in motion: the gyro is less trustworthy while its bias is still learnt in motion); never longer than acc_lowpass_tau (0 = off: always acc_lowpass_tau) [s]; [0, 1000]
    acc_lowpass_tau_uncal: 2.0
    # improved (Madgwick/Mahony) 9D: time constant of the heading-only magnetometer correction; with mag_tau_clean > 0 it applies while the field is or was recently disturbed (0 = no magnetometer correction) [s]; [0, 10000]
    mag_tau: 20.0
    # improved 9D: heading-correction time constant while the field has been undisturbed for mag_clean_time (no magnetic disturbance and no hard-iron activity); mag_tau applies otherwise; never longer than mag_tau (0 = off: always mag_tau) [s]; [0, 10000]
    mag_tau_clean: 9.0
    # improved 9D (with NMNI): heading-correction time constant until a gyro bias has been adopted at a first rest (a start in motion: the heading drifts with the unknown bias); never longer than the one otherwise in use and never while the field is held off as disturbed (0 = off) [s]; [0, 10000]
    mag_tau_uncal: 4.0
    # improved 9D: undisturbed time after a magnetic disturbance or hard-iron activity before mag_tau_clean applies again [s]; [0, 1e+06]
    mag_clean_time: 120.0
    # improved 9D: fraction of the disturbance bands (mag_norm_th, mag_dip_th) within which the detector's low-passed field norm and dip must stay to count as clean for mag_tau_clean (needs mag_dist_rejection; without it only hard-iron activity ends a clean field) [1]; [0, 10]
    mag_clean_band: 0.5
    # improved: start-up rest duration for the bias (replaces N; 0 = the NMNI setting) [s]; [0, 1000]
    improved_bias_time: 1.0
    # improved: first-threshold window duration (replaces n; 0 = the NMNI setting) [s]; [0, 1000]
    improved_window_time: 0.3
    # improved: start-up rest samples for the bias as a count (0 = improved_bias_time) [samples]; [0, 1e+06]
    improved_bias_samples: 0
    # improved: first-threshold window as a count (0 = improved_window_time) [samples]; [0, 1e+06]
    improved_window: 0
    # improved: gate the three axes jointly (if any axis moves, all pass bias-removed) instead of per axis; any
    joint_gating: true
    # improved: consecutive moving samples (NMNI threshold exceeded) that confirm a motion onset from rest; the held-back rates are then integrated with the confirming sample (1 = off) [samples]; [1, 100]
    motion_confirm_samples: 2
    # improved: time constant of a gyro-bias re-estimation while all three axes are stationary (0 = off) [s]; [0, 1e+06]
    rest_bias_tau: 0.0
    # improved (Madgwick/Mahony): time constant of the in-motion gyro-bias estimation from the tilt-correction rate (0 = off) [s]; [0, 1e+06]
    motion_bias_tau: 150.0
    # improved: bound of the in-motion bias correction per axis [deg/s]; [0, 100]
    motion_bias_max: 2.0
    # improved (Madgwick/Mahony): order of the strapdown-frame acc low-pass: 1 = first order (τ = acc_lowpass_tau), 2 = Butterworth with cut-off √2/(2π·acc_lowpass_tau) as VQF's tauAcc; one of 1, 2
    acc_lowpass_order: 2
    # improved (Madgwick/Mahony): the published orientation is predicted this far ahead along the current corrected body rate (output only; compensates a gyro-vs-accelerometer timing lag of a particular sensor, whose value comes from a sensor profile, nmni_fusion.profiles; 0 = neutral) [s]; [-0.1, 0.1]
    output_lead: 0.0
    # improved: average the strapdown-frame specific force over the first acc_lowpass_tau seconds and align the tilt with it fully at every sample (VQF's filter initialisation: a start in motion converges within acc_lowpass_tau), then the regular low-pass and gain; any
    acc_init_average: true
    # improved: a repeated (held) accelerometer or magnetometer sample keeps the strapdown-frame value it had when it was new (a held sample was measured at that earlier attitude); False = rotate it again with the current strapdown attitude; any
    acc_held_strapdown: true
    # improved: initial time constant of the in-motion gyro-bias estimation; it grows with the estimation time up to motion_bias_tau (a bias adopted at rest starts at motion_bias_tau; 0 = always motion_bias_tau) [s]; [0, 1e+06]
    motion_bias_tau_init: 3.0
    # improved (first-rest start-up, with acc_init_average): when a bias is adopted at a rest, restart the start-up average of the specific force there (the tilt only); any
    adopt_reaverage: true
    # improved Madgwick: a correction step longer than the remaining tilt error aligns the tilt exactly instead (Madgwick's normalised gradient step turns by 2·β·Δt whatever the error, so at rest it overshoots and chatters by that step: 0.46° per sample at 25 Hz with β = 0.1, 1.8° with β = 0.4); any
    madgwick_step_limit: true
    # improved: while the in-motion bias is being learnt (its gain schedule), map the tilt-correction rate back to the sensor frame through the strapdown rotation low-passed like the specific force (the rotation the correction saw, as VQF's motion bias estimate) instead of the current one; any
    motion_bias_lp_rotation: true
    # improved 9D (with NMNI): until a gyro bias has been adopted at a first rest, the heading correction's rate feeds the in-motion bias estimation as the tilt correction's does (the bias about the world vertical, which the accelerometer cannot see; needs motion_bias_tau > 0; only from a field the disturbance detector has confirmed and finds undisturbed); any
    mag_motion_bias_uncal: true
    # improved 9D: average the first magnetometer headings (correction gain 1, 1/2, 1/3 ... until it falls below the regular gain, as VQF's kMagInit) instead of taking the first sample's heading; any
    mag_init_average: true
    # improved 9D: detect magnetic disturbances (field norm / dip off the reference, after the hard-iron correction) and pause the heading correction meanwhile (nmni_fusion.magdist, after VQF); any
    mag_dist_rejection: true
    # improved 9D: track a magnetometer offset that moves with the sensor (a magnet or iron part on it) once the field leaves its reference, and correct the field with it (nmni_fusion.hardiron; samples are rejected until the offset is known); an undisturbed field is never changed; any
    mag_hard_iron: true
    # improved 9D: averaging time of the hard-iron tracker's reference field norm and vertical component at start [s]; [0, 1000]
    mag_hard_iron_init_time: 1.0
    # improved 9D: relative field-norm band of an undisturbed field for the hard-iron tracker [1]; [0, 10]
    mag_hard_iron_norm_th: 0.1
    # improved 9D: band of the field's vertical component (relative to the reference norm) of an undisturbed field for the hard-iron tracker [1]; [0, 10]
    mag_hard_iron_vert_th: 0.09
    # improved 9D: time out of the bands before the hard-iron tracker starts estimating an offset [s]; [0, 1000]
    mag_hard_iron_onset_time: 0.1
    # improved 9D: time the raw field must be back in the bands during a disturbance before it is used again (the magnet removed) [s]; [0, 1000]
    mag_hard_iron_ok_time: 0.5
    # improved 9D: time the offset model must fit (field in the bands, innovations at the noise level) before the offset-corrected field is used [s]; [0, 1000]
    mag_hard_iron_confirm_time: 2.0
    # improved 9D: change of tilt over which the offset model must fit before the offset-corrected field is used (the offset is observed through tilt changes only) [deg]; [0, 180]
    mag_hard_iron_confirm_tilt: 45.0
    # improved 9D: measurement noise of the field's vertical component for the offset estimate (relative to the reference norm; 1 µT at 45 µT) [1]; [1e-06, 10]
    mag_hard_iron_sigma: 0.0225
    # improved 9D: horizontal uncertainty of the offset estimate below which the corrected field is used (relative to the reference norm) [1]; [1e-06, 10]
    mag_hard_iron_ok_sigma: 0.0225
    # improved 9D: relative field-norm deviation that counts as disturbed [1]; [0, 10]
    mag_norm_th: 0.1
    # improved 9D: field dip-angle deviation that counts as disturbed [deg]; [0, 180]
    mag_dip_th: 10.0
    # improved 9D: undisturbed time before the magnetometer is trusted again [s]; [0, 10000]
    mag_min_undisturbed_time: 0.5
    # improved 9D: moving time of a consistent new field before it replaces the reference [s]; [0, 100000]
    mag_new_time: 20.0
    # improved 9D: the first reference (the first sample's field) is provisional until the field has stayed within half the disturbance bands of it (at rest: mag_rest_first_time), or a new field consistent to half the bands has been seen in motion, for this long; meanwhile the detector decides nothing (the field is used at the regular gain; after VQF's magNewFirstTime; 0 = the first sample's field is the reference at once) [s]; [0, 100000]
    mag_new_first_time: 5.0
    # improved 9D: switched on at rest (below mag_new_min_gyr, no motion yet) the first reference is confirmed once the field has stayed within half the disturbance bands of it for this long (else mag_new_first_time) [s]; [0, 100000]
    mag_rest_first_time: 1.0
    # improved 9D: longest full rejection of a disturbed magnetometer (then at 1/mag_rejection_factor of the gain) [s]; [0, 100000]
    mag_max_rejection_time: 60.0
    # improved 9D: gain divisor after the rejection time, and the recharge speed of the rejection budget [1]; [1, 1000]
    mag_rejection_factor: 2.0
    # improved 9D: time constant with which the reference norm/dip follow the undisturbed field [s]; [0, 100000]
    mag_ref_tau: 20.0
    # improved 9D: heading-correction time constant right after a disturbance ends (0 = off: the normal mag_tau) [s]; [0, 10000]
    mag_recover_tau: 0.0
    # improved 9D: low-pass time constant of the current field norm/dip before the disturbance test (0 = none) [s]; [0, 100]
    mag_current_tau: 0.05
    # improved 9D: minimum rotation rate for the new-field timer (a new field is only accepted from samples seen while rotating) [deg/s]; [0, 10000]
    mag_new_min_gyr: 20.0
    # improved 9D: how long the faster recovery correction runs after a disturbance ends [s]; [0, 10000]
    mag_recover_time: 5.0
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
    # time constant of the low-pass of the world-frame specific force whose angle to the up axis is the tilt disagreement (0 = check off) [s]; [0, 1000]
    tilt_check_tau: 5.0
    # diagnostics WARN when the tilt disagreement is above this for tilt_check_time [deg]; [0.1, 180]
    tilt_check_max: 20.0
    # how long the tilt disagreement must be above tilt_check_max before the WARN (the time below it since counts against it), and below it before the WARN ends [s]; [0, 1000]
    tilt_check_time: 5.0
