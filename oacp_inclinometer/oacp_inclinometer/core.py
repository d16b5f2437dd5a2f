"""The inclinometer core: LP -> temperature compensation -> tilt (formula or LUT) -> OACP, fusion,
Kalman_acc and Kalman (with gyro).  Pure numpy/numba, no ROS.  The order is the thesis' Fig. V.7
(``temperature_stage='after_lp'``, default); ``'before_lp'`` compensates the raw channels before the LP.

One object, two entry points over the same kernels and the same state::

    inc = Inclinometer(InclinometerParams(), calibration=None)
    r = inc.process(t, acc, temperature=None, gyr=None)   # arrays: t (N,) s, acc (N,3) m/s² REP-103
    r.angles['oacp'] -> (N, 2) [roll, pitch] rad (NaN on skipped rows), r.accepted (N,) bool
    out = inc.update(t, acc, temperature, gyr)           # one sample -> {'lp': (roll, pitch), ...} or None

Calling ``update`` N times gives the same numbers as one ``process`` over the N samples.

Filters (angles in rad; channels X = a_y/g, Y = a_x/g, Z = a_z/g, see :mod:`oacp_inclinometer.tilt`):

* ``lp``: tilt of the LP-filtered channels.
* ``oacp``: roll recomputed from the LP channels only when ΔY < ΔY_th, pitch only when ΔX < ΔX_th,
  otherwise held; thresholds adapt per window (:func:`oacp_inclinometer.kernels.oacp_kernel`).
* ``fusion``: β·OACP + (1 − β)·LP per axis.
* ``kalman_acc`` (no gyro): the per-axis angle+bias Kalman filter of :mod:`nmni_fusion.kalman` with the
  *OACP angle increment* as the prediction input, ``u[n] = (θ_OACP[n] − θ_OACP[n−1])/Δt``, and the LP
  angle as the measurement, ``z[n] = θ_LP[n]``.  While OACP holds (vibration) the prediction stands
  still and the filter smooths the LP angle; during genuine motion OACP moves and the prediction follows.
* ``kalman`` (gyro): the same filter with the gyro Euler rates (roll' = ωx + sinφ·tanθ·ωy + cosφ·tanθ·ωz,
  pitch' = cosφ·ωy − sinφ·ωz, at the LP angles) as input and the LP angle as measurement.

Mounting (``mount_rpy_deg``): the sensor may sit in any orientation in the inclinometer's reference frame; acc and
gyro are rotated into that frame first, and every angle is the reference frame's.  Range, in any mounting:
``tilt_formula='atan2'`` roll ±180°, pitch ±90°; ``'single_axis'`` (the thesis' arcsin/arccos per axis) ±90° per
axis; the ``kalman`` filter's Euler rates are singular at pitch ±90° of the reference frame.  A LUT calibration is
recorded through the same mounting (its keys are reference-frame channels).

Skipped samples (counted in :attr:`Inclinometer.counters`): non-finite acceleration / gyro / stamp,
| |a| − 1 g | > ``acc_norm_tolerance``, a stamp not later than the last accepted one.  A gap longer than
``max_gap`` resets the filter states (the adaptive thresholds are kept).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from imu_driver.common.quaternion import quat_from_rpy, quat_to_matrix

from nmni_fusion.kernels import KF_FORMS, kalman_batch_kernel

from .calibration import LUT_METHODS, Lut, TemperatureModel
from .kernels import LP_STATE, OACP_STATE, lp_kernel, oacp_kernel
from .params import FILTERS, InclinometerParams
from .store import Calibration
from .tilt import channels_from_acc, tilt

__all__ = ["Inclinometer", "InclinometerResult", "FILTERS", "lp_alpha", "lp_cutoff_hz"]


def lp_alpha(mode: str, alpha: float, f_cut: float, dt):
    """α of Y = α·y[n−1] + (1 − α)·x[n] per sample interval ``dt`` (s, scalar or array) for ``lp_mode``:
    'alpha' = ``alpha``; 'f_cut' = the thesis' α = τ/(τ + Δt), τ = 1/f_cut (IV.2, IV.3); 'f_3db' = the α whose
    real −3 dB frequency is ``f_cut``: |H|² = (1 − α)²/(1 − 2α·cos ω + α²) = ½ at ω = 2π·f_cut·Δt gives
    α = (2 − cos ω) − √((2 − cos ω)² − 1); ω ≥ π (f_cut ≥ ODR/2) gives α = 0 (no filtering)."""
    dt = np.maximum(np.asarray(dt, float), 0.0)
    if mode == "alpha":
        return np.full(dt.shape, float(alpha))
    if mode == "f_cut":
        tau = 1.0 / f_cut
        return tau / (tau + dt)
    if mode == "f_3db":
        w = 2.0 * np.pi * f_cut * dt
        c = np.where(w < np.pi, np.cos(np.minimum(w, np.pi)), -1.0)
        a = (2.0 - c) - np.sqrt((2.0 - c) ** 2 - 1.0)
        return np.where(w < np.pi, a, 0.0)
    raise ValueError(f"unknown lp_mode {mode!r}; allowed: alpha, f_cut, f_3db")


def lp_cutoff_hz(alpha: float, rate: float) -> float:
    """The real −3 dB frequency (Hz) of the LP with coefficient ``alpha`` at ``rate`` (Hz); ``inf`` for α = 0."""
    if alpha <= 0.0:
        return float("inf")
    # |H|² = ½  ⇔  cos ω = (4α − 1 − α²)/(2α)
    c = (4.0 * alpha - 1.0 - alpha * alpha) / (2.0 * alpha)
    return float(np.arccos(np.clip(c, -1.0, 1.0)) * rate / (2.0 * np.pi))


MG = 1e-3  # g per mg
_VIB_TAU = 1.0  # s, time constant of the vibration-level RMS


@dataclass
class InclinometerResult:
    t: np.ndarray
    accepted: np.ndarray
    angles: dict = field(default_factory=dict)  # filter -> (N, 2) rad
    thresholds_mg: np.ndarray | None = None  # (N, 2) [ΔX_th, ΔY_th] in force
    lp: np.ndarray | None = None  # (N, 3) LP channels (g)
    vibration_mg: np.ndarray | None = None  # (N, 3) RMS of raw − LP per channel (mg)


class _Kalman2:
    """Roll and pitch angle+bias filters driven through nmni_fusion's kernel (state carried)."""

    def __init__(self):
        self.state = np.zeros((2, 6))
        self.init = [False, False]

    def reset(self):
        self.state[:] = 0.0
        self.init = [False, False]

    def run(self, z, u, dt, p):
        out = np.empty_like(z)
        bias = np.empty(z.shape[0])
        for k in range(2):
            s = self.state[k]
            zk = np.ascontiguousarray(z[:, k])
            uk = np.ascontiguousarray(u[:, k])
            th = np.empty(z.shape[0])
            kalman_batch_kernel(s, zk, uk, dt, p.Q_acc, p.Q_bias, p.R, self.init[k], th, bias, KF_FORMS[p.kalman_form])
            if z.shape[0]:
                self.init[k] = True
            out[:, k] = th
        return out


def mount_matrix(rpy_deg) -> np.ndarray | None:
    """Rotation matrix of the sensor frame in the reference frame (``v_ref = R v_sensor``) for ``mount_rpy_deg``;
    None for the identity (the samples are then used as they are, unrounded)."""
    r, p, y = (math.radians(float(v)) for v in rpy_deg)
    if r == 0.0 and p == 0.0 and y == 0.0:
        return None
    return quat_to_matrix(quat_from_rpy(r, p, y))


class Inclinometer:
    """See the module docstring.  ``calibration`` brings the LUT and the temperature model."""

    def __init__(
        self,
        params: InclinometerParams | None = None,
        calibration: Calibration | None = None,
        *,
        lut_method: str = "linear",
        temperature_compensation: bool = True,
        **overrides,
    ):
        p = params if params is not None else InclinometerParams()
        if overrides:
            p = p.replace(**overrides)
        self.params = p
        self._mount = mount_matrix(p.mount_rpy_deg)
        self.calibration = calibration
        self.lut: Lut | None = calibration.lut if calibration is not None else None
        self.temp_model: TemperatureModel = calibration.temperature if calibration is not None else TemperatureModel()
        if lut_method not in LUT_METHODS:
            raise ValueError(
                f"lut_method {lut_method!r} not allowed; allowed: " + ", ".join(repr(m) for m in LUT_METHODS)
            )
        self.lut_method = lut_method
        self.temperature_compensation = bool(temperature_compensation)
        self.th = np.array([p.oacp_dx_th, p.oacp_dy_th]) * MG
        self.counters = {"accepted": 0, "nonfinite": 0, "norm": 0, "non_monotonic": 0, "resets": 0}
        self.threshold_updates = 0
        self.reset()

    # ---- state ----------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Reset the filter states (keeps the adaptive thresholds and the counters)."""
        self.lp_state = np.zeros(LP_STATE)
        self.vib_state = np.zeros(LP_STATE)
        old = getattr(self, "oacp_state", None)
        if old is not None:
            self.threshold_updates += int(old[9])
        self.oacp_state: np.ndarray = np.zeros(OACP_STATE)
        self.oacp_last = np.zeros(2)
        self.kacc = _Kalman2()
        self.kgyr = _Kalman2()
        self.t_last: float | None = None
        self.temp_last = np.nan

    def set_params(self, params: InclinometerParams) -> None:
        """Run-time change (β, thresholds, LP, Kalman noises...); a changed ``oacp_dx_th`` / ``oacp_dy_th``
        overwrites the current adaptive threshold of that axis."""
        old = self.params
        if params.oacp_dx_th != old.oacp_dx_th:
            self.th[0] = params.oacp_dx_th * MG
        if params.oacp_dy_th != old.oacp_dy_th:
            self.th[1] = params.oacp_dy_th * MG
        self.params = params
        self._mount = mount_matrix(params.mount_rpy_deg)

    @property
    def thresholds_mg(self) -> tuple[float, float]:
        return float(self.th[0] / MG), float(self.th[1] / MG)

    @property
    def skipped(self) -> int:
        c = self.counters
        return c["nonfinite"] + c["norm"] + c["non_monotonic"]

    @property
    def vibration_mg(self) -> np.ndarray:
        return np.sqrt(np.maximum(self.vib_state[1:4], 0.0)) / MG

    @property
    def n_threshold_updates(self) -> int:
        return self.threshold_updates + int(self.oacp_state[9])

    # ---- tilt -----------------------------------------------------------------------------------------
    def angles_from_lp(self, ch_lp: np.ndarray):
        """(roll, pitch) rad of LP channels: the LUT when calibrated, else the tilt formula."""
        if self.lut is not None:
            return self.lut.angles(ch_lp, self.lut_method)
        return tilt(ch_lp, self.params.tilt_formula)

    # ---- input checks ---------------------------------------------------------------------------------
    def _accept(self, t, ch, gyr):
        finite = np.isfinite(t) & np.all(np.isfinite(ch), axis=1)
        if gyr is not None:
            finite &= np.all(np.isfinite(gyr), axis=1)
        norm = np.linalg.norm(np.where(np.isfinite(ch), ch, 0.0), axis=1)
        norm_ok = np.abs(norm - 1.0) <= self.params.acc_norm_tolerance
        ok = finite & norm_ok
        prev = -np.inf if self.t_last is None else self.t_last
        tt = np.where(ok, t, -np.inf)
        cm = np.maximum.accumulate(np.concatenate(((prev,), tt)))[:-1]
        mono = t > cm
        acc = ok & mono
        self.counters["nonfinite"] += int(np.count_nonzero(~finite))
        self.counters["norm"] += int(np.count_nonzero(finite & ~norm_ok))
        self.counters["non_monotonic"] += int(np.count_nonzero(ok & ~mono))
        self.counters["accepted"] += int(np.count_nonzero(acc))
        return acc

    # ---- processing -----------------------------------------------------------------------------------
    def process(self, t, acc, temperature=None, gyr=None) -> InclinometerResult:
        """Arrays: ``t`` (N,) s, ``acc`` (N,3) m/s² (REP-103 sensor frame), ``temperature`` (N,) °C or None
        (NaN = no new reading), ``gyr`` (N,3) rad/s or None (no Kalman output)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = t.size
        a = np.asarray(acc, dtype=float).reshape(n, 3)
        g = None if gyr is None else np.asarray(gyr, dtype=float).reshape(n, 3)
        if self._mount is not None:  # sensor frame -> the inclinometer's reference frame
            a = a @ self._mount.T
            g = None if g is None else g @ self._mount.T
        ch_raw = channels_from_acc(a, self.params.gravity)
        temp = np.full(n, np.nan) if temperature is None else np.atleast_1d(np.asarray(temperature, float))
        names = [f for f in FILTERS if f != "kalman" or g is not None]
        res = InclinometerResult(
            t=t,
            accepted=np.zeros(n, bool),
            angles={f: np.full((n, 2), np.nan) for f in names},
            thresholds_mg=np.full((n, 2), np.nan),
            lp=np.full((n, 3), np.nan),
            vibration_mg=np.full((n, 3), np.nan),
        )
        if n == 0:
            return res
        ok = self._accept(t, ch_raw, g)
        res.accepted = ok
        idx = np.flatnonzero(ok)
        if idx.size == 0:
            return res
        # split at gaps > max_gap (and at a gap from the previous call)
        tt = t[idx]
        prev = self.t_last
        gaps = np.diff(np.concatenate(((tt[0] if prev is None else prev,), tt))) > self.params.max_gap
        cuts = np.flatnonzero(gaps)
        seg_bounds = np.concatenate(((0,), cuts, (idx.size,)))
        for a, b in zip(seg_bounds[:-1], seg_bounds[1:]):
            if b <= a:
                continue
            if gaps[a]:
                self.counters["resets"] += 1
                self.reset()
            sl = idx[a:b]
            self._run(sl, t, ch_raw, temp, g, res)
        return res

    def _run(self, sl, t, ch_raw, temp, g, res):
        p = self.params
        ts = t[sl]
        dt = np.diff(np.concatenate(((ts[0] if self.t_last is None else self.t_last,), ts)))
        # temperature: forward-fill the latest reading
        tp = temp[sl].copy()
        if np.isnan(tp[0]):
            tp[0] = self.temp_last
        if np.any(np.isnan(tp)):
            good = np.flatnonzero(~np.isnan(tp))
            fill = np.maximum.accumulate(np.where(np.isnan(tp), -1, np.arange(tp.size)))
            tp = np.where(fill >= 0, tp[np.maximum(fill, 0)], np.nan) if good.size else tp
        self.temp_last = float(tp[-1])
        ch = ch_raw[sl]
        compensate = self.temperature_compensation and self.temp_model.model != "none"
        if compensate and p.temperature_stage == "before_lp":
            ch = ch - self.temp_model.bias(tp)
        # LP
        alpha = lp_alpha(p.lp_mode, p.lp_alpha, p.lp_f_cut, np.broadcast_to(dt, ts.shape))
        lp = np.empty_like(ch)
        lp_kernel(np.ascontiguousarray(ch), alpha, self.lp_state, lp)
        # vibration level: exponential mean of (raw − LP)² with a 1 s time constant
        resid = (ch - lp) ** 2
        va = np.exp(-np.maximum(dt, 0.0) / _VIB_TAU)
        vib = np.empty_like(resid)
        lp_kernel(np.ascontiguousarray(resid), va, self.vib_state, vib)
        if compensate and p.temperature_stage == "after_lp":
            # thesis Fig. V.7: LP -> temperature -> LUT (the LP state stays on the raw channels)
            lp = lp - self.temp_model.bias(tp)
        roll_lp, pitch_lp = self.angles_from_lp(lp)
        ang_lp = np.column_stack([roll_lp, pitch_lp])
        # OACP
        m = ts.size
        upd_r = np.zeros(m, np.bool_)
        upd_p = np.zeros(m, np.bool_)
        th_out = np.empty((m, 2))
        prev_oacp = self.oacp_last.copy()
        had = self.oacp_state[0] != 0.0
        oacp_kernel(
            np.ascontiguousarray(lp[:, 0]),
            np.ascontiguousarray(lp[:, 1]),
            ts,
            self.th,
            self.oacp_state,
            p.oacp_th_step * MG,
            p.oacp_th_min * MG,
            p.oacp_th_max * MG,
            p.oacp_window,
            p.oacp_count_fraction,
            p.oacp_adaptive,
            p.oacp_delta == "signed",
            upd_r,
            upd_p,
            th_out,
        )
        ang_o = np.empty((m, 2))
        for k, upd in enumerate((upd_r, upd_p)):
            last = np.maximum.accumulate(np.where(upd, np.arange(m), -1))
            ang_o[:, k] = np.where(last >= 0, ang_lp[np.maximum(last, 0), k], self.oacp_last[k])
        self.oacp_last = ang_o[-1].copy()
        fus = p.fusion_beta * ang_o + (1.0 - p.fusion_beta) * ang_lp
        # Kalman_acc: OACP increments drive the prediction, LP angle is the measurement
        d_o = np.diff(np.concatenate(((prev_oacp if had else ang_o[0])[None, :], ang_o)), axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(dt[:, None] > 0, d_o / np.where(dt > 0, dt, 1.0)[:, None], 0.0)
        dtc = np.ascontiguousarray(np.maximum(dt, 0.0))
        kacc = self.kacc.run(ang_lp, u, dtc, p)
        out = res.angles
        out["lp"][sl] = ang_lp
        out["oacp"][sl] = ang_o
        out["fusion"][sl] = fus
        out["kalman_acc"][sl] = kacc
        if g is not None:
            gs = g[sl]
            phi, th = ang_lp[:, 0], np.clip(ang_lp[:, 1], -np.radians(89.0), np.radians(89.0))
            rr = gs[:, 0] + np.sin(phi) * np.tan(th) * gs[:, 1] + np.cos(phi) * np.tan(th) * gs[:, 2]
            pr = np.cos(phi) * gs[:, 1] - np.sin(phi) * gs[:, 2]
            out["kalman"][sl] = self.kgyr.run(ang_lp, np.column_stack([rr, pr]), dtc, p)
        res.thresholds_mg[sl] = th_out / MG
        res.lp[sl] = lp
        res.vibration_mg[sl] = np.sqrt(np.maximum(vib, 0.0)) / MG
        self.t_last = float(ts[-1])

    def update(self, t: float, acc, temperature: float | None = None, gyr=None) -> dict | None:
        """One sample; returns ``{filter: (roll, pitch)}`` (rad) or None when the sample was skipped."""
        r = self.process(
            np.array([t], float),
            np.asarray(acc, float).reshape(1, 3),
            None if temperature is None else np.array([temperature], float),
            None if gyr is None else np.asarray(gyr, float).reshape(1, 3),
        )
        if not r.accepted[0]:
            return None
        return {k: (float(v[0, 0]), float(v[0, 1])) for k, v in r.angles.items()}
