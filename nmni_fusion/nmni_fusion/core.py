"""Per-sample API (drives the node) on top of the numba kernels shared with :mod:`nmni_fusion.batch`.

``OrientationFilter(algorithm, nmni, **params).update(gyr, acc, mag, dt)`` processes one sample with
exactly the kernel the batch loop runs, so both paths agree to rounding (tested to 1e-9).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from imu_driver.common.params import ParamError
from imu_driver.common.quaternion import quat_conj, quat_mul, quat_mul_scalar, quat_to_rpy, world_frame_quat

from . import kernels as K
from .params import ALGORITHM_SPECS, ALGORITHMS, CommonParams, ImprovedParams, NmniParams, check_kw

__all__ = ["OrientationFilter", "FilterConfig", "make_config", "tf_rotation", "STATUS_NAMES"]

STATUS_NAMES = {K.OK: "ok", K.GYRO_ONLY: "gyro_only", K.SKIPPED: "skipped"}
_F64 = np.dtype(np.float64)
#: Samples kept while the rate is not yet known (a first sample without Δt), to be run again once it is.
PENDING_MAX = 8


class FilterConfig:
    """Validated parameters of one filter instance packed for the kernels."""

    def __init__(self, algorithm: str, nmni: bool, specs: dict, rate: float | None = None):
        self.algorithm = algorithm
        self.nmni = bool(nmni)
        self.specs = specs
        alg = specs[ALGORITHM_SPECS[algorithm].__name__]
        nm: NmniParams = specs["NmniParams"]
        imp: ImprovedParams = specs["ImprovedParams"]
        common: CommonParams = specs["CommonParams"]
        improved = common.variant == "improved"

        # N and n: a duration (s) or a sample count; durations need the sampling rate (``rate``; the per-sample
        # filter resolves them from the first Δt, :meth:`for_rate`)
        # a sample count (> 0) wins over a duration; the improved variant's own settings over NMNI's
        def pick(n_imp, t_imp, n_nm, t_nm):
            if improved and n_imp > 0:
                return 0.0, n_imp
            if improved and t_imp > 0:
                return t_imp, 0
            return (0.0, n_nm) if n_nm > 0 else (t_nm, 0)

        t_bias, n_bias = pick(
            imp.improved_bias_samples, imp.improved_bias_time, nm.nmni_bias_samples, nm.nmni_bias_time
        )
        t_win, n_win = pick(imp.improved_window, imp.improved_window_time, nm.nmni_window, nm.nmni_window_time)
        self.bias_time, self.window_time = t_bias, t_win
        self.rate = None
        if rate is not None and rate > 0 and math.isfinite(rate):
            self.rate = float(rate)
            if t_bias > 0:
                n_bias = max(1, int(round(t_bias * rate)))
            if t_win > 0:
                n_win = max(1, int(round(t_win * rate)))
        #: True when N and n are known (sample counts, or durations with a rate)
        self.resolved = n_bias > 0 and n_win > 0
        n_bias, n_win = max(n_bias, 1), max(n_win, 1)
        specs_used = [alg, nm, common, imp]
        #: the kernels' parameter record (``kernels.FILTER_PARAMS``, derived from the specs), packed
        self.fp = K.PARAMS.pack(
            specs_used,
            nmni=int(nmni),
            improved=int(improved),
            n_bias=n_bias,
            window=n_win,
            bias_by_time=int(t_bias > 0),
            window_by_time=int(t_win > 0),
        )
        #: ``fp`` with NMNI off: used for samples before the rate is known (a first sample with Δt = 0), so that no
        #: calibration runs with unresolved windows
        self.fp_pending = self.fp.copy()
        K.params_view(self.fp_pending).nmni = 0
        #: ``fp`` as named fields (read-only use: tools and tests)
        self.record = K.params_view(self.fp)
        self.code = K.ALGO_CODES[algorithm]
        self.world_frame = common.world_frame.upper()
        self.frame_q = world_frame_quat(common.world_frame)
        self.n_bias = n_bias
        self.n_window = n_win
        self.buf_len = n_bias + n_win

    def for_rate(self, rate: float) -> "FilterConfig":
        """This configuration with N and n resolved for ``rate`` (Hz) when they are given as durations (else
        ``self``)."""
        if self.resolved and (self.rate == rate or (self.bias_time <= 0 and self.window_time <= 0)):
            return self
        return FilterConfig(self.algorithm, self.nmni, self.specs, rate)

    def values(self) -> dict:
        out = {}
        for s in self.specs.values():
            out.update(s.to_dict())
        return out


def make_config(algorithm: str = "madgwick", nmni: bool = True, rate: float | None = None, **params) -> FilterConfig:
    """Validate ``params`` for ``algorithm``; unknown or out-of-range values raise ``ValueError``
    (``ParamError``) naming the parameter.  Accepted: the algorithm's spec, NmniParams (ignored when
    ``nmni=False``), CommonParams (``world_frame``, ``variant``) and ImprovedParams.  ``rate`` (Hz, optional)
    resolves the NMNI windows given in seconds; without it they are resolved from the first sample's Δt."""
    if algorithm not in ALGORITHMS:
        raise ParamError(
            "algorithm", f"{algorithm!r} is not allowed; allowed values: " + ", ".join(repr(a) for a in ALGORITHMS)
        )
    if not isinstance(nmni, (bool, np.bool_)):
        raise ParamError("nmni", f"expected a bool, got {nmni!r}")
    spec_list: list[Any] = [ALGORITHM_SPECS[algorithm], NmniParams, CommonParams, ImprovedParams]
    for k in params:
        if k not in {n for s in spec_list for n in s.names()}:
            others = [a for a, s in ALGORITHM_SPECS.items() if k in s.names()]  # type: ignore[attr-defined]
            if others:
                raise ParamError(k, f"not a parameter of algorithm {algorithm!r} (belongs to {others[0]!r})")
    return FilterConfig(algorithm, bool(nmni), check_kw(spec_list, params), rate)


def tf_rotation(q_sensor_to_world, reverse: bool = False) -> np.ndarray:
    """Rotation of the TF transform: forward = child sensor frame in the parent world frame (= q);
    ``reverse=True`` = the world frame as child of the sensor frame (= q⁻¹, the exact inverse)."""
    q = np.asarray(q_sensor_to_world, dtype=float)
    return quat_conj(q) if reverse else q.copy()


class OrientationFilter:
    """One orientation filter instance fed sample by sample.

    ``update(gyr, acc, mag=None, dt=...)`` returns a status: ``'ok'``, ``'gyro_only'`` (zero-norm acc:
    gyro integration only) or ``'skipped'`` (non-finite input or not yet initialised; state unchanged).
    The first valid sample initialises the orientation from accel (+ mag).
    """

    def __init__(
        self, algorithm: str = "madgwick", nmni: bool = True, config: FilterConfig | None = None, bias=None, **params
    ):
        self.config = config if config is not None else make_config(algorithm, nmni, **params)
        self.st = np.zeros(K.STATE_SIZE)
        self.nm = np.zeros(K.NM_SIZE)
        self.buf = np.zeros((self.config.buf_len, 3))
        #: while the windows wait for the rate: (state before the first such sample, its samples, complete)
        self._pending: tuple | None = None
        if bias is not None:
            self.set_bias(bias)

    def _unresolved_fp(self, sample: tuple) -> np.ndarray:
        """The parameter record for ``sample`` = (gx, gy, gz, ax, ay, az, mx, my, mz, use_mag, dt) while the windows
        in seconds still wait for the rate.  Until a Δt is known the samples run with NMNI off and are kept; once
        it is, the state goes back to before them and they run again with NMNI on, so that the start-up
        calibration sees them as the batch filter (which knows the rate) does.  Their outputs were published
        already: at most the NMNI state differs, never the orientation of an initialising first sample."""
        self._resolve(sample[-1])
        c = self.config
        if not c.resolved:
            if self._pending is None:
                self._pending = (self.st.copy(), self.nm.copy(), [], True)
            st0, nm0, rows, complete = self._pending
            if len(rows) < PENDING_MAX:
                rows.append(sample)
            else:
                self._pending = (st0, nm0, rows, False)
            return c.fp_pending
        if self._pending is not None:
            st0, nm0, rows, complete = self._pending
            self._pending = None
            if complete:
                self.st[:] = st0
                self.nm[:] = nm0
                self.buf[:] = 0.0
                for r in rows:
                    K.step(self.st, self.nm, self.buf, c.fp, c.code, *r)
        return c.fp

    def _resolve(self, dt: float) -> None:
        """Resolve NMNI windows given in seconds from the first usable Δt (a no-op once resolved)."""
        if dt > 0.0 and math.isfinite(dt):
            self.config = self.config.for_rate(1.0 / dt)
            if self.buf.shape[0] != self.config.buf_len:
                self.buf = np.zeros((self.config.buf_len, 3))

    def set_bias(self, bias) -> None:
        """Start from a stored gyro bias (rad/s, sensor frame), e.g. the last estimate of this sensor: it is removed
        until a bias is adopted at the next real rest (first-rest start-up)."""
        b = np.asarray(bias, dtype=float).reshape(3)
        if not np.all(np.isfinite(b)):
            raise ParamError("bias", f"a stored gyro bias must be finite, got {b.tolist()}")
        self.nm[K.NM_BIAS : K.NM_BIAS + 3] = b
        self._pending = None

    # ---- configuration -------------------------------------------------------------------------------
    @property
    def algorithm(self) -> str:
        return self.config.algorithm

    def set_params(self, **params) -> None:
        """Change gains / thresholds at run time (state kept; validated; N/n changes apply from the next
        calibration)."""
        vals = {k: v for k, v in self.config.values().items()}
        vals.update(params)
        specs: list[Any] = [ALGORITHM_SPECS[self.config.algorithm], NmniParams, CommonParams, ImprovedParams]
        vals = {k: v for k, v in vals.items() if k in {n for s in specs for n in s.names()}}
        new = make_config(self.config.algorithm, self.config.nmni, rate=self.config.rate, **vals)
        if new.buf_len != self.buf.shape[0]:
            if int(self.nm[K.NM_COUNT]) < self.buf.shape[0]:
                # calibration in progress: restart it with the new sizes
                self.nm[K.NM_COUNT] = 0
            self.buf = np.zeros((new.buf_len, 3))
        self.config = new
        self._pending = None

    # ---- state ---------------------------------------------------------------------------------------
    def reset(self, recalibrate: bool = True) -> None:
        """Forget the orientation (the next sample re-initialises from accel (+ mag)); with
        ``recalibrate`` also the NMNI bias/threshold (a new start-up calibration follows)."""
        self.st[:] = 0.0
        self._pending = None
        if recalibrate:
            self.nm[:] = 0.0

    def restart_calibration(self) -> None:
        """Start a new NMNI start-up bias calibration (N rest samples, then n threshold samples).  First-rest
        start-up: the current bias stays in use until the next rest gives a new one; thesis start-up: from 0."""
        self._pending = None
        if self.config.record.nmni_startup == K.STARTUP_THESIS:
            self.nm[:] = 0.0
            return
        v = K.nmni_views(self.nm)
        v.count = 0.0
        v.calibrated = 0.0
        v.pend = 0.0
        v.moving = 0.0

    @property
    def initialized(self) -> bool:
        return self.st[K.S_INIT] > 0.5

    @property
    def calibrating(self) -> bool:
        """NMNI has no bias and threshold yet (gating has not begun; the filter integrates meanwhile unless the
        thesis start-up is set)."""
        return self.config.nmni and int(self.nm[K.NM_COUNT]) < self.config.buf_len

    @property
    def bias_calibrated(self) -> bool:
        """A start-up gyro bias has been adopted at a rest (thesis start-up: assumed at power-up)."""
        return self.config.nmni and self.nm[K.NM_CALIBRATED] > 0.5

    @property
    def held_samples(self) -> int:
        """Gyro samples that repeated the previous one (held by the sensor; not used as new information)."""
        return int(self.nm[K.NM_HELD])

    @property
    def q_enu(self) -> np.ndarray:
        return self.st[0:4].copy()

    @property
    def q(self) -> np.ndarray:
        """Orientation of the sensor relative to ``world_frame``."""
        return quat_mul(self.config.frame_q, self.st[0:4])

    @property
    def rpy(self) -> np.ndarray:
        return quat_to_rpy(self.q)

    def orientation(self) -> tuple[float, float, float, float]:
        """:attr:`q` as a tuple of floats ``(w, x, y, z)`` (same values, computed without numpy temporaries;
        the per-sample fast path used by the node)."""
        return quat_mul_scalar(*self.config.frame_q.tolist(), *self.st[0:4].tolist())

    @property
    def bias(self) -> np.ndarray:
        return self.nm[K.NM_BIAS : K.NM_BIAS + 3].copy()

    @property
    def threshold(self) -> np.ndarray:
        return self.nm[K.NM_TH : K.NM_TH + 3].copy()

    @property
    def stationary(self) -> np.ndarray:
        return self.nm[K.NM_STAT : K.NM_STAT + 3] > 0.5

    @property
    def calibration_restarts(self) -> int:
        """Start-up calibrations restarted because the sensor moved (too many median/MAD outliers)."""
        return int(self.nm[K.NM_CAL_RESTARTS])

    @property
    def calibration_outliers(self) -> int:
        """Start-up samples screened out (median/MAD) of the accepted calibrations."""
        return int(self.nm[K.NM_CAL_OUTLIERS])

    @property
    def heading_tau(self) -> float | None:
        """The 9D heading-correction time constant in effect now (s): ``mag_tau_uncal`` until a bias has been adopted
        at a rest (NMNI), else ``mag_tau_clean`` while the field has stayed clean for ``mag_clean_time``, else
        ``mag_tau`` (the shortest that applies); None unless the improved variant corrects the heading."""
        p = self.config.record
        if not (p.improved and p.mag_k > 0.0):
            return None
        k = float(p.mag_k)
        kc = float(p.mag_k_clean)
        if kc > k and float(K.state_views(self.st).mag_hold) <= 0.0:
            k = kc
        ku = float(p.mag_k_uncal)
        if ku > k and p.nmni and float(K.nmni_views(self.nm).calibrated) < 0.5:
            k = ku
        return 1.0 / k

    @property
    def mag_reference(self) -> str | None:
        """The 9D disturbance detector's field reference (:mod:`nmni_fusion.magdist`): 'none' (no field seen
        yet, or the tilt still being aligned), 'provisional' (the first field, not yet confirmed: the detector
        decides nothing meanwhile) or 'confirmed'; None unless the improved variant runs the detector."""
        p = self.config.record
        if not (p.improved and p.mag_dist_rejection and p.mag_k > 0.0):
            return None
        md = K.state_views(self.st).md
        if not float(md.ref_norm) > 0.0:
            return "none"
        return "confirmed" if float(md.confirmed) > 0.5 else "provisional"

    @property
    def hard_iron(self) -> dict | None:
        """The 9D hard-iron tracker (:mod:`nmni_fusion.hardiron`), None unless this filter runs it (improved
        variant with ``mag_hard_iron``): ``state`` ('clean', 'rejecting', 'compensating'), ``offset`` (sensor
        frame, the magnetometer's unit; zeros unless compensating), ``rejecting_s`` (current rejection time), and
        the counters ``disturbances``, ``compensated``, ``rejected`` (samples)."""
        p = self.config.record
        if not (p.improved and p.mag_hard_iron):
            return None
        hi = K.state_views(self.st).hi
        mode = int(round(float(hi.mode)))
        return {
            "state": ("clean", "rejecting", "compensating")[min(max(mode, 0), 2)],
            "offset": np.asarray(hi.b) * float(hi.ref_norm) if mode == 2 else np.zeros(3),
            "rejecting_s": float(hi.t_rej),
            "disturbances": int(hi.n_events),
            "compensated": int(hi.n_comp),
            "rejected": int(hi.n_rej),
        }

    @property
    def gated_rate(self) -> np.ndarray:
        return self.nm[K.NM_G : K.NM_G + 3].copy()

    def update_scalar(
        self,
        gx: float,
        gy: float,
        gz: float,
        ax: float,
        ay: float,
        az: float,
        mx: float = 0.0,
        my: float = 0.0,
        mz: float = 0.0,
        use_mag: bool = False,
        dt: float = 0.01,
    ) -> str:
        """:meth:`update` for one sample given as Python floats (no array indexing or conversion; the node's
        fast path): the same kernel call, the same status names."""
        c = self.config
        fp = c.fp
        if not c.resolved:
            fp = self._unresolved_fp((gx, gy, gz, ax, ay, az, mx, my, mz, use_mag, dt))
            c = self.config
        return STATUS_NAMES[
            K.step(self.st, self.nm, self.buf, fp, c.code, gx, gy, gz, ax, ay, az, mx, my, mz, use_mag, dt)
        ]

    def update(self, gyr, acc, mag=None, dt: float = 0.01) -> str:
        """One sample given as 3-vectors (arrays or sequences; ``mag=None``: 6D).  float64 arrays are read in one
        ``tolist()`` each (the node's and replay's path), anything else through ``float()`` per component."""
        c = self.config
        if type(gyr) is np.ndarray and gyr.dtype is _F64:
            gx, gy, gz = gyr.tolist()
        else:
            gx, gy, gz = float(gyr[0]), float(gyr[1]), float(gyr[2])
        if type(acc) is np.ndarray and acc.dtype is _F64:
            ax, ay, az = acc.tolist()
        else:
            ax, ay, az = float(acc[0]), float(acc[1]), float(acc[2])
        if mag is None:
            mx = my = mz = 0.0
            use_mag = False
        elif type(mag) is np.ndarray and mag.dtype is _F64:
            mx, my, mz = mag.tolist()
            use_mag = True
        else:
            mx, my, mz = float(mag[0]), float(mag[1]), float(mag[2])
            use_mag = True
        dt = float(dt)
        fp = c.fp
        if not c.resolved:
            fp = self._unresolved_fp((gx, gy, gz, ax, ay, az, mx, my, mz, use_mag, dt))
            c = self.config
        return STATUS_NAMES[
            K.step(self.st, self.nm, self.buf, fp, c.code, gx, gy, gz, ax, ay, az, mx, my, mz, use_mag, dt)
        ]
