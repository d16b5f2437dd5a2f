"""Parameter specs of nmni_fusion: the single source of truth for defaults, ranges and units.

Thesis defaults are the defaults (N = 100, n = 10, ARS = 0.00875 °/s, Madgwick β = 0.40,
Mahony Kp = 0.7 / Ki = 0.002, Kalman Q_bias = 0.1, Q_acc = 0.05, R = 0.0006).
Pure python, no ROS import.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from imu_driver.common.params import ParamError, ParamSpec, param

__all__ = [
    "NmniParams",
    "MadgwickParams",
    "MahonyParams",
    "ComplementaryParams",
    "KalmanParams",
    "CommonParams",
    "ImprovedParams",
    "NodeParams",
    "ALGORITHMS",
    "ALGORITHM_SPECS",
    "FILTER_SPECS",
    "ParamError",
    "THESIS_STARTUP",
    "THESIS_STARTUP_IMPROVED",
    "RECOMMENDED",
    "THESIS_FILTER",
]

ALGORITHMS = ("madgwick", "mahony", "complementary", "kalman")


@dataclass(frozen=True)
class NmniParams(ParamSpec):
    """NMNI (No Motion No Integration) gyro pre-processing, per axis.

    Start-up: by default (``nmni_startup='first_rest'``) the filter integrates the gyro from its first sample
    (with the bias at 0 or a stored one) and adopts the start-up bias at the first real rest, whenever it comes;
    gating begins once a bias and a threshold exist.  The thesis' start-up (the sensor assumed at rest at power-up:
    the N + n calibration samples are output as zero rate) is :data:`THESIS_STARTUP`."""

    nmni_startup: str = param(
        "first_rest",
        "start-up: 'first_rest' = integrate from the first sample and adopt the "
        "bias at the first real rest (gyro and accelerometer steady); "
        "'rest_at_power_up' = the thesis: the sensor is assumed at rest at "
        "power-up, the calibration samples are output as zero rate and motion "
        "restarts the calibration",
        choices=("first_rest", "rest_at_power_up"),
    )
    nmni_bias_time: float = param(
        0.84,
        "N as a time: start-up rest duration averaged into the gyro bias "
        "(default = the thesis' N = 100 samples at its 119 Hz)",
        unit="s",
        min=0.001,
        max=1000.0,
    )
    nmni_window_time: float = param(
        0.084,
        "n as a time: duration of the bias-removed rest samples whose max |ω| "
        "is the first threshold (default = the thesis' n = 10 samples at its "
        "119 Hz)",
        unit="s",
        min=0.001,
        max=1000.0,
    )
    nmni_bias_samples: int = param(
        0, "N as a sample count (the thesis: 100); 0 = nmni_bias_time", unit="samples", min=0, max=100000
    )
    nmni_window: int = param(
        0, "n (= W) as a sample count (the thesis: 10); 0 = nmni_window_time", unit="samples", min=0, max=100000
    )
    nmni_ars: float = param(
        0.00875,
        "ARS: angular-rate sensitivity (1 LSB) bounding each threshold renovation",
        unit="deg/s",
        min=0.0,
        max=10.0,
    )


@dataclass(frozen=True)
class MadgwickParams(ParamSpec):
    beta: float = param(0.40, "Madgwick gradient-descent gain β", unit="rad/s", min=0.0, max=10.0)
    acc_gradient: str = param(
        "general",
        "accelerometer gradient: 'general' = Jᵀf of f = q⁻¹ ⊗ (0, e_z) ⊗ q − â "
        "(thesis eq. II.29-II.30 as printed; the same error in every mounting); "
        "'published' = Madgwick (2010)'s closed form with |q| = 1 substituted "
        "(ahrs, imu_tools; its part along q, and so its step, depend on the mounting)",
        choices=("general", "published"),
    )
    mag_gradient: str = param(
        "general",
        "9D magnetometer gradient: 'general' = Jᵀf_b of f_b = q⁻¹ ⊗ (0, b) ⊗ q − m̂ with "
        "b = (0, b_h, b_z) in ENU (thesis eq. II.29-II.30 as printed; mounting-"
        "independent); 'published' = Madgwick (2010) Jᵀf_b with "
        "b = (b_x, 0, b_z) in the report's x-north frame (= ahrs, imu_tools "
        "'nwu'); 'imu_tools_enu' = the same Jᵀf_b with b on the ENU north axis "
        "(imu_tools 'enu'); 'tangential' = the suite's earlier form (radial "
        "part dropped)",
        choices=("general", "published", "imu_tools_enu", "tangential"),
    )


@dataclass(frozen=True)
class MahonyParams(ParamSpec):
    kp: float = param(0.7, "Mahony proportional gain Kp on e = a × d (+ m × b)", unit="rad/s", min=0.0, max=100.0)
    ki: float = param(0.002, "Mahony integral gain Ki", unit="rad/s²", min=0.0, max=100.0)


@dataclass(frozen=True)
class ComplementaryParams(ParamSpec):
    alpha: float = param(
        0.98, "complementary weight α of the gyro angle: θ = α·θ_gyro + (1 − α)·θ_acc", unit="1", min=0.0, max=1.0
    )


@dataclass(frozen=True)
class KalmanParams(ParamSpec):
    """Per-axis Kalman filter on [θ, θ_bias] (thesis II.4-II.15), measurement noise R, process noise
    Q = diag(Q_acc, Q_bias)·Δt (the prose of II.9; the flattened II.9 matrix [[Q_acc, −ΔT], [0, Q_bias]] is not
    symmetric, so it cannot be a covariance).  ``kalman_form='rate_input'`` (default and thesis preset): the gyro
    rate drives the prediction (prose of Step 2, Fig. IV.3); ``'no_input'``: II.12 read literally, x' = B x, the
    rate is ignored.  See :func:`nmni_fusion.kernels.kalman_update`."""

    Q_acc: float = param(
        0.05, "Kalman process noise of the angle (Q_acc, scaled by Δt)", unit="rad²/s", min=0.0, max=1e6
    )
    Q_bias: float = param(
        0.1, "Kalman process noise of the gyro bias (Q_bias, scaled by Δt)", unit="rad²/s³", min=0.0, max=1e6
    )
    R: float = param(0.0006, "Kalman measurement noise of the accelerometer angle", unit="rad²", min=1e-12, max=1e6)
    kalman_form: str = param(
        "rate_input",
        "process model, both with Q = diag(Q_acc, Q_bias)·Δt: 'rate_input' = "
        "x' = B x + [Δt, 0]ᵀ·rate (the thesis' prose: the gyro drives the "
        "prediction); 'no_input' = eq. II.12 read literally, x' = B x (rate "
        "ignored)",
        choices=("rate_input", "no_input"),
    )

    @classmethod
    def thesis(cls) -> "KalmanParams":
        """The thesis preset (§IV.3): Q_acc = 0.05, Q_bias = 0.1, R = 0.0006, the gyro driving the prediction
        (``kalman_form='rate_input'``); the thesis gives no units, the suite reads them as rad²/s, rad²/s³, rad²."""
        return cls.from_dict(dict(Q_acc=0.05, Q_bias=0.1, R=0.0006, kalman_form="rate_input"))


@dataclass(frozen=True)
class ImprovedParams(ParamSpec):
    """Extensions of the improved variant (only active with ``variant='improved'``).  How the defaults were chosen
    and what they score is in docs/filters_robustness.md and docs/benchmarks.md."""

    acc_lowpass_tau: float = param(
        3.0,
        "improved (Madgwick/Mahony): time constant of the low-pass of the raw "
        "specific force in the gyro-strapdown frame before the tilt correction "
        "(0 = off)",
        unit="s",
        min=0.0,
        max=1e3,
    )
    acc_lowpass_tau_uncal: float = param(
        2.0,
        "improved (Madgwick/Mahony, with NMNI): acc_lowpass_tau until a gyro bias "
        "has been adopted at a first rest (a start in motion: the gyro is less "
        "trustworthy while its bias is still learnt in motion); never longer than "
        "acc_lowpass_tau (0 = off: always acc_lowpass_tau)",
        unit="s",
        min=0.0,
        max=1e3,
    )
    mag_tau: float = param(
        20.0,
        "improved (Madgwick/Mahony) 9D: time constant of the heading-only "
        "magnetometer correction; with mag_tau_clean > 0 it applies while the field "
        "is or was recently disturbed (0 = no magnetometer correction)",
        unit="s",
        min=0.0,
        max=1e4,
    )
    mag_tau_clean: float = param(
        9.0,
        "improved 9D: heading-correction time constant while the field has been "
        "undisturbed for mag_clean_time (no magnetic disturbance and no hard-iron "
        "activity); mag_tau applies otherwise; never longer than mag_tau (0 = off: "
        "always mag_tau)",
        unit="s",
        min=0.0,
        max=1e4,
    )
    mag_tau_uncal: float = param(
        4.0,
        "improved 9D (with NMNI): heading-correction time constant until a gyro "
        "bias has been adopted at a first rest (a start in motion: the heading "
        "drifts with the unknown bias); never longer than the one otherwise in "
        "use and never while the field is held off as disturbed (0 = off)",
        unit="s",
        min=0.0,
        max=1e4,
    )
    mag_clean_time: float = param(
        120.0,
        "improved 9D: undisturbed time after a magnetic disturbance or hard-iron "
        "activity before mag_tau_clean applies again",
        unit="s",
        min=0.0,
        max=1e6,
    )
    mag_clean_band: float = param(
        0.5,
        "improved 9D: fraction of the disturbance bands (mag_norm_th, mag_dip_th) "
        "within which the detector's low-passed field norm and dip must stay to "
        "count as clean for mag_tau_clean (needs mag_dist_rejection; without it "
        "only hard-iron activity ends a clean field)",
        unit="1",
        min=0.0,
        max=10.0,
    )
    improved_bias_time: float = param(
        1.0,
        "improved: start-up rest duration for the bias (replaces N; 0 = the NMNI setting)",
        unit="s",
        min=0.0,
        max=1000.0,
    )
    improved_window_time: float = param(
        0.3,
        "improved: first-threshold window duration (replaces n; 0 = the NMNI setting)",
        unit="s",
        min=0.0,
        max=1000.0,
    )
    improved_bias_samples: int = param(
        0,
        "improved: start-up rest samples for the bias as a count (0 = improved_bias_time)",
        unit="samples",
        min=0,
        max=1000000,
    )
    improved_window: int = param(
        0, "improved: first-threshold window as a count (0 = improved_window_time)", unit="samples", min=0, max=1000000
    )
    joint_gating: bool = param(
        True, "improved: gate the three axes jointly (if any axis moves, all pass bias-removed) instead of per axis"
    )
    motion_confirm_samples: int = param(
        2,
        "improved: consecutive moving samples (NMNI threshold exceeded) that "
        "confirm a motion onset from rest; the held-back rates are then "
        "integrated with the confirming sample (1 = off)",
        unit="samples",
        min=1,
        max=100,
    )
    rest_bias_tau: float = param(
        0.0,
        "improved: time constant of a gyro-bias re-estimation while all three axes are stationary (0 = off)",
        unit="s",
        min=0.0,
        max=1e6,
    )
    motion_bias_tau: float = param(
        150.0,
        "improved (Madgwick/Mahony): time constant of the in-motion gyro-bias "
        "estimation from the tilt-correction rate (0 = off)",
        unit="s",
        min=0.0,
        max=1e6,
    )
    motion_bias_max: float = param(
        2.0, "improved: bound of the in-motion bias correction per axis", unit="deg/s", min=0.0, max=100.0
    )
    acc_lowpass_order: int = param(
        2,
        "improved (Madgwick/Mahony): order of the strapdown-frame acc low-pass: "
        "1 = first order (τ = acc_lowpass_tau), 2 = Butterworth with cut-off "
        "√2/(2π·acc_lowpass_tau) as VQF's tauAcc",
        choices=(1, 2),
    )
    output_lead: float = param(
        0.0,
        "improved (Madgwick/Mahony): the published orientation is predicted this far "
        "ahead along the current corrected body rate (output only; compensates a "
        "gyro-vs-accelerometer timing lag of a particular sensor, whose value "
        "comes from a sensor profile, nmni_fusion.profiles; 0 = neutral)",
        unit="s",
        min=-0.1,
        max=0.1,
    )
    acc_init_average: bool = param(
        True,
        "improved: average the strapdown-frame specific force over the first "
        "acc_lowpass_tau seconds and align the tilt with it fully at every sample "
        "(VQF's filter initialisation: a start in motion converges within "
        "acc_lowpass_tau), then the regular low-pass and gain",
    )
    acc_held_strapdown: bool = param(
        True,
        "improved: a repeated (held) accelerometer or magnetometer sample keeps "
        "the strapdown-frame value it had when it was new (a held sample was "
        "measured at that earlier attitude); False = rotate it again with the "
        "current strapdown attitude",
    )
    motion_bias_tau_init: float = param(
        3.0,
        "improved: initial time constant of the in-motion gyro-bias "
        "estimation; it grows with the estimation time up to "
        "motion_bias_tau (a bias adopted at rest starts at motion_bias_tau; "
        "0 = always motion_bias_tau)",
        unit="s",
        min=0.0,
        max=1e6,
    )
    adopt_reaverage: bool = param(
        True,
        "improved (first-rest start-up, with acc_init_average): when a bias is "
        "adopted at a rest, restart the start-up average of the specific force "
        "there (the tilt only)",
    )
    madgwick_step_limit: bool = param(
        True,
        "improved Madgwick: a correction step longer than the remaining tilt "
        "error aligns the tilt exactly instead (Madgwick's normalised gradient "
        "step turns by 2·β·Δt whatever the error, so at rest it overshoots and "
        "chatters by that step: 0.46° per sample at 25 Hz with β = 0.1, 1.8° with β = 0.4)",
    )
    motion_bias_lp_rotation: bool = param(
        True,
        "improved: while the in-motion bias is being learnt (its gain schedule), map "
        "the tilt-correction rate back to the sensor frame through the strapdown "
        "rotation low-passed like the specific force (the rotation the correction "
        "saw, as VQF's motion bias estimate) instead of the current one",
    )
    mag_motion_bias_uncal: bool = param(
        True,
        "improved 9D (with NMNI): until a gyro bias has been adopted at a first "
        "rest, the heading correction's rate feeds the in-motion bias estimation "
        "as the tilt correction's does (the bias about the world vertical, which "
        "the accelerometer cannot see; needs motion_bias_tau > 0; only from a "
        "field the disturbance detector has confirmed and finds undisturbed)",
    )
    mag_init_average: bool = param(
        True,
        "improved 9D: average the first magnetometer headings (correction gain "
        "1, 1/2, 1/3 ... until it falls below the regular gain, as VQF's "
        "kMagInit) instead of taking the first sample's heading",
    )
    mag_dist_rejection: bool = param(
        True,
        "improved 9D: detect magnetic disturbances (field norm / dip off the "
        "reference, after the hard-iron correction) and pause the heading "
        "correction meanwhile (nmni_fusion.magdist, after VQF)",
    )
    mag_hard_iron: bool = param(
        True,
        "improved 9D: track a magnetometer offset that moves with the sensor (a "
        "magnet or iron part on it) once the field leaves its reference, and "
        "correct the field with it (nmni_fusion.hardiron; samples are rejected "
        "until the offset is known); an undisturbed field is never changed",
    )
    mag_hard_iron_init_time: float = param(
        1.0,
        "improved 9D: averaging time of the hard-iron tracker's reference field norm and vertical component at start",
        unit="s",
        min=0.0,
        max=1e3,
    )
    mag_hard_iron_norm_th: float = param(
        0.1,
        "improved 9D: relative field-norm band of an undisturbed field for the hard-iron tracker",
        unit="1",
        min=0.0,
        max=10.0,
    )
    mag_hard_iron_vert_th: float = param(
        0.09,
        "improved 9D: band of the field's vertical component (relative to "
        "the reference norm) of an undisturbed field for the hard-iron "
        "tracker",
        unit="1",
        min=0.0,
        max=10.0,
    )
    mag_hard_iron_onset_time: float = param(
        0.1,
        "improved 9D: time out of the bands before the hard-iron tracker starts estimating an offset",
        unit="s",
        min=0.0,
        max=1e3,
    )
    mag_hard_iron_ok_time: float = param(
        0.5,
        "improved 9D: time the raw field must be back in the bands during a "
        "disturbance before it is used again (the magnet removed)",
        unit="s",
        min=0.0,
        max=1e3,
    )
    mag_hard_iron_confirm_time: float = param(
        2.0,
        "improved 9D: time the offset model must fit (field in the "
        "bands, innovations at the noise level) before the "
        "offset-corrected field is used",
        unit="s",
        min=0.0,
        max=1e3,
    )
    mag_hard_iron_confirm_tilt: float = param(
        45.0,
        "improved 9D: change of tilt over which the offset model must "
        "fit before the offset-corrected field is used (the offset is "
        "observed through tilt changes only)",
        unit="deg",
        min=0.0,
        max=180.0,
    )
    mag_hard_iron_sigma: float = param(
        0.0225,
        "improved 9D: measurement noise of the field's vertical component "
        "for the offset estimate (relative to the reference norm; 1 µT at "
        "45 µT)",
        unit="1",
        min=1e-6,
        max=10.0,
    )
    mag_hard_iron_ok_sigma: float = param(
        0.0225,
        "improved 9D: horizontal uncertainty of the offset estimate "
        "below which the corrected field is used (relative to the "
        "reference norm)",
        unit="1",
        min=1e-6,
        max=10.0,
    )
    mag_norm_th: float = param(
        0.1, "improved 9D: relative field-norm deviation that counts as disturbed", unit="1", min=0.0, max=10.0
    )
    mag_dip_th: float = param(
        10.0, "improved 9D: field dip-angle deviation that counts as disturbed", unit="deg", min=0.0, max=180.0
    )
    mag_min_undisturbed_time: float = param(
        0.5, "improved 9D: undisturbed time before the magnetometer is trusted again", unit="s", min=0.0, max=1e4
    )
    mag_new_time: float = param(
        20.0,
        "improved 9D: moving time of a consistent new field before it replaces the reference",
        unit="s",
        min=0.0,
        max=1e5,
    )
    mag_new_first_time: float = param(
        5.0,
        "improved 9D: the first reference (the first sample's field) is provisional until the field has "
        "stayed within half the disturbance bands of it (at rest: mag_rest_first_time), or a new field "
        "consistent to half the bands has been seen in motion, for this long; "
        "meanwhile the detector decides nothing (the field is used at the regular gain; after VQF's "
        "magNewFirstTime; 0 = the first sample's field is the reference at once)",
        unit="s",
        min=0.0,
        max=1e5,
    )
    mag_rest_first_time: float = param(
        1.0,
        "improved 9D: switched on at rest (below mag_new_min_gyr, no motion yet) the first reference is "
        "confirmed once the field has stayed within half the disturbance bands of it for this long (else "
        "mag_new_first_time)",
        unit="s",
        min=0.0,
        max=1e5,
    )
    mag_max_rejection_time: float = param(
        60.0,
        "improved 9D: longest full rejection of a disturbed magnetometer (then at 1/mag_rejection_factor of the gain)",
        unit="s",
        min=0.0,
        max=1e5,
    )
    mag_rejection_factor: float = param(
        2.0,
        "improved 9D: gain divisor after the rejection time, and the recharge speed of the rejection budget",
        unit="1",
        min=1.0,
        max=1e3,
    )
    mag_ref_tau: float = param(
        20.0,
        "improved 9D: time constant with which the reference norm/dip follow the undisturbed field",
        unit="s",
        min=0.0,
        max=1e5,
    )
    mag_recover_tau: float = param(
        0.0,
        "improved 9D: heading-correction time constant right after a disturbance ends (0 = off: the normal mag_tau)",
        unit="s",
        min=0.0,
        max=1e4,
    )
    mag_current_tau: float = param(
        0.05,
        "improved 9D: low-pass time constant of the current field norm/dip before the disturbance test (0 = none)",
        unit="s",
        min=0.0,
        max=100.0,
    )
    mag_new_min_gyr: float = param(
        20.0,
        "improved 9D: minimum rotation rate for the new-field timer (a new "
        "field is only accepted from samples seen while rotating)",
        unit="deg/s",
        min=0.0,
        max=1e4,
    )
    mag_recover_time: float = param(
        5.0,
        "improved 9D: how long the faster recovery correction runs after a disturbance ends",
        unit="s",
        min=0.0,
        max=1e4,
    )


@dataclass(frozen=True)
class CommonParams(ParamSpec):
    world_frame: str = param(
        "ENU",
        "world frame of the output orientation (imu_tools' lowercase accepted)",
        choices=("ENU", "NED", "NWU", "enu", "ned", "nwu"),
    )
    variant: str = param(
        "thesis",
        "'thesis' = the thesis algorithm; 'improved' = with the rest-phase extensions of ImprovedParams",
        choices=("thesis", "improved"),
    )
    tilt_form: str = param(
        "quaternion",
        "complementary and Kalman: 'quaternion' = the gyro integrates a "
        "quaternion and the tilt (9D: heading) is corrected about world axes from "
        "the accelerometer's gravity direction (magnetometer's north): any "
        "orientation; 'euler' = the thesis' per-axis roll/pitch/yaw form "
        "(singular at pitch ±90°: the Euler rates diverge and roll is undefined)",
        choices=("quaternion", "euler"),
    )


ALGORITHM_SPECS = {
    "madgwick": MadgwickParams,
    "mahony": MahonyParams,
    "complementary": ComplementaryParams,
    "kalman": KalmanParams,
}

#: The specs whose parameters make up the kernels' parameter record (``kernels.FILTER_PARAMS``).
FILTER_SPECS = (
    MadgwickParams,
    MahonyParams,
    ComplementaryParams,
    KalmanParams,
    NmniParams,
    CommonParams,
    ImprovedParams,
)


@dataclass(frozen=True)
class NodeParams(ParamSpec):
    """FusionNode-only parameters (the algorithm parameters come from the specs above)."""

    algorithm: str = param("madgwick", "orientation filter", choices=ALGORITHMS, read_only=True)
    nmni: bool = param(True, "apply NMNI gyro gating before the filter", read_only=True)
    use_mag: bool = param(False, "fuse imu/mag (9D) when available", read_only=True)
    constant_dt: float = param(
        0.0, "if > 0, use this Δt instead of header stamp differences", unit="s", min=0.0, max=10.0
    )
    max_gap: float = param(1.0, "a stamp gap larger than this resets the filter", unit="s", min=0.0, max=1e6)
    orientation_stddev: float = param(
        0.01, "stddev written to orientation_covariance (diagonal)", unit="rad", min=0.0, max=10.0
    )
    publish_tf: bool = param(False, "broadcast a TF world_frame_id -> child frame (needs tf2_msgs)", read_only=True)
    reverse_tf: bool = param(False, "publish the inverse transform (sensor frame as parent)", read_only=True)
    world_frame_id: str = param("odom", "frame_id of the world frame for TF", read_only=True)
    bias_state_file: str = param(
        "",
        "JSON file with the last gyro bias adopted at rest per sensor, keyed by the "
        "input's frame_id: the filter starts from it and the file is updated when a "
        "new bias is adopted ('' = off: start from 0)",
        read_only=True,
    )
    stale_timeout: float = param(1.0, "diagnostics ERROR when no input for this long", unit="s", min=0.01, max=1e6)
    mag_timeout: float = param(1.0, "ignore a mag sample older than this", unit="s", min=0.0, max=1e6)
    expected_rate_hz: float = param(
        0.0,
        "expected imu/data_raw rate: FrequencyStatus checks of imu/data_raw and imu/data (0 = no check)",
        unit="Hz",
        min=0.0,
        max=100000.0,
        read_only=True,
    )
    rate_tolerance: float = param(
        0.1, "FrequencyStatus tolerance of the rate checks", unit="1", min=0.0, max=0.9, read_only=True
    )
    # imu_filter_madgwick's output options (same names, same behaviour; see nmni_fusion.imu_tools_compat)
    mag_bias_x: float = param(0.0, "hard-iron bias subtracted from imu/mag x (imu_tools)", unit="T", min=-1.0, max=1.0)
    mag_bias_y: float = param(0.0, "hard-iron bias subtracted from imu/mag y (imu_tools)", unit="T", min=-1.0, max=1.0)
    mag_bias_z: float = param(0.0, "hard-iron bias subtracted from imu/mag z (imu_tools)", unit="T", min=-1.0, max=1.0)
    yaw_offset: float = param(
        0.0,
        "yaw added to the output orientation about the world z axis (imu_tools)",
        unit="rad",
        min=-2 * math.pi,
        max=2 * math.pi,
    )
    declination: float = param(
        0.0,
        "magnetic declination, subtracted from the output yaw (imu_tools)",
        unit="rad",
        min=-2 * math.pi,
        max=2 * math.pi,
    )
    remove_gravity_vector: bool = param(
        False, "subtract gravity (from the estimated orientation) from imu/data linear_acceleration (imu_tools)"
    )
    stateless: bool = param(
        False, "publish the acc (+mag) orientation of each sample instead of the filter (imu_tools)", read_only=True
    )
    publish_debug_topics: bool = param(
        False, "also publish imu/rpy/filtered and imu/rpy/raw (acc+mag orientation) as imu_tools does", read_only=True
    )
    tf_child_frame_id: str = param(
        "",
        "child frame of the TF ('' = the input's frame_id, as imu_tools); e.g. "
        "base_link: world -> base_link through tf_mount_rpy",
        read_only=True,
    )
    tf_mount_rpy: tuple = param(
        [0.0, 0.0, 0.0],
        "orientation of the sensor frame in tf_child_frame_id (the sensor's mount_rpy)",
        unit="rad",
        min=-2 * math.pi,
        max=2 * math.pi,
        length=3,
        read_only=True,
    )


#: The thesis' start-up as parameters: the sensor assumed at rest at power-up, N = 100 and n = 10 samples
#: (``make_config(..., **THESIS_STARTUP)``).  :data:`THESIS_STARTUP_IMPROVED`: the same start-up with the improved
#: variant's windows as sample counts (1000 and 500, its windows before they were durations).
THESIS_STARTUP = dict(nmni_startup="rest_at_power_up", nmni_bias_samples=100, nmni_window=10)
THESIS_STARTUP_IMPROVED = dict(THESIS_STARTUP, improved_bias_samples=1000, improved_window=500)

#: The recommended settings, the ones the node ships with (``nmni-fusion``, config/nmni_fusion.yaml): the improved
#: variant (strapdown-frame accelerometer low-pass, in-motion gyro bias, first-rest start-up, heading-only
#: magnetometer) with β = 0.1 for Madgwick (Mahony keeps Kp/Ki); neutral sensor timing.  In the improved Madgwick β
#: caps the rate (2β) at which the tilt follows the low-passed specific force; the low-pass sets the response, so
#: raising β from 0.02 to 0.1 leaves the robustness matrix and BROAD all but unchanged, and 0.1 keeps a start in
#: motion with a gyro bias of several °/s from running away (nmni_fusion/README.md).  The specs' own defaults
#: are the thesis' values (the batch API's defaults and the thesis reproduction); ``estimate(..., **RECOMMENDED)``
#: runs the node's settings offline.
RECOMMENDED = dict(variant="improved", beta=0.1)
#: The thesis' filter settings spelled out (the specs' defaults): the plain variant, Madgwick β = 0.40.
THESIS_FILTER = dict(variant="thesis", beta=0.40)


def check_kw(spec_list, params: dict) -> dict:
    """Split ``params`` over the given specs; raise ParamError naming an unknown parameter."""
    known = {n: s for s in spec_list for n in s.names()}
    for k in params:
        if k not in known:
            raise ParamError(k, "unknown parameter; known: " + ", ".join(known))
    return {s.__name__: s.from_dict({k: v for k, v in params.items() if known[k] is s}) for s in spec_list}
