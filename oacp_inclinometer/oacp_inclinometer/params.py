"""Parameter specs of oacp_inclinometer: one frozen dataclass per algorithm, the single source of truth.

Thesis defaults are the defaults: LP α = 0.9, OACP thresholds start at 1 mg and move by 0.2 mg per 1 s
window when a counter reaches ODR/3, fusion β = 0.2, Kalman Q_bias = 0.1, Q_acc = 0.05, R = 0.0006
(the Kalman spec is :class:`nmni_fusion.params.KalmanParams`, reused, not retyped).

:class:`InclinometerNodeParams` combines every spec by inheritance, so the node, the shipped YAML and
the README table all come from the same field declarations.  Pure python, no ROS import.
"""

from __future__ import annotations

from dataclasses import dataclass

from imu_driver.common.params import ParamError, ParamSpec, param
from nmni_fusion.params import KalmanParams

__all__ = [
    "TiltParams",
    "LowPassParams",
    "OacpParams",
    "FusionParams",
    "KalmanParams",
    "InputParams",
    "NodeParams",
    "InclinometerParams",
    "InclinometerNodeParams",
    "FILTERS",
    "ParamError",
    "GRAVITY",
]

GRAVITY = 9.80665
FILTERS = ("lp", "oacp", "fusion", "kalman_acc", "kalman")


@dataclass(frozen=True)
class TiltParams(ParamSpec):
    """Tilt from calibrated acceleration (channels X = roll axis, Y = pitch axis, in g)."""

    tilt_formula: str = param(
        "single_axis",
        "tilt formula: 'single_axis' = thesis roll = asin(X), pitch = "
        "acos(Y) - 90 deg; 'atan2' = roll = atan2(X, Z), pitch = "
        "atan2(-Y, hypot(X, Z))",
        choices=("single_axis", "atan2"),
    )


@dataclass(frozen=True)
class LowPassParams(ParamSpec):
    """First-order low-pass Y = α·y[t−1] + (1 − α)·y[t] on each acceleration channel."""

    lp_mode: str = param(
        "alpha",
        "'alpha' = use lp_alpha as is; 'f_cut' = the thesis' IV.2/IV.3 form α = τ/(τ + Δt), "
        "τ = 1/lp_f_cut (its real −3 dB cut-off is far below lp_f_cut: 1.45 Hz for 10 Hz "
        "at 50 Hz ODR); 'f_3db' = α chosen so that the real −3 dB cut-off is lp_f_cut",
        choices=("alpha", "f_cut", "f_3db"),
    )
    lp_alpha: float = param(0.9, "low-pass α (thesis: 0.9 at 119 Hz)", unit="1", min=0.0, max=0.9999)
    temperature_stage: str = param(
        "after_lp",
        "where the temperature compensation acts: 'after_lp' = thesis "
        "Fig. V.7 order LP -> temperature -> LUT; 'before_lp' = on the raw "
        "channels before the LP",
        choices=("after_lp", "before_lp"),
    )
    lp_f_cut: float = param(
        10.0,
        "low-pass frequency for lp_mode 'f_cut' (the thesis' nominal f_cut of IV.2; "
        "§V.2.1: 10 Hz at 50 Hz ODR, α = 0.833, real −3 dB cut-off 1.45 Hz) or 'f_3db' "
        "(the real −3 dB cut-off; at or above ODR/2 the LP passes the samples through)",
        unit="Hz",
        min=0.001,
        max=10000.0,
    )


@dataclass(frozen=True)
class OacpParams(ParamSpec):
    """OACP cross-axis gating with the Table IV.1 adaptive thresholds."""

    oacp_dx_th: float = param(
        1.0,
        "initial ΔX_th (gates pitch); setting it at run time overwrites the current adaptive value",
        unit="mg",
        min=0.001,
        max=1000.0,
    )
    oacp_dy_th: float = param(
        1.0,
        "initial ΔY_th (gates roll); setting it at run time overwrites the current adaptive value",
        unit="mg",
        min=0.001,
        max=1000.0,
    )
    oacp_delta: str = param(
        "abs",
        "Δ form: 'abs' = thesis ΔX = ||X[n]| − |X[n−1]|| (folds at 0 g: a sign change "
        "of equal size gives Δ = 0); 'signed' = |X[n] − X[n−1]|",
        choices=("abs", "signed"),
    )
    oacp_adaptive: bool = param(True, "update the thresholds per window (Table IV.1)")
    oacp_th_step: float = param(0.2, "threshold step per window", unit="mg", min=0.0, max=100.0)
    oacp_th_min: float = param(0.2, "lower bound of the adaptive thresholds (> 0)", unit="mg", min=0.001, max=1000.0)
    oacp_th_max: float = param(100.0, "upper bound of the adaptive thresholds", unit="mg", min=0.001, max=1000.0)
    oacp_window: float = param(1.0, "threshold-update window", unit="s", min=0.01, max=3600.0)
    oacp_count_fraction: float = param(
        1.0 / 3.0,
        "a counter qualifies at this fraction of the window's samples (ODR/3 for a 1 s window)",
        unit="1",
        min=0.0,
        max=1.0,
    )

    def validate(self) -> None:
        if self.oacp_th_min > self.oacp_th_max:
            raise ParamError("oacp_th_min", f"{self.oacp_th_min} must not exceed oacp_th_max ({self.oacp_th_max})")


@dataclass(frozen=True)
class FusionParams(ParamSpec):
    fusion_beta: float = param(0.2, "fusion weight β: angle = β·OACP + (1 − β)·LP", unit="1", min=0.0, max=1.0)


@dataclass(frozen=True)
class InputParams(ParamSpec):
    """Sample acceptance (bad samples are skipped and counted)."""

    gravity: float = param(
        GRAVITY, "gravity used to express acceleration in g", unit="m/s²", min=1.0, max=20.0, read_only=True
    )
    acc_norm_tolerance: float = param(
        0.8, "skip a sample whose | |a| − 1 g | exceeds this", unit="g", min=0.0, max=100.0
    )
    max_gap: float = param(1.0, "a stamp gap larger than this resets the filters", unit="s", min=0.0, max=1e6)
    mount_rpy_deg: tuple = param(
        [0.0, 0.0, 0.0],
        "orientation of the sensor in the inclinometer's reference frame (roll, pitch, yaw, ZYX): "
        "acceleration and gyro are rotated into the reference frame before every filter, and roll and "
        "pitch are the reference frame's (e.g. mounted on end, x up: [0, -90, 0]); any mounting",
        unit="deg",
        min=-360.0,
        max=360.0,
        length=3,
    )


@dataclass(frozen=True)
class InclinometerParams(InputParams, TiltParams, LowPassParams, OacpParams, FusionParams, KalmanParams):
    """Everything the pure core :class:`oacp_inclinometer.core.Inclinometer` needs."""

    def validate(self) -> None:
        OacpParams.validate(self)

    def sub(self, spec: type[ParamSpec]) -> ParamSpec:
        """The values of one algorithm spec."""
        return spec.from_dict({n: getattr(self, n) for n in spec.names()})


@dataclass(frozen=True)
class NodeParams(ParamSpec):
    """InclinometerNode-only parameters."""

    output_filter: str = param("oacp", "filter published on 'inclination'", choices=FILTERS)
    enable_lp: bool = param(True, "publish inclination/lp", read_only=True)
    enable_oacp: bool = param(True, "publish inclination/oacp", read_only=True)
    enable_fusion: bool = param(True, "publish inclination/fusion", read_only=True)
    enable_kalman_acc: bool = param(True, "publish inclination/kalman_acc", read_only=True)
    enable_kalman: bool = param(
        True, "publish inclination/kalman (only while the input carries a gyro)", read_only=True
    )
    calibration_file: str = param("", "calibration store (oacp-calibrate); empty = uncalibrated (WARN)", read_only=True)
    lut_method: str = param(
        "linear",
        "LUT look-up: 'linear' interpolation (default: sub-step error), "
        "'midpoint' = nearest key (true midpoints), 'thesis' = eq. V.3 as written "
        "(boundary a quarter step from the key nearer to 0 g)",
        choices=("linear", "midpoint", "thesis"),
    )
    temperature_compensation: bool = param(True, "apply the file's temperature calibration")
    temperature_timeout: float = param(5.0, "a temperature older than this is not used", unit="s", min=0.0, max=1e6)
    frame_id: str = param("", "frame_id of the outputs (empty = the input's)", read_only=True)
    expected_rate_hz: float = param(
        0.0,
        "expected imu/data_raw rate: FrequencyStatus checks of imu/data_raw and inclination (0 = no check)",
        unit="Hz",
        min=0.0,
        max=100000.0,
        read_only=True,
    )
    stale_timeout: float = param(1.0, "diagnostics WARN when no input for this long", unit="s", min=0.01, max=1e6)


@dataclass(frozen=True)
class InclinometerNodeParams(NodeParams, InclinometerParams):
    """All parameters of :class:`oacp_inclinometer.node.InclinometerNode` (the shipped YAML)."""

    def validate(self) -> None:
        InclinometerParams.validate(self)

    def core(self) -> InclinometerParams:
        core = self.sub(InclinometerParams)
        assert isinstance(core, InclinometerParams)
        return core
