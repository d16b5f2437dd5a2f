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

import numpy as np

from imu_driver.common.params import ParamError

from .causal import estimate_full
from .params import RECOMMENDED

__all__ = ["estimate", "estimate_full", "VARIANTS", "variant_kwargs"]

_M = ("6d", "9d")
#: Named configurations for evaluation tools: ``(name, estimate kwargs, modes, description)``.
#: The improved rows carry the gains used for the README's BROAD table.
VARIANTS = [
    ("madgwick", dict(algorithm="madgwick", nmni=False), _M, "Madgwick, raw gyro, thesis β = 0.40"),
    ("nmni_madgwick", dict(algorithm="madgwick", nmni=True), _M, "NMNI-Madgwick, thesis β = 0.40"),
    ("madgwick_b0.04", dict(algorithm="madgwick", nmni=False, beta=0.04), _M, "Madgwick, raw gyro, β = 0.04"),
    ("nmni_madgwick_b0.04", dict(algorithm="madgwick", nmni=True, beta=0.04), _M, "NMNI-Madgwick, β = 0.04"),
    (
        "madgwick_published",
        dict(algorithm="madgwick", nmni=False, acc_gradient="published", mag_gradient="published"),
        _M,
        "Madgwick, raw gyro, thesis β = 0.40, Madgwick (2010)'s closed-form gradient (ahrs, imu_tools)",
    ),
    ("mahony", dict(algorithm="mahony", nmni=False), _M, "Mahony, raw gyro, thesis Kp/Ki"),
    ("nmni_mahony", dict(algorithm="mahony", nmni=True), _M, "NMNI-Mahony, thesis Kp/Ki"),
    ("complementary", dict(algorithm="complementary", nmni=False), _M, "complementary α = 0.98, raw gyro"),
    ("nmni_complementary", dict(algorithm="complementary", nmni=True), _M, "NMNI-complementary α = 0.98"),
    ("kalman", dict(algorithm="kalman", nmni=False), _M, "per-axis Kalman, thesis preset, raw gyro"),
    ("nmni_kalman", dict(algorithm="kalman", nmni=True), _M, "NMNI per-axis Kalman, thesis preset"),
    (
        "nmni_madgwick_improved",
        dict(algorithm="madgwick", nmni=True, variant="improved", beta=RECOMMENDED["beta"]),
        _M,
        "improved NMNI-Madgwick (strapdown-frame 2nd-order acc low-pass, in-motion bias, heading-only mag), "
        f"β = {RECOMMENDED['beta']:g}",
    ),
    (
        "nmni_mahony_improved",
        dict(algorithm="mahony", nmni=True, variant="improved", kp=3.0),
        _M,
        "improved NMNI-Mahony (strapdown-frame 2nd-order acc low-pass, in-motion bias, heading-only mag), Kp = 3.0 "
        "(chosen across the robustness conditions), thesis Ki",
    ),
    (
        "nmni_madgwick_smoother",
        dict(algorithm="madgwick", nmni=True, variant="improved", beta=RECOMMENDED["beta"], offline=True),
        _M,
        "offline forward-backward smoother over the improved NMNI-Madgwick with the zero-phase inclination "
        f"refinement (non-causal; nmni_fusion.smoother), β = {RECOMMENDED['beta']:g}",
    ),
]


def variant_kwargs(name: str) -> dict:
    """The :func:`estimate` keyword arguments of the named variant of :data:`VARIANTS` (a new dict)."""
    for n, kw, _, _ in VARIANTS:
        if n == name:
            return dict(kw)
    raise KeyError(f"no variant named {name!r} (known: {', '.join(n for n, _, _, _ in VARIANTS)})")


def estimate(
    gyr,
    acc,
    mag=None,
    rate: float | None = None,
    algorithm: str = "madgwick",
    nmni: bool = True,
    offline: bool = False,
    **params,
) -> np.ndarray:
    """(N,4) wxyz sensor-to-``world_frame`` orientations of ``algorithm`` (with NMNI gating if ``nmni``).
    ``offline=True``: the non-causal forward-backward smoother of :mod:`nmni_fusion.smoother` over the same
    filter (also accepts its :class:`~nmni_fusion.smoother.SmootherParams`, e.g. ``gyr_advance``)."""
    if not isinstance(offline, (bool, np.bool_)):
        raise ParamError("offline", f"expected a bool, got {offline!r}")
    if offline:
        from .smoother import smooth

        return smooth(gyr, acc, mag, rate, algorithm, nmni, **params)
    return estimate_full(gyr, acc, mag, rate, algorithm, nmni, **params)["q"]
