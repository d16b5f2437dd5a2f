"""Batch engine: run a filter over whole arrays in compiled code (same kernel as the per-sample API).

    from nmni_fusion.batch import estimate
    q = estimate(gyr, acc, mag=None, rate=285.714, algorithm='madgwick', nmni=True, beta=0.04)

* ``gyr`` (N,3) rad/s, ``acc`` (N,3) m/s² (any unit: normalised), ``mag`` (N,3) any unit or None (6D).
* ``rate``: sampling rate in Hz (constant Δt = 1/rate).
* returns (N,4) w x y z quaternions of the sensor frame relative to ``world_frame`` (ENU default).
  Rows before the first valid sample are NaN; a non-finite input row repeats the previous output.
* ``offline=True``: the forward-backward smoother (:mod:`nmni_fusion.smoother`, non-causal) instead.
* unknown parameter names or out-of-range values raise ``ValueError`` naming the parameter.
"""
from __future__ import annotations

import math

import numpy as np

from imu_driver.common.params import ParamError

from . import kernels as K
from .core import FilterConfig, make_config

__all__ = ["estimate", "estimate_full", "VARIANTS"]

_M = ("6d", "9d")
#: Named configurations for evaluation tools: ``(name, estimate kwargs, modes, description)``.
#: The improved rows carry the gains used for the README's BROAD table.
VARIANTS = [
    ("madgwick", dict(algorithm="madgwick", nmni=False), _M, "Madgwick, raw gyro, thesis β = 0.40"),
    ("nmni_madgwick", dict(algorithm="madgwick", nmni=True), _M, "NMNI-Madgwick, thesis β = 0.40"),
    ("madgwick_b0.04", dict(algorithm="madgwick", nmni=False, beta=0.04), _M, "Madgwick, raw gyro, β = 0.04"),
    ("nmni_madgwick_b0.04", dict(algorithm="madgwick", nmni=True, beta=0.04), _M, "NMNI-Madgwick, β = 0.04"),
    ("mahony", dict(algorithm="mahony", nmni=False), _M, "Mahony, raw gyro, thesis Kp/Ki"),
    ("nmni_mahony", dict(algorithm="mahony", nmni=True), _M, "NMNI-Mahony, thesis Kp/Ki"),
    ("complementary", dict(algorithm="complementary", nmni=False), _M, "complementary α = 0.98, raw gyro"),
    ("nmni_complementary", dict(algorithm="complementary", nmni=True), _M, "NMNI-complementary α = 0.98"),
    ("kalman", dict(algorithm="kalman", nmni=False), _M, "per-axis Kalman, thesis preset, raw gyro"),
    ("nmni_kalman", dict(algorithm="kalman", nmni=True), _M, "NMNI per-axis Kalman, thesis preset"),
    ("nmni_madgwick_improved", dict(algorithm="madgwick", nmni=True, variant="improved", beta=0.02), _M,
     "improved NMNI-Madgwick (strapdown-frame 2nd-order acc low-pass, in-motion bias, heading-only mag), "
     "β = 0.02"),
    ("nmni_mahony_improved", dict(algorithm="mahony", nmni=True, variant="improved"), _M,
     "improved NMNI-Mahony (strapdown-frame 2nd-order acc low-pass, in-motion bias, heading-only mag), "
     "thesis Kp/Ki"),
    ("nmni_madgwick_smoother", dict(algorithm="madgwick", nmni=True, variant="improved", beta=0.02, offline=True),
     _M, "offline forward-backward smoother over the improved NMNI-Madgwick with the zero-phase inclination "
     "refinement (non-causal; nmni_fusion.smoother), β = 0.02"),
]


def _arr(name: str, a, n: int | None = None) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {a.shape}")
    if n is not None and a.shape[0] != n:
        raise ValueError(f"{name} has {a.shape[0]} rows, expected {n}")
    return a


def _screen(plausibility, gyr, acc, mag=None) -> tuple[np.ndarray, np.ndarray, int]:
    """``gyr``, ``acc`` with the rows holding an implausible finite value (``plausibility.mask_rows``, counted
    there) set to NaN -- the kernels skip a non-finite row without touching the state -- and the number of such
    rows; the inputs themselves when there is none."""
    ok = plausibility.mask_rows(gyr, acc, mag)
    if ok.all():
        return gyr, acc, 0
    gyr, acc = gyr.copy(), acc.copy()
    gyr[~ok] = np.nan
    acc[~ok] = np.nan
    return gyr, acc, int(np.count_nonzero(~ok))


def estimate_full(gyr, acc, mag=None, rate: float | None = None, algorithm: str = "madgwick", nmni: bool = True,
                  *, config: FilterConfig | None = None, plausibility=None, **params) -> dict:
    """Like :func:`estimate`, also returning the per-sample status codes and the final filter state
    (``{'q', 'status', 'bias', 'threshold', 'calibration_restarts', 'calibration_outliers'}``).

    ``plausibility`` (an :class:`imu_driver.common.plausibility.Plausibility`, optional): rows with an
    implausible gyro / acc / mag value are skipped exactly like non-finite rows (status SKIPPED, state untouched,
    the previous output repeated) and counted in that object."""
    if rate is None or isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate) \
            or rate <= 0:
        raise ParamError("rate", f"sampling rate must be a positive number in Hz, got {rate!r}")
    cfg = config if config is not None else make_config(algorithm, nmni, **params)
    gyr = _arr("gyr", gyr)
    n = gyr.shape[0]
    acc = _arr("acc", acc, n)
    use_mag = mag is not None
    mag = _arr("mag", mag, n) if use_mag else np.zeros((1, 3))
    if plausibility is not None:
        gyr, acc, _ = _screen(plausibility, gyr, acc, mag if use_mag else None)
    st = np.zeros(K.STATE_SIZE)
    nm = np.zeros(K.NM_SIZE)
    buf = np.zeros((cfg.buf_len, 3))
    out = np.empty((n, 4))
    status = np.empty(n, dtype=np.int8)
    K.run_batch(st, nm, buf, cfg.fp, cfg.code, gyr, acc, mag, use_mag, np.array([1.0 / float(rate)]), out,
                status)
    if cfg.world_frame != "ENU":
        K.rotate_frame(cfg.frame_q, out)
    return {"q": out, "status": status, "bias": nm[K.NM_BIAS:K.NM_BIAS + 3].copy(),
            "threshold": nm[K.NM_TH:K.NM_TH + 3].copy(),
            "calibration_restarts": int(nm[K.NM_CAL_RESTARTS]), "calibration_outliers": int(nm[K.NM_CAL_OUTLIERS])}


def estimate(gyr, acc, mag=None, rate: float | None = None, algorithm: str = "madgwick", nmni: bool = True,
             offline: bool = False, **params) -> np.ndarray:
    """(N,4) wxyz sensor-to-``world_frame`` orientations of ``algorithm`` (with NMNI gating if ``nmni``).
    ``offline=True``: the non-causal forward-backward smoother of :mod:`nmni_fusion.smoother` over the same
    filter (also accepts its ``gyr_advance``)."""
    if not isinstance(offline, (bool, np.bool_)):
        raise ParamError("offline", f"expected a bool, got {offline!r}")
    if offline:
        from .smoother import smooth
        return smooth(gyr, acc, mag, rate, algorithm, nmni, **params)
    return estimate_full(gyr, acc, mag, rate, algorithm, nmni, **params)["q"]
