"""Online hard-iron tracking for the improved variant's heading-only magnetometer correction (numba, no ROS).
Called by ``kernels._improved`` once per 9D sample, before ``magdist``.

Why: a magnet (or any ferromagnetic part) that moves *with* the sensor adds a constant offset ``b`` to every
magnetometer sample in the sensor frame, m = Rᵀ h + b.  VQF, and ``magdist``, can only reject such a field
(the heading then runs on the gyro alone for as long as the magnet stays); BROAD's attached-magnet trials show
the offset is constant to the sensor's noise while the magnet is on (LS residual 0.8 µT on 50 s of fast
rotation, trials 33 and 35).  Here ``b`` is *estimated* and removed, so the heading keeps its magnetic
reference through the disturbance.

How (unit-free: every field quantity is divided by the reference norm F):

* **Reference.** With ``magdist`` on (the default) and its ``mag_new_first_time`` > 0: ``magdist``'s reference
  (norm F, and F_z = −sin(dip)·F) once that is confirmed (:func:`set_reference`; until then the tracker is idle
  and the raw field goes to ``magdist``): a recording that starts in motion with a magnet on the sensor would
  otherwise make the disturbed field the reference, and the clean field after the magnet is gone would then be
  rejected for good.  Otherwise F = mean |m| and F_z = mean m·v over the first ``init_time`` s (v = the world
  vertical in the sensor frame, from the filter's own tilt, which the magnetometer never touches in the improved
  variant).
* **Detection.** The raw field is *clean* while |m| is within ``norm_th``·F of F and m·v within ``vert_th``·F
  of F_z.  Clean samples are used as they are and ``b`` stays 0, so an undisturbed recording is never touched.
  After ``min_time`` s of a failed test a disturbance starts: ``b`` = 0 with a wide prior (σ = F).
* **Estimation.** A 3-state Kalman filter (random walk ``Q_RW``) with the linear measurement
  m·v − F_z = bᵀv + noise(``sigma``·F): the vertical component of the earth field is known, so every tilt of
  the sensor observes ``b`` along a new direction (no heading is needed, so heading errors never leak into
  ``b``).  A normalised innovation that stays above ``NIS_TH`` (time constant ``NIS_TAU``) means the offset
  jumped (magnet moved): the covariance is widened again.
* **Use.** The corrected field m − b is used only once its horizontal uncertainty (the part of P that v does
  not observe) is below ``ok_sigma``·F, the model's low-passed squared innovation is below ``RES_FIT``·σ² (a
  field that is no sensor-frame offset, e.g. a magnet fixed in the world, is not "explained" by a chance fit)
  and its low-passed normalised innovation below ``NIS_OK``, *and* m − b has passed the norm/vertical test, all
  for ``confirm_time`` s while the tilt changes by at least ``confirm_tilt`` (a fit right after the covariance
  converged, or over a small range of tilt, is not yet a confirmed model: a change of the world field's vertical
  component looks like an offset along the vertical until the sensor tilts); once confirmed, the corrected field
  is used for as long as it stays in the clean bands with the horizontal uncertainty below ``ok_sigma``
  (hysteresis: the strict conditions are for entering only); before
  that the sample is rejected (gyro-only heading).  When the raw field is clean again for ``ok_time`` s and
  explains the vertical component at least as well as the offset model (low-passed squared residuals,
  ``RES_TAU``; a raw field that only passes the bands at some orientations while the magnet is on does not) the
  tracker returns to clean with ``b`` = 0 (the magnet removed).
* **Rejection limit.** After ``max_reject`` s of rejection without a break the raw field is used again at
  1/``mag_rejection_factor`` of the gain (VQF's magMaxRejectionTime): the offset is only observable through
  changes of tilt, so on a platform that only yaws it may never become known.
* **No new-field acceptance.** Unlike ``magdist`` (VQF's magNewTime) the reference is never replaced: a field
  fixed in the world near the path (a magnet on the floor) is self-consistent and would be learnt as the new
  reference, and the heading would then be lost when it ends.  A permanent change is handled by the rejection
  limit above (the heading follows the new field at the reduced gain).

What it scores on BROAD, with and without it, is measured by ``benchmarks/bench_smoother_cv.py --part hardiron``
(docs/filters_robustness.md); on the undisturbed trials the field never leaves the clean band and it does not act.

Limits: the offset must be constant in the sensor frame while it is tracked (a magnet *on* the sensor; a soft-iron
distortion is not modelled); it is observed only through changes of tilt; an offset already present when the
filter starts at rest is part of the reference (calibrate the magnetometer: ``imu-calibrate mag``).

State block (``st[S_HI:S_HI+HI_SIZE]``): the record :data:`HI_STATE` (``hi.b``, ``hi.P``, ``hi.mode`` ...).
Parameters: the kernels' record ``kernels.FILTER_PARAMS`` (``hp.mag_hard_iron_*`` and ``hp.mag_max_rejection_time``,
shared with ``magdist``), under ImprovedParams' names.
"""

from __future__ import annotations

import math

from numba import njit

from imu_driver.common.slot_records import slot_record

# state offsets
HI_REF_NORM = 0  # reference norm F (sensor unit); 0 = not yet initialised
HI_REF_VERT = 1  # reference vertical component F_z / F
HI_REF_COUNT = 2  # samples averaged into the reference so far (−1 once complete)
HI_MODE = 3  # 0 clean, 1 disturbed (rejecting), 2 disturbed (offset compensated)
HI_T_BAD = 4  # time the raw field has failed the test (s)
HI_T_RAWOK = 5  # time the raw field has passed again during a disturbance (s)
HI_T_COK = 6  # time the corrected field has passed (s)
HI_B = 7  # 7..9 offset estimate b / F (sensor frame)
HI_P = 10  # 10..18 its covariance (3x3, row-major)
HI_NIS = 19  # low-passed normalised innovation squared
HI_N_COMP = 20  # samples used offset-compensated (diagnostics)
HI_N_REJ = 21  # samples rejected (diagnostics)
HI_N_EVENTS = 22  # disturbances started (diagnostics)
HI_T_REJ = 23  # time rejected without a break (s)
HI_RES_RAW = 24  # low-passed squared vertical residual of the raw field (units of F²)
HI_RES_COR = 25  # ... of the offset model (the Kalman innovation)
HI_V0 = 26  # 26..28 the vertical v when the current confirmation started
HI_MIN_COS = 29  # smallest cos(v, v0) during the confirmation (tilt span)
HI_SIZE = 30

# parameter offsets

#: prior σ of the offset at a disturbance onset, in units of F (a magnet can add a field as large as the earth's)
SIG_JUMP = 1.0
#: random walk of the offset while tracked (1/√s, units of F): ≈ 0.05 µT/√s at 45 µT
Q_RW = 1e-3
#: time constant (s) and threshold of the low-passed normalised innovation that re-widens the covariance
NIS_TAU = 0.5
NIS_TH = 16.0
#: time constant (s) of the residual comparison raw field vs offset model
RES_TAU = 1.0
#: the offset model must explain the vertical component to this many σ² (low-passed) before it is used
RES_FIT = 4.0
#: ... and its low-passed normalised innovation (time constant NIS_TAU) below this
NIS_OK = 2.0

# what hard_iron_step tells the caller
USE_RAW, REJECT, USE_CORRECTED, REJECT_TIMEOUT = 0, 1, 2, 3

#: The state block as a record, nested in ``kernels.FILTER_STATE`` as ``s.hi`` (Python side:
#: ``kernels.state_views(st).hi``).
HI_STATE = slot_record(
    [
        ("ref_norm", HI_REF_NORM, ()),
        ("ref_vert", HI_REF_VERT, ()),
        ("ref_count", HI_REF_COUNT, ()),
        ("mode", HI_MODE, ()),
        ("t_bad", HI_T_BAD, ()),
        ("t_rawok", HI_T_RAWOK, ()),
        ("t_cok", HI_T_COK, ()),
        ("b", HI_B, (3,)),
        ("P", HI_P, (3, 3)),
        ("nis", HI_NIS, ()),
        ("n_comp", HI_N_COMP, ()),
        ("n_rej", HI_N_REJ, ()),
        ("n_events", HI_N_EVENTS, ()),
        ("t_rej", HI_T_REJ, ()),
        ("res_raw", HI_RES_RAW, ()),
        ("res_cor", HI_RES_COR, ()),
        ("v0", HI_V0, (3,)),
        ("min_cos", HI_MIN_COS, ()),
    ],
    HI_SIZE,
)


@njit(cache=True, inline="always")
def _widen(hi):
    for j in range(3):
        for k in range(3):
            hi.P[j, k] = SIG_JUMP * SIG_JUMP if j == k else 0.0
    hi.nis = 0.0


@njit(cache=True, inline="always")
def _pv(hi, vx, vy, vz):
    return (
        hi.P[0, 0] * vx + hi.P[0, 1] * vy + hi.P[0, 2] * vz,
        hi.P[1, 0] * vx + hi.P[1, 1] * vy + hi.P[1, 2] * vz,
        hi.P[2, 0] * vx + hi.P[2, 1] * vy + hi.P[2, 2] * vz,
    )


@njit(cache=True, inline="always")
def hard_iron_step(hi, hp, mx, my, mz, vx, vy, vz, dt):
    """One raw field sample ``m`` (sensor unit, sensor frame) with the world vertical ``v`` in the sensor frame
    (unit): update the tracker ``hi`` (:data:`HI_STATE` record) under ``hp`` (the ``kernels.FILTER_PARAMS`` record) and return
    ``(flag, cx, cy, cz)``: USE_RAW (c = m), USE_CORRECTED (c = m − b·F), REJECT (skip this sample) or, once
    the rejection has lasted ``mag_max_rejection_time`` s without a break, REJECT_TIMEOUT (the caller then uses the raw field
    at a reduced gain, as VQF after magMaxRejectionTime: an offset that tilts never reveal, e.g. on a platform
    that only yaws, must not leave the heading on the gyro forever)."""
    if not (hp.mag_hard_iron != 0):
        return USE_RAW, mx, my, mz
    flag, cx, cy, cz = _step(hi, hp, mx, my, mz, vx, vy, vz, dt)
    if flag == REJECT:
        hi.t_rej += dt
        if hi.t_rej > hp.mag_max_rejection_time:
            return REJECT_TIMEOUT, mx, my, mz
    else:
        hi.t_rej = 0.0
    return flag, cx, cy, cz


@njit(cache=True, inline="always")
def set_reference(hi, norm, vert):
    """Take the reference from outside instead of averaging it: field norm ``norm`` (sensor unit) and vertical
    component ``vert`` (relative to the norm, m·v/|m|).  ``kernels._improved`` passes ``magdist``'s reference
    once that is confirmed (a field that has stayed consistent, or a consistent new field seen in motion), so a
    start in motion or next to a magnet does not make a disturbed field the tracker's reference."""
    if hi.ref_count >= 0.0 and norm > 0.0:
        hi.ref_norm = norm
        hi.ref_vert = vert
        hi.ref_count = -1.0


@njit(cache=True, inline="always")
def _step(hi, hp, mx, my, mz, vx, vy, vz, dt):
    nm = math.sqrt(mx * mx + my * my + mz * mz)
    if not (nm > 0.0) or not math.isfinite(nm):
        return REJECT, mx, my, mz
    if hi.ref_count >= 0.0:
        # reference: average |m| and m·v over the first init_time s (raw field used meanwhile)
        c = hi.ref_count + 1.0
        hi.ref_norm += (nm - hi.ref_norm) / c
        y0 = mx * vx + my * vy + mz * vz
        hi.ref_vert += (y0 - hi.ref_vert) / c  # sensor unit until complete
        hi.ref_count = c
        if c * dt >= hp.mag_hard_iron_init_time:
            hi.ref_vert /= hi.ref_norm
            hi.ref_count = -1.0
        return USE_RAW, mx, my, mz
    f = hi.ref_norm
    ux = mx / f
    uy = my / f
    uz = mz / f
    un = nm / f
    y = ux * vx + uy * vy + uz * vz
    fz = hi.ref_vert
    raw_ok = abs(un - 1.0) < hp.mag_hard_iron_norm_th and abs(y - fz) < hp.mag_hard_iron_vert_th
    if hi.mode < 0.5:
        if raw_ok:
            hi.t_bad = 0.0
            return USE_RAW, mx, my, mz
        hi.t_bad += dt
        if hi.t_bad < hp.mag_hard_iron_onset_time:
            return USE_RAW, mx, my, mz
        # a disturbance starts: track the offset from scratch
        hi.mode = 1.0
        hi.n_events += 1.0
        hi.b[0] = 0.0
        hi.b[1] = 0.0
        hi.b[2] = 0.0
        _widen(hi)
        hi.t_rawok = 0.0
        hi.t_cok = 0.0
        hi.res_raw = (y - fz) * (y - fz)
        hi.res_cor = hi.res_raw
    # Kalman update of b with m·v − F_z = bᵀv
    qd = Q_RW * Q_RW * dt
    hi.P[0, 0] += qd
    hi.P[1, 1] += qd
    hi.P[2, 2] += qd
    r = y - fz - (hi.b[0] * vx + hi.b[1] * vy + hi.b[2] * vz)
    px, py, pz = _pv(hi, vx, vy, vz)
    s2 = hp.mag_hard_iron_sigma * hp.mag_hard_iron_sigma
    sv = vx * px + vy * py + vz * pz + s2
    hi.nis += dt / (NIS_TAU + dt) * (r * r / sv - hi.nis)
    kr = dt / (RES_TAU + dt)
    hi.res_raw += kr * ((y - fz) * (y - fz) - hi.res_raw)
    hi.res_cor += kr * (r * r - hi.res_cor)
    if hi.nis > NIS_TH:
        _widen(hi)
        px, py, pz = _pv(hi, vx, vy, vz)
        sv = vx * px + vy * py + vz * pz + s2
    kx = px / sv
    ky = py / sv
    kz = pz / sv
    hi.b[0] += kx * r
    hi.b[1] += ky * r
    hi.b[2] += kz * r
    for j in range(3):
        kj = kx if j == 0 else (ky if j == 1 else kz)
        hi.P[j, 0] -= kj * px
        hi.P[j, 1] -= kj * py
        hi.P[j, 2] -= kj * pz
    # symmetric, and never below the random walk (numerical safety)
    for j in range(3):
        for k in range(j + 1, 3):
            a = 0.5 * (hi.P[j, k] + hi.P[k, j])
            hi.P[j, k] = a
            hi.P[k, j] = a
        if hi.P[j, j] < qd:
            hi.P[j, j] = qd
    cx = ux - hi.b[0]
    cy = uy - hi.b[1]
    cz = uz - hi.b[2]
    cn = math.sqrt(cx * cx + cy * cy + cz * cz)
    yc = cx * vx + cy * vy + cz * vz
    c_ok = abs(cn - 1.0) < hp.mag_hard_iron_norm_th and abs(yc - fz) < hp.mag_hard_iron_vert_th
    px, py, pz = _pv(hi, vx, vy, vz)
    horiz = hi.P[0, 0] + hi.P[1, 1] + hi.P[2, 2] - (vx * px + vy * py + vz * pz)
    if raw_ok:
        hi.t_rawok += dt
        if hi.t_rawok >= hp.mag_hard_iron_ok_time and hi.res_raw <= hi.res_cor:
            # the offset is gone (magnet removed): back to the raw field
            hi.mode = 0.0
            hi.t_bad = 0.0
            hi.b[0] = 0.0
            hi.b[1] = 0.0
            hi.b[2] = 0.0
            return USE_RAW, mx, my, mz
    else:
        hi.t_rawok = 0.0
    if hi.mode > 1.5:
        # compensating: keep it while the corrected field is in the bands and the offset stays known
        if c_ok and horiz < hp.mag_hard_iron_ok_sigma * hp.mag_hard_iron_ok_sigma:
            hi.n_comp += 1.0
            return USE_CORRECTED, cx * f, cy * f, cz * f
        hi.t_cok = 0.0
    # confirming (stricter): the norm of m − b must agree to half the clean band (the vertical measurement alone
    # cannot tell an offset from a field change while v moves on a cone), the innovations be at the noise level,
    # for confirm_time s and over a tilt change of confirm_tilt
    elif (
        c_ok
        and abs(cn - 1.0) < 0.5 * hp.mag_hard_iron_norm_th
        and horiz < hp.mag_hard_iron_ok_sigma * hp.mag_hard_iron_ok_sigma
        and hi.res_cor < RES_FIT * s2
        and hi.nis < NIS_OK
    ):
        if hi.t_cok == 0.0:
            hi.v0[0] = vx
            hi.v0[1] = vy
            hi.v0[2] = vz
            hi.min_cos = 1.0
        hi.t_cok += dt
        cv = vx * hi.v0[0] + vy * hi.v0[1] + vz * hi.v0[2]
        if cv < hi.min_cos:
            hi.min_cos = cv
        if hi.t_cok >= hp.mag_hard_iron_confirm_time and hi.min_cos <= hp.mag_hard_iron_confirm_cos:
            hi.mode = 2.0
            hi.n_comp += 1.0
            return USE_CORRECTED, cx * f, cy * f, cz * f
    else:
        hi.t_cok = 0.0
    hi.mode = 1.0
    hi.n_rej += 1.0
    return REJECT, mx, my, mz
