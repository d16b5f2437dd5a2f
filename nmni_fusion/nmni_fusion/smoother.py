"""Offline (non-causal) forward-backward smoother over any nmni_fusion filter (pure numpy/numba, no ROS).

    from nmni_fusion.smoother import smooth
    q = smooth(gyr, acc, mag=None, rate=285.714, algorithm='madgwick', nmni=True, variant='improved', beta=0.1)

Definition (what :func:`smooth` computes; ``test_smoother.py`` checks it against this text):

1. **Gyro time alignment.** ``g'(t) = g(t + a·Δt)`` with ``a = gyr_advance`` samples (linear interpolation between
   neighbouring samples, the last sample held): the filter kernels integrate sample ``ω_k`` over ``[k-1, k]``;
   e.g. with ``a = 0.5`` the interval gets the rate of its right end ``(ω_k + ω_{k+1})/2``, i.e. the gyro signal
   is advanced half a sample against the accelerometer (and the reference); the default is 0 (neutral), BROAD's IMU profile 1.  Only
   an offline method can do this (it needs the next sample).
2. **Forward pass.** ``q_f = estimate(g', acc)``: the causal filter (6D), unchanged.
3. **Backward pass.** The same causal filter on the time-reversed recording: row ``j`` of the reversed input
   is ``(-g'[N-j], acc[N-1-j])`` (``-g'[N-1]`` for ``j = 0``), so interval ``[k, k+1]`` is
   integrated with the same sample ``g'[k+1]`` in both passes; its output, reversed again, is ``q_b``.  The
   backward pass starts (and calibrates NMNI) on the recording's final rest, so it is accurate where the
   forward pass is still converging, and vice versa.
4. **Heading alignment.** The passes run without the magnetometer (in 9D too, see step 7), so both have an
   arbitrary heading: ``q_b`` is rotated about the world vertical by the circular mean of the heading of
   ``q_f ⊗ q_b⁻¹`` over the samples where both are valid.
5. **Fusion.** ``q = normalise(q_f + s·q_b)`` with ``s = sign(q_f·q_b)`` (the chordal mean = the slerp
   midpoint of the two estimates).  Where only one pass is defined (NaN rows before the first/after the last
   valid sample) that pass is used; where neither is, the row is NaN.
6. **Inclination refinement** (``incl_tau > 0``; after offlineVQF's inclination, Laidig & Seel 2023, with the
   passes' bias and a time alignment).  ``q_s`` = the fused estimate of step 5.  With ``g''`` = the gyro advanced by
   ``incl_advance`` samples (step 1's interpolation) and ``ω_s[k]`` = rotvec(``q_s[k-1]⁻¹ ⊗ q_s[k]``)/Δt
   (``r[0] = r[1]``: row 0 has no fused rate), the residual rate ``r = g'' − ω_s`` is low-passed without phase (``b`` = zero-phase
   Butterworth of ``r`` with ``bias_tau``; ``b = 0`` for ``bias_tau = 0``): the gyro bias the passes corrected.
   The gyro-only orientation ``q_I`` starts at ``q_s[0]`` and integrates ``g'' − b`` (sample ``k`` over
   ``[k-1, k]``, ``q ← normalise(q + ½ q ⊗ (0, ω) Δt)``).  The specific force in that frame, ``a_I = R(q_I) a``,
   is low-passed without phase (2nd-order Butterworth, cut-off ``√2/(2π·incl_tau)`` as VQF's tauAcc, run
   forwards and then backwards over the input padded with one row at each end, the mean of its first and of
   its last τ seconds, each pass started at the steady state of its first row, the padding dropped again; the
   bias low-pass the same), and its direction
   in the sensor frame, ``v = R(q_I)ᵀ LP(a_I)/|LP(a_I)|``, is the inclination: ``q = q_s ⊗ r`` with ``r`` the
   shortest rotation taking ``v`` to ``R(q_s)ᵀ u`` (``u`` = the world frame's up axis), which keeps ``q_s``'s
   heading.  A zero-phase filter passes a constant-rate drift of ``q_I`` without lag, so the window can be long
   enough to average the accelerometer disturbance that both passes of step 5 share.  Rows with a non-finite
   (or zero) gyro or accelerometer sample follow ``q_s``'s rate, and their ``r`` and ``a_I`` are interpolated
   from the neighbouring valid rows; NaN rows of ``q_s`` stay NaN.

7. **Magnetic heading (9D).** Two 9D runs of the same filter (the gyro of step 1, the magnetometer too): ``q_m`` =
   the causal filter being smoothed, and ``q_mb`` = the same filter on the time-reversed recording (step 3's
   reversal).  Their headings against the refined 6D estimate ``q`` (the twist about the up axis of
   ``q_m ⊗ q⁻¹``, unwrapped, and the same for ``q_mb``, brought onto the same turn) are ``ψ_f`` and ``ψ_b``.
   Where the two agree they are averaged, where they disagree the causal one is kept: ``D`` = |zero-phase LP of
   ``ψ_b − ψ_f``| (step 6's Butterworth, τ = ``heading_window``/2), its running maximum over ±``heading_window``
   (on a 0.1 s grid), and ``w = ½·clip((heading_disagree − D)/(heading_disagree − heading_agree), 0, 1)``;
   ``ψ = LP(ψ_f + w (ψ_b − ψ_f))`` with ``heading_tau`` and ``q ← Rz(ψ) ⊗ q``.  So the output has the
   smoother's inclination and short-term heading and the magnetic heading of the causal filter, or of both
   runs where they agree: a backward run starts on the recording's last field, which may be disturbed, and
   where it then disagrees with the causal filter it is not used (rows where anything is not finite are
   interpolated; ``heading_tau = 0``: ψ unfiltered).

With ``variant='improved'`` both passes run with ``output_lead = 0`` (the time alignment is step 1's job) unless it
is given.  Non-finite input rows are
skipped by both passes exactly as :func:`nmni_fusion.batch.estimate` skips them (the interpolation of step 1
makes the neighbouring row non-finite too, so it is skipped as well); so are rows with an implausible finite
value (:func:`smooth_full`'s ``plausibility``; without one, beyond the widest MEMS ranges), counted once.
The defaults of ``incl_tau`` and ``bias_tau`` were chosen by cross-validation on BROAD (2-fold and
leave-one-trial-out, see README).  The time alignments ``gyr_advance`` and ``incl_advance`` are properties of a sensor
and default to 0 (neutral); BROAD's IMU (1 and 0.75 sample) and the simulated LSM9DS1 (−0.5) have named profiles
(:mod:`nmni_fusion.profiles`).  ``gyr_advance=0, incl_tau=0`` gives the plain forward-backward average.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from imu_driver.common.params import ParamSpec, param
from imu_driver.common.plausibility import WIDE, Plausibility
from imu_driver.common.quaternion import (
    quat_conj,
    quat_from_axis_angle,
    quat_from_two_vectors,
    quat_mul,
    quat_rotate,
    quat_to_rotvec,
)

__all__ = [
    "SmootherParams",
    "smooth",
    "smooth_full",
    "advance",
    "reverse_gyr",
    "reverse_held",
    "refine_inclination",
]


@dataclass(frozen=True)
class SmootherParams(ParamSpec):
    """Offline forward-backward smoother (``nmni_fusion.smoother``)."""

    gyr_advance: float = param(
        0.0,
        "offline smoother: advance of the gyro signal against the accelerometer "
        "before both passes (linear interpolation; 0 = none: neutral; a sensor's own "
        "value comes from a sensor profile, nmni_fusion.profiles)",
        unit="samples",
        min=-5.0,
        max=5.0,
    )
    incl_tau: float = param(
        4.0,
        "offline smoother: time constant of the zero-phase 2nd-order Butterworth "
        "low-pass of the specific force in the gyro-strapdown frame that sets the final "
        "inclination (step 6; cut-off √2/(2π·τ) per direction, as VQF's tauAcc; 0 = off: "
        "the fused passes' inclination)",
        unit="s",
        min=0.0,
        max=1e3,
    )
    incl_advance: float = param(
        0.0,
        "offline smoother: advance of the gyro signal against the accelerometer in "
        "the strapdown of the inclination refinement (step 6; 0 = neutral; a sensor's "
        "own value comes from a sensor profile, nmni_fusion.profiles)",
        unit="samples",
        min=-5.0,
        max=5.0,
    )
    heading_tau: float = param(
        20.0,
        "offline smoother, 9D: time constant of the zero-phase low-pass of the 9D "
        "filter's heading against the smoothed 6D estimate (step 7; 0 = unfiltered)",
        unit="s",
        min=0.0,
        max=1e4,
    )
    heading_agree: float = param(
        0.9,
        "offline smoother, 9D: heading difference of the forward and backward 9D runs "
        "below which both are averaged (step 7)",
        unit="deg",
        min=0.0,
        max=180.0,
    )
    heading_disagree: float = param(
        2.75,
        "offline smoother, 9D: heading difference of the forward and backward 9D runs "
        "above which only the causal (forward) one is used (step 7; > heading_agree)",
        unit="deg",
        min=0.0,
        max=180.0,
    )
    heading_window: float = param(
        10.0,
        "offline smoother, 9D: half-width of the window over which the largest "
        "forward/backward heading difference decides (step 7)",
        unit="s",
        min=0.0,
        max=1e4,
    )
    bias_tau: float = param(
        100.0,
        "offline smoother: time constant of the zero-phase low-pass of the residual rate "
        "(gyro minus the fused passes' rate) that gives the gyro bias of the strapdown "
        "of step 6 (0 = no bias removal)",
        unit="s",
        min=0.0,
        max=1e6,
    )


def advance(gyr: np.ndarray, a: float) -> np.ndarray:
    """``g'[i] = g(i + a)`` by linear interpolation (edges held); ``a = 0`` returns a copy."""
    g = np.ascontiguousarray(gyr, dtype=np.float64)
    n = g.shape[0]
    if a == 0.0 or n == 0:
        return g.copy()
    x = np.clip(np.arange(n) + float(a), 0.0, n - 1.0)
    i0 = np.floor(x).astype(np.int64)
    i1 = np.minimum(i0 + 1, n - 1)
    f = (x - i0)[:, None]
    with np.errstate(invalid="ignore"):
        out = g[i0] * (1.0 - f) + g[i1] * f
    # an exact hit (f == 0) must not pick up a non-finite neighbour through 0·NaN
    exact = f[:, 0] == 0.0
    out[exact] = g[i0[exact]]
    return np.ascontiguousarray(out)


def reverse_gyr(g: np.ndarray) -> np.ndarray:
    """Rows ``(-g[N-1], -g[N-1], -g[N-2], ..., -g[1])``: the gyro of the time-reversed recording, each interval
    keeping the sample the forward pass integrates it with."""
    g = np.asarray(g, dtype=np.float64)
    if g.shape[0] == 0:
        return g.copy()
    return np.ascontiguousarray(np.concatenate([-g[-1:], -g[:0:-1]]))


def _new_rows(a: np.ndarray) -> np.ndarray:
    """True on each row that is not an exact repeat of the row before it (the first row is new)."""
    new = np.ones(a.shape[0], dtype=bool)
    new[1:] = np.any(a[1:] != a[:-1], axis=1)
    return new


def reverse_held(a: np.ndarray) -> np.ndarray:
    """The accelerometer (or magnetometer) rows of the time-reversed recording as a reversed *held* stream.  A held run (one
    sample repeated until the next arrives) was measured at its first row; read backwards, row ``k`` is given the
    next measurement at or after it (the first row of the next run), so that each value appears new in the
    reversed stream at the instant it was measured, as the forward stream's do.  Rows of the last run keep their
    value.  Without repeats this is ``a[::-1]``."""
    a = np.asarray(a)
    n = a.shape[0]
    if n == 0:
        return a[::-1].copy()
    starts = np.flatnonzero(_new_rows(a))
    pos = np.minimum(np.searchsorted(starts, np.arange(n), side="left"), starts.size - 1)
    return np.ascontiguousarray(a[starts[pos]][::-1])


def _heading_align(qf: np.ndarray, qb: np.ndarray) -> tuple[np.ndarray, float]:
    ok = np.all(np.isfinite(qf), axis=1) & np.all(np.isfinite(qb), axis=1)
    if not np.any(ok):
        return qb, 0.0
    h = _twist(qf[ok], qb[ok], np.array([0.0, 0.0, 1.0]))
    off = float(np.arctan2(np.sum(np.sin(h)), np.sum(np.cos(h))))
    qz = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), np.array(off))
    return quat_mul(qz, qb), off


def _twist(qm: np.ndarray, q: np.ndarray, up: np.ndarray) -> np.ndarray:
    """The rotation angle about ``up`` of ``qm ⊗ q⁻¹`` per row (rad, not unwrapped)."""
    d = quat_mul(qm, quat_conj(q))
    d = np.where(d[:, :1] < 0, -d, d)
    return 2.0 * np.arctan2(d[:, 1:] @ up, d[:, 0])


def _running_max(x: np.ndarray, half: float, dt: float) -> np.ndarray:
    """Running maximum of ``x`` over ±``half`` seconds, on a 0.1 s grid (block maxima, then a window over blocks)."""
    k = max(1, int(round(0.1 / dt)))
    nb = -(-len(x) // k)
    blocks = np.concatenate([x, np.full(nb * k - len(x), x[-1])]).reshape(nb, k).max(axis=1)
    h = int(round(half / (k * dt)))
    if h > 0:
        padded = np.concatenate([np.full(h, blocks[0]), blocks, np.full(h, blocks[-1])])
        blocks = np.lib.stride_tricks.sliding_window_view(padded, 2 * h + 1).max(axis=1)
    return np.repeat(blocks, k)[: len(x)]


def _magnetic_heading(q: np.ndarray, qm: np.ndarray, qmb: np.ndarray, up: np.ndarray, sp, dt: float) -> np.ndarray:
    """Step 7: ``q`` rotated about the world's up axis by the zero-phase low-passed heading of the 9D runs."""
    ok = np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(qm), axis=1) & np.all(np.isfinite(qmb), axis=1)
    if not ok.any():
        return q.copy()
    pf = np.unwrap(_twist(qm[ok], q[ok], up))
    pb = np.unwrap(_twist(qmb[ok], q[ok], up))
    pb += 2.0 * np.pi * np.round(np.median(pf - pb) / (2.0 * np.pi))  # the same turn
    pf = _fill(_scatter(pf, ok), ok)[:, 0]
    pb = _fill(_scatter(pb, ok), ok)[:, 0]
    diff = (
        np.abs(_zero_phase((pb - pf)[:, None], 0.5 * sp.heading_window, dt)[:, 0])
        if sp.heading_window > 0
        else np.abs(pb - pf)
    )
    diff = _running_max(diff, sp.heading_window, dt)
    lo, hi = math.radians(sp.heading_agree), math.radians(max(sp.heading_disagree, sp.heading_agree + 1e-9))
    w = 0.5 * np.clip((hi - diff) / (hi - lo), 0.0, 1.0)
    psi = (pf + w * (pb - pf))[:, None]
    if sp.heading_tau > 0.0:
        psi = _zero_phase(psi, sp.heading_tau, dt)
    rz = quat_from_axis_angle(np.asarray(up, dtype=np.float64), psi[:, 0])
    out = quat_mul(rz, np.where(np.isfinite(q), q, 1.0))
    out = out / np.linalg.norm(out, axis=1, keepdims=True)
    out[~np.all(np.isfinite(q), axis=1)] = np.nan
    return out


def _scatter(v: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """(N, 1) with ``v`` at the rows where ``ok`` (0 elsewhere)."""
    out = np.zeros((ok.shape[0], 1))
    out[ok, 0] = v
    return out


def _fuse(qf: np.ndarray, qb: np.ndarray) -> np.ndarray:
    s = np.sign(np.sum(qf * qb, axis=1))[:, None]
    s[s == 0] = 1.0
    q = qf + s * qb
    fb = ~np.all(np.isfinite(qf), axis=1)
    bb = ~np.all(np.isfinite(qb), axis=1)
    q[fb] = qb[fb]
    q[bb & ~fb] = qf[bb & ~fb]
    with np.errstate(invalid="ignore"):
        return q / np.linalg.norm(q, axis=1, keepdims=True)


def _fill(x: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """``x`` with the rows where ``ok`` is False linearly interpolated from the valid rows (edges held)."""
    if ok.all():
        return np.ascontiguousarray(x)
    i = np.arange(x.shape[0])
    return np.ascontiguousarray(np.stack([np.interp(i, i[ok], x[ok, j]) for j in range(x.shape[1])], axis=1))


def _zero_phase(x: np.ndarray, tau: float, dt: float) -> np.ndarray:
    """The zero-phase Butterworth of ``x`` (N, m) over ``x`` padded with the mean of its first and of its last
    ``tau`` seconds (one row each, dropped again), each pass started at the steady state of its first row: started
    at a single sample, a filter with ``tau`` = 100 s would carry one sample taken in motion through the whole
    recording."""
    from . import kernels as K

    x = np.asarray(x, dtype=np.float64)
    n = x.shape[0]
    if n == 0:
        return x.copy()
    w = int(min(n, max(1, round(float(tau) / float(dt)))))
    xp = np.ascontiguousarray(np.vstack([np.mean(x[:w], axis=0), x, np.mean(x[n - w :], axis=0)]))
    out = np.empty_like(xp)
    K.butter_filtfilt(xp, float(tau), float(dt), out)
    return np.ascontiguousarray(out[1:-1])


def refine_inclination(
    gyr, acc, q, rate: float, *, incl_tau: float, incl_advance: float, bias_tau: float, up=(0.0, 0.0, 1.0)
) -> np.ndarray:
    """Step 6 of the module docstring on the fused estimate ``q`` ((N,4) wxyz, world frame with up axis ``up``);
    returns a new array (``q`` itself, copied, when ``incl_tau`` is 0 or nothing is valid)."""
    from . import kernels as K

    q = np.asarray(q, dtype=np.float64)
    out = q.copy()
    fin = np.all(np.isfinite(q), axis=1)
    if incl_tau <= 0.0 or not fin.any():
        return out
    i0 = int(np.argmax(fin))
    i1 = int(len(fin) - np.argmax(fin[::-1]))
    if not fin[i0:i1].all():  # the kernels repeat their output over skipped rows: NaN only at the ends
        return out
    dt = 1.0 / float(rate)
    qs = q[i0:i1]
    g = advance(np.asarray(gyr, dtype=np.float64)[i0:i1], incl_advance)
    a = np.asarray(acc, dtype=np.float64)[i0:i1]
    ok = np.all(np.isfinite(g), axis=1) & np.all(np.isfinite(a), axis=1) & (np.sum(a * a, axis=1) > 0.0)
    if not ok.any():
        return out
    ws = np.zeros_like(g)
    ws[1:] = quat_to_rotvec(quat_mul(quat_conj(qs[:-1]), qs[1:])) / dt
    # row 0 has no fused rate (the strapdown does not integrate it): its residual is taken from row 1, else a
    # recording that starts in motion would put its first gyro rate into the bias for ~bias_tau
    rok = ok.copy()
    rok[0] = ok[0] and len(ok) == 1
    if not rok.any():
        rok = ok
    b = (
        _zero_phase(_fill(np.where(rok[:, None], g - ws, 0.0), rok), bias_tau, dt)
        if bias_tau > 0.0
        else np.zeros_like(g)
    )
    w = np.where(ok[:, None], g - b, ws)
    qi = np.empty_like(qs)
    K.strapdown(np.ascontiguousarray(qs[0]), np.ascontiguousarray(w), dt, qi)
    # a held accelerometer row (a repeat) was measured at its run's first row: only the measured rows are rotated
    # into the strapdown frame, the repeats are interpolated between them (no hold delay in the zero-phase pass)
    ok_a = ok & _new_rows(a)
    if not ok_a.any():
        ok_a = ok
    a_i = _fill(np.where(ok_a[:, None], quat_rotate(qi, np.where(ok_a[:, None], a, 0.0)), 0.0), ok_a)
    v = quat_rotate(quat_conj(qi), _zero_phase(a_i, incl_tau, dt))
    u = quat_rotate(quat_conj(qs), np.broadcast_to(np.asarray(up, dtype=np.float64), v.shape))
    r = quat_from_two_vectors(v, u)
    res = quat_mul(qs, r)
    out[i0:i1] = res / np.linalg.norm(res, axis=1, keepdims=True)
    return out


def smooth_full(
    gyr,
    acc,
    mag=None,
    rate: float | None = None,
    algorithm: str = "madgwick",
    nmni: bool = True,
    *,
    plausibility=None,
    **params,
) -> dict:
    """:func:`smooth` plus the two passes: ``{'q', 'q_fused' (step 5, before the refinement), 'q_forward',
    'q_backward' (6D passes; the backward one heading-aligned), 'heading_offset' (rad, the backward pass'
    alignment), 'q_magnetic' (9D: the causal 9D run of step 7; None in 6D), 'status_forward',
    'status_backward', 'implausible' (rows skipped for an implausible finite value)}``.

    ``plausibility`` (an :class:`imu_driver.common.plausibility.Plausibility`, optional, as for
    :func:`nmni_fusion.batch.estimate_full`): rows with an implausible gyro / acc / mag value are skipped by both
    passes and the refinement, and counted in that object.  Without it, gyro and accelerometer rows beyond the
    widest MEMS ranges (:data:`imu_driver.common.plausibility.WIDE`) are skipped and counted in ``'implausible'``."""
    from .causal import estimate_full
    from .inputs import as_rows, screen_rows
    from .core import make_config

    # the smoother's own parameters (SmootherParams; None = default), the rest go to the passes' filter
    given = {k: params.pop(k) for k in SmootherParams.names() if k in params}
    sp = SmootherParams.from_dict({k: v for k, v in given.items() if v is not None})
    if params.get("variant") == "improved":
        # the causal output lead would predict forwards in the forward pass and backwards in the reversed one;
        # the smoother aligns the gyro itself (gyr_advance), so its passes publish the plain state
        params.setdefault("output_lead", 0.0)
    cfg = make_config(algorithm, nmni, **params)  # validate once (unknown names / ranges raise ParamError)
    g = as_rows("gyr", gyr)
    n = g.shape[0]
    a = as_rows("acc", acc, n)
    m = None if mag is None else as_rows("mag", mag, n)
    # once for both passes and the refinement (the kernels' acc low-pass would carry a 1e30 for seconds, the
    # refinement's zero-phase window for longer); without a plausibility only absurd values, and not the
    # magnetometer, whose unit is the caller's
    g, a, implausible = screen_rows(
        plausibility if plausibility is not None else Plausibility(WIDE), g, a, m if plausibility is not None else None
    )
    g2 = advance(g, sp.gyr_advance)
    a_b = reverse_held(a)
    fw = estimate_full(g2, a, None, rate, config=cfg)
    bw = estimate_full(reverse_gyr(g2), a_b, None, rate, config=cfg)
    qf = fw["q"]
    qb, off = _heading_align(qf, np.ascontiguousarray(bw["q"][::-1]))
    qs = _fuse(qf, qb)
    up = quat_rotate(cfg.frame_q, np.array([0.0, 0.0, 1.0]))
    assert rate is not None  # the passes above refuse a missing rate (ParamError)
    q = refine_inclination(
        g, a, qs, rate, incl_tau=sp.incl_tau, incl_advance=sp.incl_advance, bias_tau=sp.bias_tau, up=up
    )
    qm = None
    if m is not None:
        qm = estimate_full(g2, a, m, rate, config=cfg)["q"]
        qmb = np.ascontiguousarray(estimate_full(reverse_gyr(g2), a_b, reverse_held(m), rate, config=cfg)["q"][::-1])
        qs = _magnetic_heading(qs, qm, qmb, up, sp, 1.0 / float(rate))
        q = _magnetic_heading(q, qm, qmb, up, sp, 1.0 / float(rate))
    return {
        "q": q,
        "q_fused": qs,
        "q_forward": qf,
        "q_backward": qb,
        "q_magnetic": qm,
        "heading_offset": off,
        "status_forward": fw["status"],
        "status_backward": bw["status"][::-1].copy(),
        "implausible": implausible,
    }


def smooth(
    gyr, acc, mag=None, rate: float | None = None, algorithm: str = "madgwick", nmni: bool = True, **params
) -> np.ndarray:
    """(N,4) wxyz sensor-to-``world_frame`` orientations of the forward-backward smoother (module docstring)."""
    return smooth_full(gyr, acc, mag, rate, algorithm, nmni, **params)["q"]
