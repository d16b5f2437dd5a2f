"""Numba kernels: the one core of every filter.  The per-sample classes call :func:`step` on one
sample; :func:`run_batch` loops the very same :func:`step` in compiled code.  Scalar formulas mirror
``imu_driver.common.quaternion`` (wxyz, sensor-to-world, ZYX roll/pitch/yaw, ENU internally).

Array layouts (float64):

* ``st`` (STATE_SIZE): filter state; ``st[0:4]`` = q (sensor->ENU), see the ``S_*`` indices.
* ``nm`` (NM_SIZE): NMNI per-axis state (count, bias, threshold, stationary flags, gated rate), ``NM_*`` indices.

  ``st`` / ``nm`` are the storage and transport (node, batch engine, tests); the ``S_*`` / ``NM_*`` constants are
  the one layout definition.  The kernels read them as structured records (numpy dtypes whose field offsets
  are those constants: :data:`FILTER_STATE` with the nested :data:`KALMAN_AXIS` and ``magdist.MAG_STATE``
  records, :data:`NMNI_STATE`), views of the same memory made by :func:`filter_state` / :func:`nmni_state`
  (``st.view(dtype)[0]``; :func:`kalman_axis` for a flat 6-slot axis): ``s.q``, ``s.e_int`` (Mahony ∫e),
  ``s.kal_roll`` / ``s.kal_pitch`` / ``s.kal_yaw`` (as ``kf``: ``kf.theta``, ``kf.b``, 2x2 ``kf.P``), ``s.rpy``,
  ``s.init``, ``s.q_g``, ``s.delta``, ``s.a_lp``, ``s.b_motion``, ``s.bw`` / ``s.bw_coef``, ``s.m_norm``,
  ``s.md`` (as ``md``: ``md.ref_norm``, ``md.dist``, ...); ``n.count``, ``n.bias``, ``n.th``, ``n.stationary``,
  ``n.g``, ....
  A numba record is a bare data pointer (no reference counting), so passing it through the inlined kernels
  costs nothing; a ``NamedTuple`` of array views was tried first and cost ~5x batch throughput (a
  reference-count update per view at every inlined call).  :func:`run_batch` makes the records once and loops
  :func:`step_named`; :func:`step` (per-sample path) makes them per call.  Python side: :func:`state_views`,
  :func:`nmni_views`, :func:`kalman_views` give the same names as ``numpy.record`` views of a given array.
* ``buf`` ((N + W), 3): the thesis' bounded sample memory (N start-up samples + W window samples).
* ``fp`` (int64 buffer): the parameters, one :data:`FILTER_PARAMS` record derived from the specs of
  :data:`nmni_fusion.params.FILTER_SPECS` by ``SpecRecord`` (one params struct, as VQF has): packed by
  ``PARAMS.pack`` (``core.FilterConfig``), read in the kernels as ``p = filter_params(fp)`` with the parameters'
  own names (``p.beta``, ``p.kp``/``p.ki``, ``p.alpha``, ``p.Q_acc``/``p.Q_bias``/``p.R``, ``p.n_bias``/``p.window``,
  ``p.nmni_ars_rad``, ``p.motion_bias_tau`` ...).  No offset, packer or decoder is kept by hand.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from imu_driver.common.numba_cache import purge_if_changed
from imu_driver.common import slot_records as SLOT_RECORDS_MODULE
from imu_driver.common.slot_records import SpecRecord, record_view, slot_record

from . import hardiron as HIK
from . import magdist as MDK
from . import params as PARAMS_MODULE
from .params import FILTER_SPECS

# ---- algorithm codes -----------------------------------------------------------------------------------
A_MADGWICK, A_MAHONY, A_COMPLEMENTARY, A_KALMAN = 0, 1, 2, 3
ALGO_CODES = {"madgwick": A_MADGWICK, "mahony": A_MAHONY, "complementary": A_COMPLEMENTARY, "kalman": A_KALMAN}

# ---- parameter record ----------------------------------------------------------------------------------
#: The kernels' one params struct, derived from the specs by ``SpecRecord`` (never laid out by hand): one field per
#: parameter of every spec below, under the parameter's own name (``p.beta``, ``p.kp``, ``p.Q_acc``,
#: ``p.rest_bias_tau``, ``p.mag_norm_th`` ...); bools are 0/1, strings with choices their codes (``p.mag_gradient ==
#: MAG_TANGENTIAL``), angles also in radians (``p.nmni_ars_rad``, ``p.mag_dip_th_rad``).  Not parameters:
#:
#: * ``nmni``, ``improved``: NMNI gating on, the improved variant (resolved by ``core.FilterConfig``);
#: * ``n_bias``, ``window``: N and n (= W) as sample counts, resolved from the durations and the rate;
#: * ``bias_by_time``, ``window_by_time``: 1 when N (n) comes from a duration: a held read then counts towards it
#:   (the window spans its duration, with only new samples in it), else only new samples count;
#: * ``mag_k``, ``mag_k_clean``, ``mag_k_uncal``: the heading gains 1/mag_tau, 1/mag_tau_clean and 1/mag_tau_uncal
#:   (0 = off);
#: * ``mag_hard_iron_confirm_cos``: cos(mag_hard_iron_confirm_tilt).
PARAMS = SpecRecord(
    FILTER_SPECS,
    flags=True,
    seconds_ns=False,
    extra={
        "nmni": np.int64,
        "improved": np.int64,
        "n_bias": np.int64,
        "window": np.int64,
        "bias_by_time": np.int64,
        "window_by_time": np.int64,
    },
    derived={
        "mag_k": (np.float64, lambda v: 1.0 / v.mag_tau if v.mag_tau > 0 else 0.0),
        "mag_k_clean": (np.float64, lambda v: 1.0 / v.mag_tau_clean if v.mag_tau_clean > 0.0 else 0.0),
        "mag_k_uncal": (np.float64, lambda v: 1.0 / v.mag_tau_uncal if v.mag_tau_uncal > 0.0 else 0.0),
        "mag_hard_iron_confirm_cos": (np.float64, lambda v: math.cos(math.radians(v.mag_hard_iron_confirm_tilt))),
    },
)
FILTER_PARAMS = PARAMS.dtype

# codes of the string parameters, as the record holds them
#: complementary / Kalman tilt formulations (``p.tilt_form``)
TILT_FORMS = PARAMS.codes("tilt_form")
TILT_QUATERNION, TILT_EULER = TILT_FORMS["quaternion"], TILT_FORMS["euler"]
#: NMNI start-up modes (``p.nmni_startup``)
STARTUP_MODES = PARAMS.codes("nmni_startup")
STARTUP_FIRST_REST, STARTUP_THESIS = STARTUP_MODES["first_rest"], STARTUP_MODES["rest_at_power_up"]
#: Madgwick 9D magnetometer gradient forms (``p.mag_gradient``)
MAG_FORMS = PARAMS.codes("mag_gradient")
MAG_GENERAL, MAG_PUBLISHED, MAG_TANGENTIAL, MAG_IMU_TOOLS_ENU = (
    MAG_FORMS["general"],
    MAG_FORMS["published"],
    MAG_FORMS["tangential"],
    MAG_FORMS["imu_tools_enu"],
)
#: Madgwick accelerometer gradient forms (``p.acc_gradient``)
ACC_FORMS = PARAMS.codes("acc_gradient")
ACC_GENERAL, ACC_PUBLISHED = ACC_FORMS["general"], ACC_FORMS["published"]
#: Kalman process models (``p.kalman_form``)
KF_FORMS = PARAMS.codes("kalman_form")
KF_RATE_INPUT, KF_NO_INPUT = KF_FORMS["rate_input"], KF_FORMS["no_input"]


@njit(cache=True, inline="always")
def filter_params(fp):
    """The packed parameter buffer ``fp`` (int64, :meth:`SpecRecord.pack`) as a :data:`FILTER_PARAMS` record."""
    return fp.view(FILTER_PARAMS)[0]


def params_view(fp):
    """Python side: ``fp`` as a ``numpy.record`` with the kernels' field names (same memory)."""
    return PARAMS.view(fp)


# ---- filter state --------------------------------------------------------------------------------------
# The one layout definition of the flat ``st`` array (storage and transport: the node, the batch engine and the
# tests keep ``st``); the kernels read it as the :data:`FILTER_STATE` record (:func:`filter_state`).
S_Q = 0  # 0..3 quaternion
S_EI = 4  # 4..6 Mahony integral term
S_KR = 7  # 7..12 Kalman roll  [θ, b, P00, P01, P10, P11]
S_KP = 13  # 13..18 Kalman pitch
S_KY = 19  # 19..24 Kalman yaw (9D) / yaw angle (6D)
S_ROLL = 25  # complementary roll, pitch, yaw
S_PITCH = 26
S_YAW = 27
S_INIT = 28  # 1 once initialised
S_ALP = 29  # 29..31 improved: low-passed accelerometer direction in the gyro-strapdown frame I
S_QG = 32  # 32..35 improved: gyro-only strapdown orientation q_g (sensor -> I)
S_D = 36  # 36..39 improved: correction δ (I -> ENU); q = δ ⊗ q_g
S_MB = 40  # 40..42 improved: in-motion bias estimate (subtracted from the gated rate while moving)
S_MKI = 43  # improved 9D: initial heading gain k_init (1, 1/2, 1/3 ...; 0 = regular gain only)
S_BW = 44  # 44..49 improved: 2nd-order Butterworth low-pass state (s0, s1) per axis
S_BWC = 50  # 50..53 improved: Butterworth coefficients cache (dt, b0, a1, a2)
S_MHOLD = 54  # improved 9D: time left before the clean-field heading gain applies again (s)
S_MNORM = 56  # norm of the last magnetometer sample (sensor unit; step() normalises m)
S_MD = 57  # 57..73 improved 9D: magnetic-disturbance detector state (magdist.MD_*)
S_HI = S_MD + MDK.MD_SIZE + 1  # 75..104 improved 9D: hard-iron tracker state (hardiron.HI_*)
S_KB = S_HI + HIK.HI_SIZE  # 105..107 Kalman (quaternion form): sensor-frame gyro bias estimate
S_AIT = S_KB + 3  # improved: time since initialisation spent averaging the specific force (s)
S_AIN = S_AIT + 1  # improved: samples in that average
S_MBT = S_AIN + 1  # improved: time the in-motion bias has been estimated (s)
S_RLP = S_MBT + 1  # improved: the strapdown rotation R(q_g) low-passed like the specific force (3x3, row-major)
S_RBW = S_RLP + 9  # improved: its Butterworth state (s0, s1) per element
S_RBWI = S_RBW + 18  # improved: 1 once that Butterworth state has been started (at steady state)
S_AHR = S_RBWI + 1  # improved: 3 the last raw specific force (a repeat of it is a held sample)
S_AHE = S_AHR + 3  # improved: 3 that sample in the strapdown frame I, rotated when it was new
S_AHV = S_AHE + 3  # improved: 1 once S_AHR / S_AHE hold a sample
S_TAU = S_AHV + 1  # improved: the acc low-pass time constant in use (s; 0 = none yet)
S_MHR = S_TAU + 1  # improved 9D: 3 the last raw (normalised) magnetometer sample (a repeat of it is held)
S_MHE = S_MHR + 3  # improved 9D: 3 that sample in the strapdown frame I, rotated when it was new
S_MHV = S_MHE + 3  # improved 9D: 1 once S_MHR / S_MHE hold a sample
S_RAV = S_MHV + 1  # improved: 1 while the specific-force average restarted at a first-rest adoption runs
STATE_SIZE = S_RAV + 1
KF_SIZE = 6  # one Kalman axis [θ, b, P00, P01, P10, P11]


#: One Kalman axis (:func:`kalman_axis`): ``theta`` = θ, ``b`` = gyro bias b (x = [θ, b]ᵀ of II.4), ``P`` = the
#: 2x2 covariance (``P[0, 1]`` = P01).
KALMAN_AXIS = slot_record([("theta", 0, ()), ("b", 1, ()), ("P", 2, (2, 2))], KF_SIZE)

#: The filter state as a record (:func:`filter_state`): scalars are plain fields (``s.init``), vectors nested
#: arrays (``s.q[0]``); ``kal_*`` are nested :data:`KALMAN_AXIS` records (``s.kal_roll.theta``), ``md`` the
#: nested ``magdist.MAG_STATE`` record (``s.md.dist``).
FILTER_STATE = slot_record(
    [
        ("q", S_Q, (4,)),  # orientation q (sensor -> ENU, wxyz); the output
        ("e_int", S_EI, (3,)),  # Mahony integral term Ki ∫e
        ("kal_roll", S_KR, KALMAN_AXIS),
        ("kal_pitch", S_KP, KALMAN_AXIS),
        ("kal_yaw", S_KY, KALMAN_AXIS),  # 9D Kalman yaw; 6D: only θ (the gyro-integrated yaw)
        ("rpy", S_ROLL, (3,)),  # complementary filter roll, pitch, yaw
        ("init", S_INIT, ()),  # 1 once initialised
        ("a_lp", S_ALP, (3,)),  # improved: low-passed specific force in the strapdown frame I
        ("q_g", S_QG, (4,)),  # improved: gyro-only strapdown orientation q_g (sensor -> I)
        ("delta", S_D, (4,)),  # improved: correction δ (I -> ENU); q = δ ⊗ q_g
        ("b_motion", S_MB, (3,)),  # improved: in-motion bias estimate
        ("mag_init_k", S_MKI, ()),  # improved 9D: initial heading gain k_init (1, 1/2, 1/3 ...; 0 = regular)
        ("bw", S_BW, (3, 2)),  # improved: Butterworth state (s0, s1) per axis
        ("bw_coef", S_BWC, (4,)),  # improved: Butterworth coefficients cache (Δt, b0, a1, a2)
        ("mag_hold", S_MHOLD, ()),  # improved 9D: time left before the clean-field heading gain applies (s)
        ("m_norm", S_MNORM, ()),  # norm of the last magnetometer sample
        ("md", S_MD, MDK.MAG_STATE),  # improved 9D: magnetic-disturbance detector
        ("hi", S_HI, HIK.HI_STATE),  # improved 9D: hard-iron tracker
        ("b_kf", S_KB, (3,)),  # Kalman, quaternion form: sensor-frame gyro bias estimate
        ("acc_init_t", S_AIT, ()),  # improved: time spent averaging the specific force since initialisation (s)
        ("acc_init_n", S_AIN, ()),  # improved: samples in that average
        ("mb_t", S_MBT, ()),  # improved: time the in-motion bias has been estimated (s)
        ("r_lp", S_RLP, (9,)),  # improved: R(q_g) low-passed like the specific force (row-major)
        ("r_bw", S_RBW, (9, 2)),  # improved: its Butterworth state (s0, s1) per element
        ("r_bw_init", S_RBWI, ()),  # improved: 1 once that state has been started
        ("a_raw_prev", S_AHR, (3,)),  # improved: the last raw specific force
        ("a_held_e", S_AHE, (3,)),  # improved: that sample in frame I, rotated when it was new
        ("a_held_ok", S_AHV, ()),  # improved: 1 once the two above hold a sample
        ("acc_tau", S_TAU, ()),  # improved: the acc low-pass time constant in use (s)
        ("m_raw_prev", S_MHR, (3,)),  # improved 9D: the last raw (normalised) magnetometer sample
        ("m_held_e", S_MHE, (3,)),  # improved 9D: that sample in frame I, rotated when it was new
        ("m_held_ok", S_MHV, ()),  # improved 9D: 1 once the two above hold a sample
        ("reavg", S_RAV, ()),  # improved: 1 while the average restarted at a first-rest adoption runs
    ],
    STATE_SIZE,
)


@njit(cache=True, inline="always")
def kalman_axis(s):
    """One flat Kalman axis ``s`` = [θ, b, P00, P01, P10, P11] as a :data:`KALMAN_AXIS` record (a view)."""
    return s.view(KALMAN_AXIS)[0]


@njit(cache=True, inline="always")
def filter_state(st):
    """The flat filter state ``st`` as a :data:`FILTER_STATE` record (a view: writes go to ``st``)."""
    return st.view(FILTER_STATE)[0]


# ---- NMNI state ----------------------------------------------------------------------------------------
NM_COUNT = 0  # calibration progress since its (re)start, in read samples (a window set in seconds counts a new
# sample with the held reads before it, so that it spans its duration; a window set as a count counts new samples)
NM_BIAS = 1  # 1..3 ω_bias
NM_TH = 4  # 4..6 ω_th
NM_STAT = 7  # 7..9 1 = stationary
NM_G = 10  # 10..12 gated, bias-removed rate of the last sample
NM_RENOV = 13  # number of threshold renovations (all axes)
NM_CAL_RESTARTS = 14  # start-up calibrations restarted because of motion (too many outliers)
NM_CAL_OUTLIERS = 15  # start-up samples screened out as outliers (median/MAD) in accepted calibrations
NM_PEND = 16  # improved onset confirmation: moving samples held back (not yet confirmed)
NM_PSUM = 17  # 17..19 their summed bias-removed rates (released with the confirming sample: no rotation lost)
NM_MOVING = 20  # 1 = a confirmed motion is under way (further moving samples pass at once)
NM_PREV = 21  # 21..23 the previous raw gyro sample (a repeat of it is a held sample, not new information)
NM_HASPREV = 24  # 1 once NM_PREV holds a sample
NM_AREF = 25  # 25..27 first-rest start-up: accelerometer direction at the start of the calibration window
NM_ADOPT = 28  # 1 on the sample at which a start-up bias was adopted (else 0)
NM_CALIBRATED = 29  # 1 once a bias has been adopted from a rest (or assumed at power-up by the thesis start-up)
NM_HELD = 30  # held (repeated) gyro samples seen
NM_MCUR = (
    31  # 31..33 the magnetometer direction low-passed (CAL_MAG_TAU; zeros without one), for the first-rest start-up
)
NM_MREF = 34  # 34..36 first-rest start-up: magnetometer direction at the start of the calibration window
NM_PRIOR = 37  # 37..39 the filter's own current bias estimate (improved: NMNI bias + in-motion estimate)
NM_PRIOR_OK = 40  # 1 while that estimate is trustworthy (estimated in motion long enough, not at its bound)
NM_CAL_K = 41  # new (not held) gyro samples in the calibration buffer
NM_CAL_NB = 42  # of them, the bias part (the threshold window follows it)
NM_CAL_HOLD = 43  # held reads since the last new sample, while calibrating
NM_SIZE = 44


#: The NMNI state as a record (:func:`nmni_state`).
NMNI_STATE = slot_record(
    [
        ("count", NM_COUNT, ()),  # calibration progress since its (re)start, in read samples
        ("bias", NM_BIAS, (3,)),  # ω_bias
        ("th", NM_TH, (3,)),  # ω_th
        ("stationary", NM_STAT, (3,)),  # 1 = axis stationary
        ("g", NM_G, (3,)),  # gated, bias-removed rate of the last sample
        ("renov", NM_RENOV, ()),  # threshold renovations (all axes)
        ("cal_restarts", NM_CAL_RESTARTS, ()),  # start-up calibrations restarted because of motion
        ("cal_outliers", NM_CAL_OUTLIERS, ()),  # start-up samples screened out as outliers
        ("pend", NM_PEND, ()),  # improved onset confirmation: moving samples held back
        ("psum", NM_PSUM, (3,)),  # ... and their summed bias-removed rates
        ("moving", NM_MOVING, ()),  # 1 = a confirmed motion is under way
        ("prev", NM_PREV, (3,)),  # the previous raw gyro sample
        ("has_prev", NM_HASPREV, ()),  # 1 once prev holds a sample
        ("a_ref", NM_AREF, (3,)),  # first-rest start-up: acc direction at the window start
        ("adopt", NM_ADOPT, ()),  # 1 on the sample at which a start-up bias was adopted
        ("calibrated", NM_CALIBRATED, ()),  # 1 once a start-up bias has been adopted
        ("held", NM_HELD, ()),  # held (repeated) gyro samples seen
        ("m_cur", NM_MCUR, (3,)),  # the magnetometer direction, low-passed (zeros without one)
        ("m_ref", NM_MREF, (3,)),  # first-rest start-up: magnetometer direction at the window start
        ("prior", NM_PRIOR, (3,)),  # the filter's own current bias estimate
        ("prior_ok", NM_PRIOR_OK, ()),  # 1 while that estimate is trustworthy
        ("cal_k", NM_CAL_K, ()),  # new gyro samples in the calibration buffer
        ("cal_nb", NM_CAL_NB, ()),  # of them, the bias part
        ("cal_hold", NM_CAL_HOLD, ()),  # held reads since the last new sample, while calibrating
    ],
    NM_SIZE,
)


@njit(cache=True, inline="always")
def nmni_state(nm):
    """The flat NMNI state ``nm`` as a :data:`NMNI_STATE` record (a view)."""
    return nm.view(NMNI_STATE)[0]


def state_views(st):
    """Python side: ``st`` as a ``numpy.record`` with the same field names, sharing its memory (e.g.
    ``state_views(f.st).b_motion``, ``state_views(st).kal_roll.theta``, ``state_views(st).md.dist``)."""
    return record_view(st, FILTER_STATE)


def kalman_views(s):
    """Python side: one flat Kalman axis (6 slots) as a ``numpy.record`` (``theta``, ``b``, ``P``), same memory."""
    return record_view(s, KALMAN_AXIS)


def nmni_views(nm):
    """Python side: ``nm`` as a ``numpy.record`` (``count``, ``bias``, ``th``, ...), same memory."""
    return record_view(nm, NMNI_STATE)


# step() return codes
OK, GYRO_ONLY, SKIPPED = 0, 1, 2


@njit(cache=True, inline="always")
def kalman_update(kf, z, rate, dt, q_acc, q_bias, r, form=0):
    """One predict+correct of the [θ, b] filter on the named axis ``kf`` (a :data:`KALMAN_AXIS` record, in place);
    returns θ.

    ``form`` KF_RATE_INPUT (0), the thesis (prose of Step 2 and Fig. IV.3: the gyro drives the prediction):
    x' = B x + [Δt, 0]ᵀ·rate.  ``form`` KF_NO_INPUT (1), eq. II.12 read literally: x' = B x, ``rate`` ignored.
    Both: P' = B P Bᵀ + diag(Q_acc, Q_bias)·Δt (the prose of II.9), B = [[1, −Δt], [0, 1]], H = [1, 0],
    S = P'00 + R, K = P' Hᵀ / S, P = (I − K H) P'."""
    # state x = [θ, b] and covariance P (the names of the thesis' II.4-II.15)
    theta, b = kf.theta, kf.b
    P = kf.P
    P00, P01, P10, P11 = P[0, 0], P[0, 1], P[1, 0], P[1, 1]
    # predict: x' = B x (+ input), P' = B P Bᵀ + Q
    th = theta - dt * b if form == KF_NO_INPUT else theta + dt * (rate - b)
    p00 = P00 + dt * (dt * P11 - P01 - P10 + q_acc)
    p01 = P01 - dt * P11
    p10 = P10 - dt * P11
    p11 = P11 + q_bias * dt
    # correct: innovation y = z − H x', S = H P' Hᵀ + R, K = P' Hᵀ / S, x = x' + K y, P = (I − K H) P'
    S = p00 + r
    k0 = p00 / S
    k1 = p10 / S
    y = z - th
    kf.theta = th + k0 * y
    kf.b = b + k1 * y
    P[0, 0] = p00 - k0 * p00
    P[0, 1] = p01 - k0 * p01
    P[1, 0] = p10 - k1 * p00
    P[1, 1] = p11 - k1 * p01
    return kf.theta


@njit(cache=True, inline="always")
def kalman_step(s, z, rate, dt, q_acc, q_bias, r, form=0):
    """:func:`kalman_update` on a flat axis ``s`` = [θ, b, P00, P01, P10, P11] (in place); returns θ."""
    return kalman_update(kalman_axis(s), z, rate, dt, q_acc, q_bias, r, form)


@njit(cache=True)
def kalman_batch_kernel(s, z, rate, dt, q_acc, q_bias, r, initialized, theta, bias, form=0):
    kf = kalman_axis(s)
    n = z.shape[0]
    start = 0
    if not initialized and n > 0:
        kf.theta = z[0]
        theta[0] = kf.theta
        bias[0] = kf.b
        start = 1
    for i in range(start, n):
        kalman_update(kf, z[i], rate[i], dt[i], q_acc, q_bias, r, form)
        theta[i] = kf.theta
        bias[i] = kf.b


# ---- NMNI ----------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _gate(n, j, w, ars):
    """Gate one bias-removed axis rate ``w``; returns True if the axis is moving."""
    a = abs(w)
    th = n.th[j]
    if a <= th:
        n.g[j] = 0.0
        n.stationary[j] = 1.0
        return False
    if a - th < ars:
        # renovating model: the threshold grows by less than one ARS step
        n.th[j] = a
        n.renov += 1.0
        n.g[j] = 0.0
        n.stationary[j] = 1.0
        return False
    n.g[j] = w
    n.stationary[j] = 0.0
    return True


# Robust start-up calibration: the N rest samples and the n threshold samples are screened with the
# median and the MAD (scaled to σ by 1.4826).  Samples further than CAL_K σ (+ 1 ARS step, the quantisation
# floor) from the median are outliers: they are left out of the bias mean and of the threshold maximum.  More
# than CAL_MAX_FRACTION outliers on any axis, or a robust spread (1.4826·MAD) above CAL_MAX_SIGMA (rad/s; ~30x the
# rate noise of a MEMS gyro at rest, e.g. LSM9DS1 ~0.1 dps rms at 119 Hz), means the sensor moved during start-up:
# the calibration restarts (counted in ``n.cal_restarts``; the node reports it).  A rotation at a constant rate
# during the whole start-up cannot be told from a bias by the gyro alone.
CAL_K = 6.0
CAL_MAX_FRACTION = 0.2
CAL_MAX_SIGMA = 0.05
CAL_MIN_SIGMA = 1e-4  # rad/s: floor of σ (with 0.5 ARS, the quantisation noise) so a MAD of 0 screens nothing valid


@njit(cache=True, inline="always")
def _cal_sigma(mad, ars):
    s = 1.4826 * mad
    return max(s, 0.5 * ars, CAL_MIN_SIGMA)


@njit(cache=True)
def _restart_calibration(n):
    n.count = 0.0
    n.cal_restarts += 1.0
    n.pend = 0.0
    n.moving = 0.0
    for j in range(3):
        n.psum[j] = 0.0
    for j in range(3):
        n.g[j] = 0.0
        n.stationary[j] = 1.0
    return True


@njit(cache=True)
def _robust_bias(n, buf, n_bias, ars):
    """Bias = mean of the median/MAD inliers of buf[:n_bias]; False (restart) when too many outliers."""
    total = 0
    bias = np.zeros(3)
    for j in range(3):
        col = buf[:n_bias, j].copy()
        med = np.median(col)
        mad = np.median(np.abs(col - med))
        if 1.4826 * mad > CAL_MAX_SIGMA:
            return False
        lim = CAL_K * _cal_sigma(mad, ars) + ars
        acc = 0.0
        n_in = 0
        for k in range(n_bias):
            if abs(col[k] - med) <= lim:
                acc += col[k]
                n_in += 1
        if n_in == 0 or (n_bias - n_in) > CAL_MAX_FRACTION * n_bias:
            return False
        bias[j] = acc / n_in
        total += n_bias - n_in
    for j in range(3):
        n.bias[j] = bias[j]
    n.cal_outliers += total
    return True


@njit(cache=True)
def _robust_threshold(n, buf, n_bias, n_win, ars):
    """ω_th = max over the window of the |ω − bias| values within CAL_K σ (+ 1 ARS step), σ = 1.4826·MAD of the
    N signed rest samples still in buf[:n_bias] (the folded, quantised |ω − bias| values have no usable MAD of
    their own); False (restart) when too many outliers (motion)."""
    total = 0
    th = np.zeros(3)
    for j in range(3):
        rest = buf[:n_bias, j].copy()
        med0 = np.median(rest)
        lim = CAL_K * _cal_sigma(np.median(np.abs(rest - med0)), ars) + ars
        col = buf[n_bias : n_bias + n_win, j]
        mx = 0.0
        n_in = 0
        for k in range(n_win):
            if col[k] <= lim:
                n_in += 1
                if col[k] > mx:
                    mx = col[k]
        if (n_win - n_in) > CAL_MAX_FRACTION * n_win:
            return False
        th[j] = mx
        total += n_win - n_in
    for j in range(3):
        n.th[j] = th[j]
    n.cal_outliers += total
    return True


# First-rest start-up (the default): the calibration window only fills while the sensor is really at rest.  A sample
# whose rate differs from the window's first sample (bias phase) or from the adopted bias (threshold phase) by more
# than CAL_JUMP on any axis, or whose accelerometer direction has turned by more than CAL_MAX_TILT from the window's
# first, starts a new window at once (not counted as a restart: in motion that is the normal case).  A constant
# rotation about the vertical at power-up changes neither and cannot be told from a bias by the sensor alone.
CAL_JUMP = 0.2  # rad/s (~11 deg/s): far above the rate noise of any MEMS gyro at rest
CAL_MAX_TILT_COS = math.cos(math.radians(2.0))
# In 9D the magnetometer direction (low-passed with CAL_MAG_TAU: a MEMS magnetometer's direction noise is degrees
# per sample) must not have turned by more than the same 2° between the window's start and its end either (a
# constant rotation about the vertical turns it).  In 6D such a rotation is told from a rest only by the filter's own bias
# estimate: when it is trustworthy (``n.prior_ok``: the improved variant has estimated the bias in motion for
# PRIOR_MIN_TIME and the estimate is not at its bound), a window whose bias differs from it by more than
# CAL_PRIOR_TOL on any axis is not a rest (counted as a restart).
CAL_PRIOR_TOL = 0.05  # rad/s (~2.9 deg/s)
CAL_MAG_TAU = 0.2  # s
PRIOR_MIN_TIME = 10.0  # s


@njit(cache=True, inline="always")
def _cal_seed(n, buf, gx, gy, gz, ax, ay, az, use_acc):
    """Start a calibration window with this sample (the first-rest start-up)."""
    n.count = 1.0
    n.cal_k = 1.0
    n.cal_hold = 0.0
    buf[0, 0] = gx
    buf[0, 1] = gy
    buf[0, 2] = gz
    if use_acc:
        n.a_ref[0] = ax
        n.a_ref[1] = ay
        n.a_ref[2] = az
    else:
        n.a_ref[0] = 0.0
        n.a_ref[1] = 0.0
        n.a_ref[2] = 0.0
    for j in range(3):
        n.m_ref[j] = n.m_cur[j]


@njit(cache=True, inline="always")
def _reject_window(n, b0, b1, b2):
    """A bias window that was no rest: the bias in use (``b0, b1, b2``) is kept, the window restarts (counted)."""
    n.bias[0] = b0
    n.bias[1] = b1
    n.bias[2] = b2
    n.cal_restarts += 1.0
    n.count = 0.0


@njit(cache=True, inline="always")
def _cal_feed(n, buf, p, gx, gy, gz, ax, ay, az, use_acc):
    """Feed one new (not held) raw gyro sample into the start-up calibration: N bias samples, then n threshold
    samples (:func:`_robust_bias`, :func:`_robust_threshold`).  Thesis start-up: a failed window restarts the
    calibration.  First-rest start-up: motion (CAL_JUMP, CAL_MAX_TILT) starts a new window with this sample, and a
    threshold window that fails keeps the bias already adopted."""
    n_bias = p.n_bias
    n_win = p.window
    c = int(n.count)
    first = p.nmni_startup != STARTUP_THESIS
    if first:
        if c == 0:
            _cal_seed(n, buf, gx, gy, gz, ax, ay, az, use_acc)
            if n_bias == 1:
                n.count = 0.0  # (handled by the generic path below)
            else:
                return
        else:
            moved = False
            if c < n_bias:
                moved = (
                    abs(gx - buf[0, 0]) > CAL_JUMP or abs(gy - buf[0, 1]) > CAL_JUMP or abs(gz - buf[0, 2]) > CAL_JUMP
                )
            else:
                moved = (
                    abs(gx - n.bias[0]) > CAL_JUMP or abs(gy - n.bias[1]) > CAL_JUMP or abs(gz - n.bias[2]) > CAL_JUMP
                )
            if use_acc and not moved:
                r2 = n.a_ref[0] * n.a_ref[0] + n.a_ref[1] * n.a_ref[1] + n.a_ref[2] * n.a_ref[2]
                if r2 > 0.0:
                    moved = ax * n.a_ref[0] + ay * n.a_ref[1] + az * n.a_ref[2] < CAL_MAX_TILT_COS
                else:
                    n.a_ref[0] = ax
                    n.a_ref[1] = ay
                    n.a_ref[2] = az
            if moved:
                _cal_seed(n, buf, gx, gy, gz, ax, ay, az, use_acc)
                return
        c = int(n.count)
    k = int(n.cal_k)
    if c == 0:
        # a new window (the thesis start-up, or a restart): nothing held counts before its first sample
        k = 0
        n.cal_hold = 0.0
    if k >= buf.shape[0]:
        # (cannot happen: every new sample advances the count by at least one; kept so that no state can write
        # past the buffer) start a new window
        n.count = 0.0
        return
    if c < n_bias:
        buf[k, 0] = gx
        buf[k, 1] = gy
        buf[k, 2] = gz
        w = 1 + int(n.cal_hold) if p.bias_by_time != 0 else 1
        n.cal_hold = 0.0
        n.cal_k = k + 1
        if c + w >= n_bias:
            old0 = n.bias[0]
            old1 = n.bias[1]
            old2 = n.bias[2]
            if not _robust_bias(n, buf, k + 1, p.nmni_ars_rad):
                if first:
                    n.cal_restarts += 1.0
                    n.count = 0.0
                else:
                    _restart_calibration(n)
                return
            if first:
                mr2 = n.m_ref[0] * n.m_ref[0] + n.m_ref[1] * n.m_ref[1] + n.m_ref[2] * n.m_ref[2]
                mc2 = n.m_cur[0] * n.m_cur[0] + n.m_cur[1] * n.m_cur[1] + n.m_cur[2] * n.m_cur[2]
                if mr2 > 0.0 and mc2 > 0.0:
                    cm = (n.m_cur[0] * n.m_ref[0] + n.m_cur[1] * n.m_ref[1] + n.m_cur[2] * n.m_ref[2]) / math.sqrt(
                        mr2 * mc2
                    )
                    if cm < CAL_MAX_TILT_COS:
                        # the field turned during the window (a rotation about the vertical): not a rest
                        _reject_window(n, old0, old1, old2)
                        return
            if first and n.prior_ok > 0.5:
                if (
                    abs(n.bias[0] - n.prior[0]) > CAL_PRIOR_TOL
                    or abs(n.bias[1] - n.prior[1]) > CAL_PRIOR_TOL
                    or abs(n.bias[2] - n.prior[2]) > CAL_PRIOR_TOL
                ):
                    # a steady rotation, not a rest
                    _reject_window(n, old0, old1, old2)
                    return
            n.adopt = 1.0
            n.calibrated = 1.0
            n.cal_nb = k + 1
            n.count = n_bias
        else:
            n.count = c + w
        return
    nb = int(n.cal_nb)
    buf[k, 0] = abs(gx - n.bias[0])
    buf[k, 1] = abs(gy - n.bias[1])
    buf[k, 2] = abs(gz - n.bias[2])
    w = 1 + int(n.cal_hold) if p.window_by_time != 0 else 1
    n.cal_hold = 0.0
    n.cal_k = k + 1
    if c + w >= n_bias + n_win:
        if not _robust_threshold(n, buf, nb, k + 1 - nb, p.nmni_ars_rad):
            if first:
                n.cal_restarts += 1.0
                n.count = 0.0
            else:
                _restart_calibration(n)
            return
        n.count = n_bias + n_win
        return
    n.count = c + w


@njit(cache=True, inline="always")
def nmni_step(n, buf, p, gx, gy, gz, dt, held=False, ax=0.0, ay=0.0, az=0.0, use_acc=False):
    """Gate one raw gyro sample on the NMNI state ``n`` (:data:`NMNI_STATE` record) with the parameters ``p``
    (:class:`NmniP`: N = ``p.n_bias``, n = ``p.window``, ARS = ``p.nmni_ars_rad``); writes the gated rate to ``n.g``;
    returns True if all axes are stationary.

    ``held``: the sample repeats the previous raw gyro sample (a sensor that updates slower than it is read): it
    is integrated as usual but is not new information, so it never enters the calibration window, never
    confirms a motion onset and never re-estimates the bias at rest.  A window set in seconds still spans its
    duration (``p.bias_by_time``, ``p.window_by_time``): a new sample counts with the held reads before it, so a
    gyro that updates at half the read rate fills a 1 s window with half as many samples in 1 s, not in 2 s.
    ``ax, ay, az`` (unit, ``use_acc``): the accelerometer direction, used by the first-rest start-up to tell a
    rest from a slow rotation.

    Start-up (``p.nmni_startup``): STARTUP_FIRST_REST (default): until a bias and a threshold exist the rate passes
    ungated with the current bias removed (0, or a stored bias) and the filter integrates it; the window fills
    only at a real rest, whenever that comes.  STARTUP_THESIS: the thesis' start-up, the sensor assumed at rest
    at power-up: the N + n calibration samples are output as zero rate and motion restarts the calibration."""
    n_bias = p.n_bias
    n_win = p.window
    n.adopt = 0.0
    c = int(n.count)
    if c < n_bias + n_win:
        if not held:
            _cal_feed(n, buf, p, gx, gy, gz, ax, ay, az, use_acc)
        elif c > 0:
            n.cal_hold += 1.0
        if p.nmni_startup == STARTUP_THESIS:
            # the thesis: the sensor is assumed at rest -> output zero rate
            if int(n.count) >= n_bias:
                n.calibrated = 1.0
            for j in range(3):
                n.g[j] = 0.0
                n.stationary[j] = 1.0
            return True
        n.g[0] = gx - n.bias[0]
        n.g[1] = gy - n.bias[1]
        n.g[2] = gz - n.bias[2]
        for j in range(3):
            n.stationary[j] = 0.0
        return False
    # gating: |ω − ω_bias| ≤ ω_th -> 0 (stationary), renovating the threshold within one ARS step
    ars = p.nmni_ars_rad
    m0 = _gate(n, 0, gx - n.bias[0], ars)
    m1 = _gate(n, 1, gy - n.bias[1], ars)
    m2 = _gate(n, 2, gz - n.bias[2], ars)
    still = not (m0 or m1 or m2)
    if not still and p.improved != 0 and p.joint_gating != 0:
        # improved: one axis moving -> the others pass too (small real rates are not cut off)
        n.g[0] = gx - n.bias[0]
        n.g[1] = gy - n.bias[1]
        n.g[2] = gz - n.bias[2]
    if p.improved != 0 and p.motion_confirm_samples > 1:
        # improved onset confirmation: from rest, a motion counts only after p.confirm consecutive moving
        # samples, so a lone noise sample above the threshold is not integrated (at rest it would be a random
        # walk of the heading).  The held-back rates are released with the confirming sample, so a real
        # onset loses no rotation (it is only delayed by p.confirm − 1 samples).
        if still:
            n.pend = 0.0
            n.moving = 0.0
            for j in range(3):
                n.psum[j] = 0.0
        elif n.moving < 0.5:
            if held or n.pend + 1.0 < p.motion_confirm_samples:
                # (a held read repeats the last sample: it is integrated, but it confirms nothing)
                if not held:
                    n.pend += 1.0
                for j in range(3):
                    n.psum[j] += n.g[j]
                    n.g[j] = 0.0
                return True
            for j in range(3):
                n.g[j] += n.psum[j]
                n.psum[j] = 0.0
            n.pend = 0.0
            n.moving = 1.0
    if still and p.improved != 0 and p.rest_bias_tau > 0.0 and not held:
        # improved: re-estimate the bias while all three axes are at rest (first-order low-pass)
        k = dt / (p.rest_bias_tau + dt)
        n.bias[0] += k * (gx - n.bias[0])
        n.bias[1] += k * (gy - n.bias[1])
        n.bias[2] += k * (gz - n.bias[2])
    return still


# ---- quaternion helpers --------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _rpy_to_q(q, roll, pitch, yaw):
    """q = q_z(yaw) ⊗ q_y(pitch) ⊗ q_x(roll) (ZYX) written into the view ``q``."""
    cr = math.cos(0.5 * roll)
    sr = math.sin(0.5 * roll)
    cp = math.cos(0.5 * pitch)
    sp = math.sin(0.5 * pitch)
    cy = math.cos(0.5 * yaw)
    sy = math.sin(0.5 * yaw)
    q[0] = cr * cp * cy + sr * sp * sy
    q[1] = sr * cp * cy - cr * sp * sy
    q[2] = cr * sp * cy + sr * cp * sy
    q[3] = cr * cp * sy - sr * sp * cy


@njit(cache=True, inline="always")
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, inline="always")
def _heading(roll, pitch, mx, my, mz):
    """ENU yaw (ZYX) that points the horizontal magnetic field to north (+y)."""
    cr = math.cos(roll)
    sr = math.sin(roll)
    cp = math.cos(pitch)
    sp = math.sin(pitch)
    hx = cp * mx + sp * (sr * my + cr * mz)
    hy = cr * my - sr * mz
    return _wrap(0.5 * math.pi - math.atan2(hy, hx))


@njit(cache=True, inline="always")
def _kalman_reset(kf, angle):
    """θ = angle, b = 0, P = 0."""
    kf.theta = angle
    kf.b = 0.0
    kf.P[0, 0] = 0.0
    kf.P[0, 1] = 0.0
    kf.P[1, 0] = 0.0
    kf.P[1, 1] = 0.0


@njit(cache=True, inline="always")
def _init(s, ax, ay, az, mx, my, mz, use_mag, acc_norm):
    """Initial orientation from the first accelerometer (and magnetometer) sample, every filter's state."""
    roll = math.atan2(ay, az)
    pitch = math.atan2(-ax, math.sqrt(ay * ay + az * az))
    yaw = 0.0
    if use_mag:
        yaw = _heading(roll, pitch, mx, my, mz)
    _rpy_to_q(s.q, roll, pitch, yaw)
    s.rpy[0] = roll
    s.rpy[1] = pitch
    s.rpy[2] = yaw
    _kalman_reset(s.kal_roll, roll)
    _kalman_reset(s.kal_pitch, pitch)
    _kalman_reset(s.kal_yaw, yaw)
    s.e_int[0] = 0.0
    s.e_int[1] = 0.0
    s.e_int[2] = 0.0
    s.a_lp[0] = 0.0
    s.a_lp[1] = 0.0
    s.a_lp[2] = acc_norm
    for k in range(4):
        s.q_g[k] = s.q[k]
        s.delta[k] = 0.0
    s.delta[0] = 1.0
    s.bw_coef[0] = 0.0
    s.mag_init_k = 1.0
    s.b_kf[0] = 0.0
    s.b_kf[1] = 0.0
    s.b_kf[2] = 0.0
    s.acc_init_t = 0.0
    s.acc_init_n = 0.0
    s.mb_t = 0.0
    for k in range(9):
        s.r_lp[k] = 1.0 if k % 4 == 0 else 0.0
    s.r_bw_init = 0.0
    s.a_held_ok = 0.0
    s.acc_tau = 0.0
    s.m_held_ok = 0.0
    s.reavg = 0.0
    s.init = 1.0


@njit(cache=True, inline="always")
def _qdot(w, x, y, z, gx, gy, gz):
    """Quaternion derivative ½ q ⊗ (0, ω)."""
    return (
        0.5 * (-x * gx - y * gy - z * gz),
        0.5 * (w * gx + y * gz - z * gy),
        0.5 * (w * gy - x * gz + z * gx),
        0.5 * (w * gz + x * gy - y * gx),
    )


@njit(cache=True, inline="always")
def _advance(q, w, x, y, z, dw, dx, dy, dz, dt):
    """q = normalise(q + q̇ Δt) (``q`` a 4-view, (w, x, y, z) its current value)."""
    w += dt * dw
    x += dt * dx
    y += dt * dy
    z += dt * dz
    n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    q[0] = w * n
    q[1] = x * n
    q[2] = y * n
    q[3] = z * n


@njit(cache=True, inline="always")
def _integrate(q, gx, gy, gz, dt):
    """q += ½ q ⊗ ω Δt, normalised (``q`` a 4-view)."""
    w = q[0]
    x = q[1]
    y = q[2]
    z = q[3]
    dw, dx, dy, dz = _qdot(w, x, y, z, gx, gy, gz)
    _advance(q, w, x, y, z, dw, dx, dy, dz, dt)


@njit(cache=True, inline="always")
def _gd(w, x, y, z, dx2, dy2, dz2, vx, vy, vz):
    """Jᵀ f of Madgwick (2010) eqs. (25)-(34) for one reference direction: f = Rᵀ(q) d − v with the report's
    polynomial form of Rᵀ (diagonal terms written 2·(½ − ·²)), d given as 2·d = (dx2, dy2, dz2) and v the
    normalised measurement; returns the four components of Jᵀ f.  Term for term imu_tools'
    ``addGradientDescentStep`` (imu_filter_madgwick/src/imu_filter.cpp) and ``ahrs.filters.Madgwick``."""
    f0 = dx2 * (0.5 - y * y - z * z) + dy2 * (w * z + x * y) + dz2 * (x * z - w * y) - vx
    f1 = dx2 * (x * y - w * z) + dy2 * (0.5 - x * x - z * z) + dz2 * (w * x + y * z) - vy
    f2 = dx2 * (w * y + x * z) + dy2 * (y * z - w * x) + dz2 * (0.5 - x * x - y * y) - vz
    return (
        (dy2 * z - dz2 * y) * f0 + (-dx2 * z + dz2 * x) * f1 + (dx2 * y - dy2 * x) * f2,
        (dy2 * y + dz2 * z) * f0 + (dx2 * y - 2.0 * dy2 * x + dz2 * w) * f1 + (dx2 * z - dy2 * w - 2.0 * dz2 * x) * f2,
        (-2.0 * dx2 * y + dy2 * x - dz2 * w) * f0 + (dx2 * x + dz2 * z) * f1 + (dx2 * w + dy2 * z - 2.0 * dz2 * y) * f2,
        (-2.0 * dx2 * z + dy2 * w + dz2 * x) * f0
        + (-dx2 * w - 2.0 * dy2 * z + dz2 * y) * f1
        + (dx2 * x + dy2 * y) * f2,
    )


@njit(cache=True, inline="always")
def _gd_xz(w, x, y, z, dx2, dz2, vx, vy, vz):
    """:func:`_gd` with d = (d_x, 0, d_z) (the report's field reference), the zero terms left out."""
    f0 = dx2 * (0.5 - y * y - z * z) + dz2 * (x * z - w * y) - vx
    f1 = dx2 * (x * y - w * z) + dz2 * (w * x + y * z) - vy
    f2 = dx2 * (w * y + x * z) + dz2 * (0.5 - x * x - y * y) - vz
    return (
        -dz2 * y * f0 + (-dx2 * z + dz2 * x) * f1 + dx2 * y * f2,
        dz2 * z * f0 + (dx2 * y + dz2 * w) * f1 + (dx2 * z - 2.0 * dz2 * x) * f2,
        (-2.0 * dx2 * y - dz2 * w) * f0 + (dx2 * x + dz2 * z) * f1 + (dx2 * w - 2.0 * dz2 * y) * f2,
        (-2.0 * dx2 * z + dz2 * x) * f0 + (-dx2 * w + dz2 * y) * f1 + dx2 * x * f2,
    )


_C45 = math.sqrt(0.5)


@njit(cache=True, inline="always")
def _mag_published(w, x, y, z, mx, my, mz):
    """Magnetometer rows of the published Madgwick MARG gradient (Madgwick 2010 eqs. (29)-(34), (45)-(46)):
    reference b = (b_x, 0, b_z) in the report's earth frame (x = magnetic north, z = up, i.e. NWU), full
    Jᵀ f_b (tangential and radial part).  The ENU state q is expressed in that frame, q_N = r* ⊗ q with
    r = rotation of +90° about z (NWU -> ENU), and the gradient is mapped back with r ⊗ (·), so the step is
    exactly the published step on the same physical orientation (ahrs, imu_tools with world_frame 'nwu')."""
    qw = _C45 * (w + z)
    qx = _C45 * (x + y)
    qy = _C45 * (y - x)
    qz = _C45 * (z - w)
    hx, hy, hz = _rot(w, x, y, z, mx, my, mz)
    bx = math.sqrt(hx * hx + hy * hy)
    g0, g1, g2, g3 = _gd_xz(qw, qx, qy, qz, 2.0 * bx, 2.0 * hz, mx, my, mz)
    return _C45 * (g0 - g3), _C45 * (g1 - g2), _C45 * (g2 + g1), _C45 * (g3 + g0)


@njit(cache=True, inline="always")
def _mag_imu_tools_enu(w, x, y, z, mx, my, mz):
    """imu_tools' ENU form: the same Jᵀ f with b = (0, b_h, b_z) placed on the ENU north axis y.  Off the unit
    sphere the report's polynomial differs from the NWU one, so the radial part (and the normalisation) differ
    from :func:`_mag_published` by ~1e-4 of the step."""
    hx, hy, hz = _rot(w, x, y, z, mx, my, mz)
    bh = math.sqrt(hx * hx + hy * hy)
    return _gd(w, x, y, z, 0.0, 2.0 * bh, 2.0 * hz, mx, my, mz)


@njit(cache=True, inline="always")
def _mag_tangential(w, x, y, z, mx, my, mz):
    """The suite's earlier form (kept as an option): gradient 2·b ⊗ q ⊗ m with b = [0, b_h, b_z] in ENU, only its
    tangential part (the radial part along q removed), scaled like the acc part."""
    hx, hy, hz = _rot(w, x, y, z, mx, my, mz)
    bh = math.sqrt(hx * hx + hy * hy)
    bz = hz
    # p = b ⊗ q  with b = (0, 0, bh, bz)
    pw = -bh * y - bz * z
    px = bh * z - bz * y
    py = bh * w + bz * x
    pz = -bh * x + bz * w
    # r = p ⊗ (0, m)
    rw = -px * mx - py * my - pz * mz
    rx = pw * mx + py * mz - pz * my
    ry = pw * my - px * mz + pz * mx
    rz = pw * mz + px * my - py * mx
    d = rw * w + rx * x + ry * y + rz * z
    return 2.0 * (rw - d * w), 2.0 * (rx - d * x), 2.0 * (ry - d * y), 2.0 * (rz - d * z)


@njit(cache=True, inline="always")
def _gd_general(w, x, y, z, vx, vy, vz, sx, sy, sz):
    """Jᵀf of f = q⁻¹ ⊗ (0, v) ⊗ q − s without the unit-norm substitution (thesis eq. II.29-II.30 as printed):
    ∇ ½|f|² = 2|v|²|q|² q + 2 (0, v) ⊗ q ⊗ (0, s).  Right-multiplying q by a mounting r (and s by r*·r) maps it to
    ∇ ⊗ r, so its norm, and the normalised step, do not depend on the mounting."""
    # p = (0, v) ⊗ q
    pw = -(vx * x + vy * y + vz * z)
    px = w * vx + vy * z - vz * y
    py = w * vy + vz * x - vx * z
    pz = w * vz + vx * y - vy * x
    c = 2.0 * (vx * vx + vy * vy + vz * vz) * (w * w + x * x + y * y + z * z)
    return (
        c * w + 2.0 * (-(px * sx + py * sy + pz * sz)),
        c * x + 2.0 * (pw * sx + py * sz - pz * sy),
        c * y + 2.0 * (pw * sy + pz * sx - px * sz),
        c * z + 2.0 * (pw * sz + px * sy - py * sx),
    )


@njit(cache=True, inline="always")
def _mag_general(w, x, y, z, mx, my, mz):
    """Magnetometer rows in the general form (:func:`_gd_general`) with b = (0, b_h, b_z) in ENU, b_h = √(h_x² +
    h_y²), b_z = h_z, h = q ⊗ m̂ ⊗ q*."""
    hx, hy, hz = _rot(w, x, y, z, mx, my, mz)
    return _gd_general(w, x, y, z, 0.0, math.sqrt(hx * hx + hy * hy), hz, mx, my, mz)


@njit(cache=True, inline="always")
def _madgwick(q, gx, gy, gz, ax, ay, az, mx, my, mz, use_acc, use_mag, p, dt):
    """Madgwick (2010) step on the quaternion view ``q`` with :class:`MadgwickP` ``p``:
    q̇ = ½ q ⊗ ω − β ∇f/|∇f|."""
    w = q[0]
    x = q[1]
    y = q[2]
    z = q[3]
    dw, dx, dy, dz = _qdot(w, x, y, z, gx, gy, gz)
    if use_acc:
        if p.acc_gradient == ACC_GENERAL:
            # gradient of ½|q⁻¹ ⊗ e_z ⊗ q − â|² (thesis eq. II.29-II.30, no substitution)
            s0, s1, s2, s3 = _gd_general(w, x, y, z, 0.0, 0.0, 1.0, ax, ay, az)
        else:
            # gradient of ½|Rᵀ e_z − â|² (Madgwick 2010, IMU form: |q| = 1 substituted)
            ww = w * w
            xx = x * x
            yy = y * y
            zz = z * z
            s0 = 4.0 * w * yy + 2.0 * y * ax + 4.0 * w * xx - 2.0 * x * ay
            s1 = (
                4.0 * x * zz
                - 2.0 * z * ax
                + 4.0 * ww * x
                - 2.0 * w * ay
                - 4.0 * x
                + 8.0 * x * xx
                + 8.0 * x * yy
                + 4.0 * x * az
            )
            s2 = (
                4.0 * ww * y
                + 2.0 * w * ax
                + 4.0 * y * zz
                - 2.0 * z * ay
                - 4.0 * y
                + 8.0 * y * xx
                + 8.0 * y * yy
                + 4.0 * y * az
            )
            s3 = 4.0 * xx * z - 2.0 * x * ax + 4.0 * yy * z - 2.0 * y * ay
        if use_mag:
            if p.mag_gradient == MAG_GENERAL:
                m0, m1, m2, m3 = _mag_general(w, x, y, z, mx, my, mz)
            elif p.mag_gradient == MAG_TANGENTIAL:
                m0, m1, m2, m3 = _mag_tangential(w, x, y, z, mx, my, mz)
            elif p.mag_gradient == MAG_IMU_TOOLS_ENU:
                m0, m1, m2, m3 = _mag_imu_tools_enu(w, x, y, z, mx, my, mz)
            else:
                m0, m1, m2, m3 = _mag_published(w, x, y, z, mx, my, mz)
            s0 += m0
            s1 += m1
            s2 += m2
            s3 += m3
        ns = s0 * s0 + s1 * s1 + s2 * s2 + s3 * s3
        if ns > 0.0:
            ns = p.beta / math.sqrt(ns)
            dw -= ns * s0
            dx -= ns * s1
            dy -= ns * s2
            dz -= ns * s3
    _advance(q, w, x, y, z, dw, dx, dy, dz, dt)


@njit(cache=True, inline="always")
def _mahony(q, e_int, gx, gy, gz, ax, ay, az, mx, my, mz, use_acc, use_mag, p, dt):
    """Mahony PI step on the quaternion view ``q`` (integral term in the view ``e_int``) with :class:`MahonyP`
    ``p``: ω + Kp e + Ki ∫e, e = â × v (+ m × u)."""
    kp = p.kp
    ki = p.ki
    w = q[0]
    x = q[1]
    y = q[2]
    z = q[3]
    if use_acc:
        # estimated gravity direction in the sensor frame v = Rᵀ e_z; e = â × v
        vx = 2.0 * (x * z - w * y)
        vy = 2.0 * (w * x + y * z)
        vz = w * w - x * x - y * y + z * z
        ex = ay * vz - az * vy
        ey = az * vx - ax * vz
        ez = ax * vy - ay * vx
        if use_mag:
            ww = w * w
            xx = x * x
            yy = y * y
            zz = z * z
            hx, hy, hz = _rot(w, x, y, z, mx, my, mz)
            bh = math.sqrt(hx * hx + hy * hy)
            # estimated field direction in the sensor frame u = Rᵀ [0, bh, hz]
            ux = 2.0 * (x * y + w * z) * bh + 2.0 * (x * z - w * y) * hz
            uy = (ww - xx + yy - zz) * bh + 2.0 * (y * z + w * x) * hz
            uz = 2.0 * (y * z - w * x) * bh + (ww - xx - yy + zz) * hz
            ex += my * uz - mz * uy
            ey += mz * ux - mx * uz
            ez += mx * uy - my * ux
        if ki > 0.0:
            e_int[0] += ki * ex * dt
            e_int[1] += ki * ey * dt
            e_int[2] += ki * ez * dt
        gx += kp * ex + e_int[0]
        gy += kp * ey + e_int[1]
        gz += kp * ez + e_int[2]
    else:
        gx += e_int[0]
        gy += e_int[1]
        gz += e_int[2]
    _integrate(q, gx, gy, gz, dt)


@njit(cache=True, inline="always")
def _euler_rates(roll, pitch, gx, gy, gz):
    sr = math.sin(roll)
    cr = math.cos(roll)
    cp = math.cos(pitch)
    if abs(cp) < 1e-6:
        cp = 1e-6 if cp >= 0 else -1e-6
    tp = math.sin(pitch) / cp
    return (gx + sr * tp * gy + cr * tp * gz, cr * gy - sr * gz, (sr * gy + cr * gz) / cp)


@njit(cache=True, inline="always")
def _complementary(s, gx, gy, gz, ax, ay, az, mx, my, mz, use_acc, use_mag, p, dt):
    """Complementary filter with :class:`ComplementaryP` ``p``: angle = α (angle + rate Δt) + (1 − α) angle_acc."""
    alpha = p.alpha
    roll = s.rpy[0]
    pitch = s.rpy[1]
    yaw = s.rpy[2]
    dr, dp, dy = _euler_rates(roll, pitch, gx, gy, gz)
    roll = _wrap(roll + dr * dt)
    pitch = pitch + dp * dt
    yaw = _wrap(yaw + dy * dt)
    if use_acc:
        ra = math.atan2(ay, az)
        pa = math.atan2(-ax, math.sqrt(ay * ay + az * az))
        roll = _wrap(roll + (1.0 - alpha) * _wrap(ra - roll))
        pitch = pitch + (1.0 - alpha) * (pa - pitch)
        if use_mag:
            ya = _heading(roll, pitch, mx, my, mz)
            yaw = _wrap(yaw + (1.0 - alpha) * _wrap(ya - yaw))
    s.rpy[0] = roll
    s.rpy[1] = pitch
    s.rpy[2] = yaw
    _rpy_to_q(s.q, roll, pitch, yaw)


@njit(cache=True, inline="always")
def _kalman(s, gx, gy, gz, ax, ay, az, mx, my, mz, use_acc, use_mag, p, dt):
    """Roll, pitch (and 9D yaw) each through :func:`kalman_update` with :class:`KalmanP` ``p``."""
    kr, kp, ky = s.kal_roll, s.kal_pitch, s.kal_yaw
    roll = kr.theta
    pitch = kp.theta
    dr, dp, dy = _euler_rates(roll, pitch, gx, gy, gz)
    if use_acc:
        ra = math.atan2(ay, az)
        pa = math.atan2(-ax, math.sqrt(ay * ay + az * az))
        # wrap the roll measurement next to the prediction so the innovation never jumps by 2π
        kalman_update(kr, roll + _wrap(ra - roll), dr, dt, p.Q_acc, p.Q_bias, p.R, p.kalman_form)
        kalman_update(kp, pa, dp, dt, p.Q_acc, p.Q_bias, p.R, p.kalman_form)
        kr.theta = _wrap(kr.theta)
    else:
        # gyro only: θ += Δt (rate − b)
        kr.theta = _wrap(roll + dt * (dr - kr.b))
        kp.theta = pitch + dt * (dp - kp.b)
    yaw = ky.theta
    if use_mag and use_acc:
        ya = _heading(kr.theta, kp.theta, mx, my, mz)
        kalman_update(ky, yaw + _wrap(ya - yaw), dy, dt, p.Q_acc, p.Q_bias, p.R, p.kalman_form)
        ky.theta = _wrap(ky.theta)
    else:
        ky.theta = _wrap(yaw + dt * (dy - ky.b))
    _rpy_to_q(s.q, kr.theta, kp.theta, ky.theta)


@njit(cache=True, inline="always")
def _rot(w, x, y, z, vx, vy, vz):
    """R(q) v for q = (w, x, y, z) (unit)."""
    ww = w * w
    xx = x * x
    yy = y * y
    zz = z * z
    return (
        (ww + xx - yy - zz) * vx + 2.0 * (x * y - w * z) * vy + 2.0 * (x * z + w * y) * vz,
        2.0 * (x * y + w * z) * vx + (ww - xx + yy - zz) * vy + 2.0 * (y * z - w * x) * vz,
        2.0 * (x * z - w * y) * vx + 2.0 * (y * z + w * x) * vy + (ww - xx - yy + zz) * vz,
    )


@njit(cache=True, inline="always")
def _rotate(q, vx, vy, vz):
    """R(q) v for the quaternion view ``q``."""
    return _rot(q[0], q[1], q[2], q[3], vx, vy, vz)


# ---- singularity-free tilt formulation of the complementary and Kalman filters ------------------------------
@njit(cache=True, inline="always")
def _tilt_error(q, ax, ay, az):
    """Rotation vector (world frame, horizontal: (ex, ey, 0)) that turns the estimate so that the measured
    gravity direction â (unit, sensor frame) maps onto the world vertical: g = R(q) â, axis g × e_z, angle
    ∠(g, e_z).  Defined for every orientation (no Euler angles)."""
    gx, gy, gz = _rotate(q, ax, ay, az)
    return _tilt_error_w(gx, gy, gz)


@njit(cache=True, inline="always")
def _tilt_error_w(gx, gy, gz):
    """:func:`_tilt_error` of a world-frame gravity direction g (any norm)."""
    s = math.sqrt(gx * gx + gy * gy)
    if s <= 0.0:
        return 0.0, 0.0
    ang = math.atan2(s, gz)
    return ang * gy / s, -ang * gx / s


@njit(cache=True, inline="always")
def _heading_error(q, mx, my, mz):
    """Angle (rad) of the horizontal magnetic field east of north in the world frame (R(q) m); a rotation of the
    estimate by it about the world vertical points the field north (ENU)."""
    wx, wy, wz = _rotate(q, mx, my, mz)
    if wx * wx + wy * wy <= 0.0:
        return 0.0
    return math.atan2(wx, wy)


@njit(cache=True, inline="always")
def _rotate_world(q, rx, ry, rz):
    """q ← exp(½ r) ⊗ q for a world-frame rotation vector r (normalised)."""
    a = math.sqrt(rx * rx + ry * ry + rz * rz)
    if a <= 0.0:
        return
    h = 0.5 * a
    c = math.cos(h)
    sn = math.sin(h) / a
    e1 = sn * rx
    e2 = sn * ry
    e3 = sn * rz
    p0, p1, p2, p3 = q[0], q[1], q[2], q[3]
    w = c * p0 - e1 * p1 - e2 * p2 - e3 * p3
    x = c * p1 + e1 * p0 + e2 * p3 - e3 * p2
    y = c * p2 - e1 * p3 + e2 * p0 + e3 * p1
    z = c * p3 + e1 * p2 - e2 * p1 + e3 * p0
    n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    q[0] = w * n
    q[1] = x * n
    q[2] = y * n
    q[3] = z * n


@njit(cache=True, inline="always")
def _complementary_q(s, gx, gy, gz, ax, ay, az, mx, my, mz, use_acc, use_mag, p, dt):
    """Complementary filter in quaternion form (the default ``tilt_form='quaternion'``): the gyro integrates q;
    the tilt is pulled a fraction 1 − α of the way to the accelerometer's gravity direction about a horizontal
    world axis (:func:`_tilt_error`), the heading (9D) a fraction 1 − α of the way to the magnetometer's about the
    world vertical.  Per sample and near level this is the thesis' θ = α·θ_gyro + (1 − α)·θ_acc; it holds in every
    orientation (no Euler angles, no pitch ±90° singularity)."""
    _integrate(s.q, gx, gy, gz, dt)
    if use_acc:
        k = 1.0 - p.alpha
        ex, ey = _tilt_error(s.q, ax, ay, az)
        _rotate_world(s.q, k * ex, k * ey, 0.0)
        if use_mag:
            _rotate_world(s.q, 0.0, 0.0, k * _heading_error(s.q, mx, my, mz))


@njit(cache=True, inline="always")
def _kalman_q(s, gx, gy, gz, ax, ay, az, mx, my, mz, use_acc, use_mag, p, dt):
    """Per-axis Kalman filter in quaternion form (the default ``tilt_form='quaternion'``): q integrates the gyro
    minus the estimated sensor-frame bias ``s.b_kf``; about each horizontal world axis (and, 9D, the vertical) the
    thesis' [θ, b] filter (:func:`kalman_update`, same Q_acc / Q_bias / R and process form) runs on the error
    state: θ = the correction still to apply (0 after each step), b = the rate bias about that world axis,
    measured by the accelerometer's (magnetometer's) error angle (:func:`_tilt_error`, :func:`_heading_error`).
    The corrections turn q about world axes and the bias changes go back to the sensor frame: no Euler angles,
    no pitch ±90° singularity."""
    _integrate(s.q, gx - s.b_kf[0], gy - s.b_kf[1], gz - s.b_kf[2], dt)
    if not use_acc:
        return
    ex, ey = _tilt_error(s.q, ax, ay, az)
    ez = 0.0
    kr, kp, ky = s.kal_roll, s.kal_pitch, s.kal_yaw
    kr.theta = 0.0
    kp.theta = 0.0
    kr.b = 0.0
    kp.b = 0.0
    cx = kalman_update(kr, ex, 0.0, dt, p.Q_acc, p.Q_bias, p.R, p.kalman_form)
    cy = kalman_update(kp, ey, 0.0, dt, p.Q_acc, p.Q_bias, p.R, p.kalman_form)
    dbx = kr.b
    dby = kp.b
    dbz = 0.0
    _rotate_world(s.q, cx, cy, 0.0)
    if use_mag:
        ez = _heading_error(s.q, mx, my, mz)
        ky.theta = 0.0
        ky.b = 0.0
        cz = kalman_update(ky, ez, 0.0, dt, p.Q_acc, p.Q_bias, p.R, p.kalman_form)
        dbz = ky.b
        _rotate_world(s.q, 0.0, 0.0, cz)
    # the bias estimates are rates about world axes (a drift of the correction, θ' = θ − Δt·b): the sensor-frame
    # bias (a gyro reading δ too high turns the estimate by R(q)·δ·Δt, so b = R(q)·δ) grows by R(q)ᵀ·db
    bx, by, bz = _rot(s.q[0], -s.q[1], -s.q[2], -s.q[3], dbx, dby, dbz)
    s.b_kf[0] += bx
    s.b_kf[1] += by
    s.b_kf[2] += bz
    kr.theta = 0.0
    kp.theta = 0.0
    kr.b = 0.0
    kp.b = 0.0
    ky.theta = 0.0
    ky.b = 0.0


@njit(cache=True, inline="always")
def butter_coeffs(tau, dt):
    """2nd-order Butterworth low-pass with cut-off √2/(2π τ) (VQF's ``filterCoeffs`` for tauAcc), bilinear
    transform: ``(b0, a1, a2)`` with b = (b0, 2·b0, b0), a = (1, a1, a2)."""
    fc = math.sqrt(2.0) / (2.0 * math.pi * tau)
    c = math.tan(math.pi * fc * dt)
    d = c * c + math.sqrt(2.0) * c + 1.0
    return c * c / d, 2.0 * (c * c - 1.0) / d, (1.0 - math.sqrt(2.0) * c + c * c) / d


@njit(cache=True, inline="always")
def _butter_pass(src, dst, j, b0, a1, a2, start, stop, step):
    """One direct-form-II-transposed pass of :func:`butter_coeffs`' filter over column ``j``, rows ``start``,
    ``start + step`` ... (up to ``stop``), from ``src`` into ``dst`` (may be the same array), started at the steady
    state of its first sample (as :func:`_butter`)."""
    x0 = src[start, j]
    s0 = x0 - b0 * x0
    s1 = b0 * x0 - a2 * x0
    for i in range(start, stop, step):
        v = src[i, j]
        y = b0 * v + s0
        s0 = 2.0 * b0 * v - a1 * y + s1
        s1 = b0 * v - a2 * y
        dst[i, j] = y


@njit(cache=True)
def butter_filtfilt(x, tau, dt, out):
    """Zero-phase low-pass of the columns of ``x`` (N, m) into ``out``: the Butterworth of :func:`butter_coeffs`
    run forwards, then backwards over its own output (each pass started at the steady state of its first
    sample)."""
    b0, a1, a2 = butter_coeffs(tau, dt)
    n = x.shape[0]
    if n == 0:
        return
    for j in range(x.shape[1]):
        _butter_pass(x, out, j, b0, a1, a2, 0, n, 1)
        _butter_pass(out, out, j, b0, a1, a2, n - 1, -1, -1)


@njit(cache=True)
def strapdown(q0, w, dt, out):
    """Gyro-only orientation: ``out[0] = q0``, ``out[k]`` = ``out[k-1]`` integrated with the rate ``w[k]``
    over [k-1, k] (:func:`_integrate`: q ← normalise(q + ½ q ⊗ (0, ω) Δt), the kernels' convention)."""
    q = np.empty(4)
    for j in range(4):
        q[j] = q0[j]
    n = w.shape[0]
    for k in range(n):
        if k > 0:
            _integrate(q, w[k, 0], w[k, 1], w[k, 2], dt)
        for j in range(4):
            out[k, j] = q[j]


@njit(cache=True, inline="always")
def _butter(s, ex, ey, ez, tau, dt):
    """2nd-order Butterworth low-pass (cut-off √2/(2π τ), as VQF's tauAcc) of the strapdown-frame specific
    force, direct form II transposed; coefficients cached for the last Δt in ``s.bw_coef`` = (Δt, b0, a1, a2);
    state ``s.bw[j]`` = (s0, s1) initialised at steady state on the first call (``s.bw_coef[0] = 0`` marks
    "not yet")."""
    c_ = s.bw_coef
    if c_[0] != dt:
        b0, a1, a2 = butter_coeffs(tau, dt)
        if c_[0] == 0.0:
            for j in range(3):
                _bw_start(s.bw, j, s.a_lp[j], b0, a2)
        c_[0] = dt
        c_[1] = b0
        c_[2] = a1
        c_[3] = a2
    b0 = c_[1]
    a1 = c_[2]
    a2 = c_[3]
    for j in range(3):
        s.a_lp[j] = _bw_step(s.bw, j, ex if j == 0 else (ey if j == 1 else ez), b0, a1, a2)
    return s.a_lp[0], s.a_lp[1], s.a_lp[2]


@njit(cache=True, inline="always")
def _bw_start(st, j, x0, b0, a2):
    """Row ``j`` of a direct-form-II-transposed Butterworth state ``st`` (m, 2) at the steady state of ``x0``."""
    st[j, 0] = x0 - b0 * x0
    st[j, 1] = b0 * x0 - a2 * x0


@njit(cache=True, inline="always")
def _bw_step(st, j, x, b0, a1, a2):
    """One direct-form-II-transposed Butterworth step of input ``x`` on row ``j`` of ``st``; returns the output."""
    y = b0 * x + st[j, 0]
    st[j, 0] = 2.0 * b0 * x - a1 * y + st[j, 1]
    st[j, 1] = b0 * x - a2 * y
    return y


@njit(cache=True, inline="always")
def _lowpass_rotation(s, p, averaging, k, dt):
    """``s.r_lp`` ← the strapdown rotation R(q_g) (sensor → I) low-passed as the specific force is: a running mean
    during the start-up average, then the same Butterworth (coefficients ``s.bw_coef``, started at steady state
    on its first call) or first-order low-pass (gain ``k``)."""
    w = s.q_g[0]
    x = s.q_g[1]
    y = s.q_g[2]
    z = s.q_g[3]
    r = (
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
    if not averaging and s.r_bw_init == 0.0 and s.acc_init_n == 0.0:
        for j in range(9):  # no start-up average: start at the current rotation
            s.r_lp[j] = r[j]
    if averaging:
        kn = 1.0 / s.acc_init_n
        for j in range(9):
            s.r_lp[j] += kn * (r[j] - s.r_lp[j])
        s.r_bw_init = 0.0
    elif p.acc_lowpass_order >= 2 and s.bw_coef[0] == dt:
        b0 = s.bw_coef[1]
        a1 = s.bw_coef[2]
        a2 = s.bw_coef[3]
        if s.r_bw_init == 0.0:
            for j in range(9):
                _bw_start(s.r_bw, j, s.r_lp[j], b0, a2)  # steady state at the current value (the start-up average)
            s.r_bw_init = 1.0
        for j in range(9):
            s.r_lp[j] = _bw_step(s.r_bw, j, r[j], b0, a1, a2)
    else:
        s.r_bw_init = 1.0
        for j in range(9):
            s.r_lp[j] += k * (r[j] - s.r_lp[j])


@njit(cache=True)
def _motion_bias_feed(s, p, d0, d1, d2, d3, tilt, dt):
    """In-motion bias estimation from one correction of δ (old value ``d0..d3``, new value ``s.delta``): the
    correction rate ω_δ is what a residual gyro bias b would cause (ω_δ = −R(q_g) b), so b ← b − R(q_g)ᵀ ω_δ Δt/τ_b.
    ``tilt``: the accelerometer's correction (it maps through the low-passed rotation while the estimate is being
    learnt, and advances the gain schedule's time); else the magnetometer's heading correction (9D,
    ``p.mag_motion_bias_uncal``), through the current strapdown rotation."""
    # r = δ_old* ⊗ δ_new: the correction rotation of δ in frame I; ω_δ ≈ 2 r_vec / Δt
    e0, e1, e2, e3 = s.delta[0], s.delta[1], s.delta[2], s.delta[3]
    r1 = d0 * e1 - d1 * e0 - d2 * e3 + d3 * e2
    r2 = d0 * e2 + d1 * e3 - d2 * e0 - d3 * e1
    r3 = d0 * e3 - d1 * e2 + d2 * e1 - d3 * e0
    # residual bias in the sensor frame b = −R(q_g)ᵀ ω_δ; integrate with gain 1/τ
    if tilt and p.motion_bias_lp_rotation != 0 and s.mb_t < p.motion_bias_tau:
        # while the estimate is still being learnt (its gain schedule; a bias from a rest ends it):
        # through the rotation the low-passed specific force saw, b = −R_lpᵀ ω_δ
        rl = s.r_lp
        bx = rl[0] * r1 + rl[3] * r2 + rl[6] * r3
        by = rl[1] * r1 + rl[4] * r2 + rl[7] * r3
        bz = rl[2] * r1 + rl[5] * r2 + rl[8] * r3
    else:
        bx, by, bz = _rot(s.q_g[0], -s.q_g[1], -s.q_g[2], -s.q_g[3], r1, r2, r3)
    # gain schedule: the time constant starts at motion_bias_tau_init and grows with the estimation
    # time up to motion_bias_tau (a running mean at first: a large bias is found in seconds, a good
    # one is then kept steady)
    tau_b = p.motion_bias_tau
    if p.motion_bias_tau_init > 0.0:
        tau_b = min(tau_b, p.motion_bias_tau_init + s.mb_t)
        if tilt:
            s.mb_t += dt
    c = -2.0 / tau_b
    bmax = p.motion_bias_max_rad
    for j in range(3):
        bj = bx if j == 0 else (by if j == 1 else bz)
        v = s.b_motion[j] + c * bj
        if bmax > 0.0:
            v = min(max(v, -bmax), bmax)
        s.b_motion[j] = v


@njit(cache=True)
def _strapdown_sample(q_g, keep_held, ok, prev, held_e, rx, ry, rz, vx, vy, vz):
    """The strapdown-frame value (frame I) of one accelerometer or magnetometer sample, and the new value of its
    "a sample is stored" flag.  ``rx, ry, rz``: the sample as it came, compared with the stored ``prev``; ``vx, vy,
    vz``: the vector to rotate by ``q_g`` (the same sample, or its hard-iron corrected field).  With
    ``keep_held``, a repeat of the stored sample (a sensor read faster than it updates) was measured at the
    attitude it arrived at: it keeps the strapdown-frame value it had then (``held_e``); rotating it with the
    current ``q_g`` would tilt it by the rotation since then.  A new sample is rotated and stored."""
    if keep_held and ok > 0.5 and rx == prev[0] and ry == prev[1] and rz == prev[2]:
        return held_e[0], held_e[1], held_e[2], ok
    ex, ey, ez = _rotate(q_g, vx, vy, vz)
    prev[0] = rx
    prev[1] = ry
    prev[2] = rz
    held_e[0] = ex
    held_e[1] = ey
    held_e[2] = ez
    return ex, ey, ez, 1.0


@njit(cache=True, inline="always")
def _improved(s, n, p, still, algo, gx, gy, gz, ax, ay, az, mx, my, mz, use_acc, use_mag, dt):
    """Improved structure: q = δ ⊗ q_g.  q_g integrates the (NMNI-gated) gyro only; the raw specific force
    is rotated into the strapdown frame I by q_g and low-passed there (time constant ``p.acc_lowpass_tau``, first order or
    Butterworth by ``p.acc_lowpass_order``); δ is corrected by the same Madgwick / Mahony step (zero rate) towards the
    low-passed direction.  In-motion bias estimation (``p.motion_bias_tau``): the correction rate of δ, ω_δ (frame I),
    is what a residual gyro bias b would cause (ω_δ = −R(q_g) b), so b ← b − R(q_g)ᵀ ω_δ Δt/τ is learnt and
    subtracted from the gated rate while moving (NMNI's rest gating keeps its own bias).  9D: the magnetometer corrects heading only (rotation of δ about the world
    vertical at rate kmag·ψ, ψ = heading error of the horizontal field), so magnetic disturbances never
    tilt the estimate."""
    thesis_start = p.nmni_startup == STARTUP_THESIS
    if n.adopt > 0.5 and not thesis_start:
        if p.adopt_reaverage != 0 and p.acc_init_average != 0:
            # the specific force averaged so far was rotated by the strapdown while it drifted with the bias
            # error: the start-up average restarts at the rest (the tilt only; the magnetometer's start-up is
            # not repeated)
            s.acc_init_t = 0.0
            s.acc_init_n = 0.0
            s.reavg = 1.0
    if (n.adopt > 0.5 and not thesis_start) or (thesis_start and n.count < p.n_bias + p.window):
        # a start-up bias was just adopted at rest (it contains whatever the in-motion estimate had learnt), or the
        # thesis start-up is (re)calibrating: no in-motion correction on top of it
        s.b_motion[0] = 0.0
        s.b_motion[1] = 0.0
        s.b_motion[2] = 0.0
        s.mb_t = p.motion_bias_tau  # a bias from a rest: the in-motion estimate only follows slow changes of it
    # the filter's own bias estimate, for the first-rest start-up's test of the next window (NM_PRIOR)
    bmx = 0.95 * p.motion_bias_max_rad
    n.prior_ok = (
        1.0
        if p.motion_bias_tau > 0.0
        and s.mb_t >= PRIOR_MIN_TIME
        and (
            p.motion_bias_max_rad <= 0.0
            or (abs(s.b_motion[0]) < bmx and abs(s.b_motion[1]) < bmx and abs(s.b_motion[2]) < bmx)
        )
        else 0.0
    )
    for j in range(3):
        n.prior[j] = n.bias[j] + s.b_motion[j]
    uncal = p.nmni != 0 and n.calibrated < 0.5  # NMNI has no bias from a rest yet (a start in motion)
    tau = p.acc_lowpass_tau
    if 0.0 < p.acc_lowpass_tau_uncal < tau and uncal:
        # no bias from a rest yet (a start in motion): the strapdown frame drifts with the unknown bias, the
        # specific force is trusted more until the first rest
        tau = p.acc_lowpass_tau_uncal
    if tau != s.acc_tau:
        if s.acc_tau > 0.0:
            # the time constant changed: both low-passes restart at the steady state of their current value
            s.bw_coef[0] = 0.0
            s.r_bw_init = 0.0
        s.acc_tau = tau
    k = dt / (tau + dt)
    kmag = p.mag_k
    if not still and p.motion_bias_tau > 0.0:
        # moving: remove the in-motion bias estimate too (at rest NMNI already outputs zero rate)
        gx -= s.b_motion[0]
        gy -= s.b_motion[1]
        gz -= s.b_motion[2]
    _integrate(s.q_g, gx, gy, gz, dt)
    if use_acc:
        ex, ey, ez, s.a_held_ok = _strapdown_sample(
            s.q_g, p.acc_held_strapdown != 0, s.a_held_ok, s.a_raw_prev, s.a_held_e, ax, ay, az, ax, ay, az
        )
        averaging = p.acc_init_average != 0 and s.acc_init_t < tau
        if not averaging:
            s.reavg = 0.0
        mag_start = averaging and s.reavg < 0.5  # the start-up average, not one restarted at a rest
        if averaging:
            # start-up (VQF's filter initialisation): the first τ seconds of the strapdown-frame specific force are
            # averaged (running mean) and the tilt is aligned with that average fully at every sample, so a start
            # in motion converges within τ instead of at the correction gain; then the low-pass continues from
            # the average (Butterworth at steady state there)
            s.acc_init_n += 1.0
            s.acc_init_t += dt
            kn = 1.0 / s.acc_init_n
            lx = s.a_lp[0] + kn * (ex - s.a_lp[0])
            ly = s.a_lp[1] + kn * (ey - s.a_lp[1])
            lz = s.a_lp[2] + kn * (ez - s.a_lp[2])
            s.bw_coef[0] = 0.0
        elif p.acc_lowpass_order >= 2:
            lx, ly, lz = _butter(s, ex, ey, ez, tau, dt)
        else:
            lx = s.a_lp[0] + k * (ex - s.a_lp[0])
            ly = s.a_lp[1] + k * (ey - s.a_lp[1])
            lz = s.a_lp[2] + k * (ez - s.a_lp[2])
        s.a_lp[0] = lx
        s.a_lp[1] = ly
        s.a_lp[2] = lz
        if p.motion_bias_lp_rotation != 0 and 0.0 < p.motion_bias_tau and s.mb_t < p.motion_bias_tau:
            # only while the in-motion estimate is being learnt (the only time it reads s.r_lp; mb_t never falls)
            _lowpass_rotation(s, p, averaging, k, dt)
        nl = lx * lx + ly * ly + lz * lz
        if averaging and nl > 0.0:
            wx, wy, wz = _rotate(s.delta, lx, ly, lz)
            tx, ty = _tilt_error_w(wx, wy, wz)
            _rotate_world(s.delta, tx, ty, 0.0)
        elif nl > 0.0:
            nl = 1.0 / math.sqrt(nl)
            d0, d1, d2, d3 = s.delta[0], s.delta[1], s.delta[2], s.delta[3]
            exact = False
            if algo == A_MADGWICK and p.madgwick_step_limit != 0:
                # Madgwick's normalised gradient step turns δ by 2·atan(β·Δt) whatever the tilt error: when that
                # is longer than the error, the tilt is aligned exactly instead (no overshoot, no chatter at rest)
                wx, wy, wz = _rotate(s.delta, lx * nl, ly * nl, lz * nl)
                tx, ty = _tilt_error_w(wx, wy, wz)
                if tx * tx + ty * ty <= (2.0 * math.atan(p.beta * dt)) ** 2:
                    _rotate_world(s.delta, tx, ty, 0.0)
                    exact = True
            if exact:
                pass  # aligned above
            elif algo == A_MADGWICK:
                _madgwick(
                    s.delta,
                    0.0,
                    0.0,
                    0.0,
                    lx * nl,
                    ly * nl,
                    lz * nl,
                    0.0,
                    0.0,
                    0.0,
                    True,
                    False,
                    p,
                    dt,
                )
            else:
                _mahony(
                    s.delta,
                    s.e_int,
                    0.0,
                    0.0,
                    0.0,
                    lx * nl,
                    ly * nl,
                    lz * nl,
                    0.0,
                    0.0,
                    0.0,
                    True,
                    False,
                    p,
                    dt,
                )
            if (
                p.motion_bias_tau > 0.0
                and not still
                and dt > 0.0
                and (not thesis_start or n.count >= p.n_bias + p.window)
            ):
                _motion_bias_feed(s, p, d0, d1, d2, d3, True, dt)
        if use_mag and kmag > 0.0:
            gn = math.sqrt(gx * gx + gy * gy + gz * gz)
            rmx, rmy, rmz = mx, my, mz  # the sample as it came (before a hard-iron correction)
            flag = HIK.USE_RAW
            # while the tilt is still being aligned (the start-up average of the specific force) the world-frame
            # field is not yet trustworthy: no reference is formed, nothing is rejected, the heading follows the
            # raw field (a start in motion would otherwise take a wrongly tilted field as its reference and reject
            # the true one afterwards)
            md = s.md
            hi_wait = p.mag_dist_rejection != 0 and p.mag_new_first_time > 0.0 and s.hi.ref_count >= 0.0
            if hi_wait and md.confirmed > 0.5:
                # the tracker's reference is the detector's, once confirmed (hardiron.set_reference)
                HIK.set_reference(s.hi, md.ref_norm, -math.sin(md.ref_dip))
                hi_wait = False
            if p.mag_hard_iron != 0 and not mag_start and not hi_wait:
                # hard-iron tracking on the raw field, with the world vertical in the sensor frame from the tilt
                # (v = R(q_g)ᵀ R(δ)ᵀ z, after this sample's tilt correction; the magnetometer never tilts δ)
                vx, vy, vz = _rot(s.delta[0], -s.delta[1], -s.delta[2], -s.delta[3], 0.0, 0.0, 1.0)
                vx, vy, vz = _rot(s.q_g[0], -s.q_g[1], -s.q_g[2], -s.q_g[3], vx, vy, vz)
                mn = s.m_norm
                flag, cx, cy, cz = HIK.hard_iron_step(s.hi, p, mx * mn, my * mn, mz * mn, vx, vy, vz, dt)
                if flag == HIK.USE_CORRECTED:
                    cn = math.sqrt(cx * cx + cy * cy + cz * cz)
                    if cn > 0.0:
                        s.m_norm = cn
                        mx = cx / cn
                        my = cy / cn
                        mz = cz / cn
                    else:
                        flag = HIK.REJECT
            # field in the world frame through the full estimate: m_E = R(δ) R(q_g) m
            # (a held sample is recognised on the raw field, before the hard-iron correction)
            ix, iy, iz, s.m_held_ok = _strapdown_sample(
                s.q_g, p.acc_held_strapdown != 0, s.m_held_ok, s.m_raw_prev, s.m_held_e, rmx, rmy, rmz, mx, my, mz
            )
            wx, wy, wz = _rotate(s.delta, ix, iy, iz)
            # magnetic-disturbance detection on the world-frame field (norm, dip): the gain to use now
            km = (
                kmag
                if mag_start
                else MDK.mag_gate(s.md, p, gn, s.m_norm, -math.asin(min(max(wz, -1.0), 1.0)), kmag, dt)
            )
            if flag == HIK.REJECT:
                km = 0.0
            elif flag == HIK.REJECT_TIMEOUT:
                km = km / p.mag_rejection_factor
            kc = p.mag_k_clean
            if kc > 0.0:
                # a field that has stayed clean for mag_clean_time (no disturbance, no hard-iron activity, the
                # detector's low-passed norm and dip within mag_clean_band of its bands) is followed at the faster
                # clean-field gain; anything else restarts the hold (the detector's provisional first reference,
                # magdist, decides nothing)
                bf = p.mag_clean_band
                if flag != HIK.USE_RAW or (
                    md.confirmed > 0.5
                    and (
                        md.dist > 0.5
                        or abs(md.lp_norm - md.ref_norm) > bf * p.mag_norm_th * md.ref_norm
                        or abs(md.lp_dip - md.ref_dip) > bf * p.mag_dip_th_rad
                    )
                ):
                    s.mag_hold = p.mag_clean_time
                elif s.mag_hold > 0.0:
                    s.mag_hold = max(s.mag_hold - dt, 0.0)
                elif km == kmag and kc > kmag:
                    km = kc  # (the clean-field time constant only ever shortens mag_tau)
            ku = p.mag_k_uncal
            if ku > km and km >= kmag and uncal:
                # no bias from a rest yet (a start in motion): the heading drifts with the unknown bias, the
                # field is followed faster until the first rest (never while the field is held off as disturbed)
                km = ku
            if wx * wx + wy * wy > 0.0 and km > 0.0:
                psi = math.atan2(wx, wy)  # angle of the horizontal field east of north
                kk = min(km * dt, 1.0)
                ki = s.mag_init_k
                averaged = False
                if ki > 0.0 and p.mag_init_average != 0:
                    # the first headings are averaged (gain 1, 1/2, 1/3 ... until it falls below the regular
                    # gain), not taken from one noisy sample and then converged at 1/mag_tau (VQF's kMagInit)
                    if ki > kk:
                        kk = ki
                        s.mag_init_k = ki / (ki + 1.0)
                        averaged = True
                    else:
                        s.mag_init_k = 0.0
                a = 0.5 * kk * psi
                c = math.cos(a)
                sz = math.sin(a)
                d0, d1, d2, d3 = s.delta[0], s.delta[1], s.delta[2], s.delta[3]
                s.delta[0] = c * d0 - sz * d3
                s.delta[1] = c * d1 - sz * d2
                s.delta[2] = c * d2 + sz * d1
                s.delta[3] = c * d3 + sz * d0
                if (
                    p.mag_motion_bias_uncal != 0
                    and uncal
                    and not averaging
                    and not averaged
                    and km >= kmag
                    and flag != HIK.REJECT_TIMEOUT
                    and (p.mag_dist_rejection == 0 or (md.confirmed > 0.5 and md.dist < 0.5))
                    and p.motion_bias_tau > 0.0
                    and not still
                    and dt > 0.0
                    and not thesis_start  # (the thesis' start-up is calibrated when its windows are full)
                ):
                    # no bias from a rest yet: the heading correction's rate is what a residual bias about the
                    # world vertical causes; it feeds the in-motion estimate as the tilt correction's does (the
                    # bias component that the accelerometer cannot see while that axis stays vertical) - only
                    # from a field the detector has confirmed and finds undisturbed, at the regular gain (a
                    # magnet on the sensor at power-up would otherwise be learnt as a bias)
                    _motion_bias_feed(s, p, d0, d1, d2, d3, False, dt)
    # q = δ ⊗ q_g
    q = s.q
    a0, a1, a2, a3 = s.delta[0], s.delta[1], s.delta[2], s.delta[3]
    b0, b1, b2, b3 = s.q_g[0], s.q_g[1], s.q_g[2], s.q_g[3]
    q[0] = a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3
    q[1] = a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2
    q[2] = a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1
    q[3] = a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0
    lead = p.output_lead
    if lead != 0.0:
        # output lead (s): the orientation lead ahead along the current (gated, bias-corrected) body rate
        # q ⊗ exp(½ θ n) with θ = |ω|·lead; s.q is output only (the state is q_g and δ)
        wn = math.sqrt(gx * gx + gy * gy + gz * gz)
        if wn > 0.0:
            h = 0.5 * wn * lead
            c = math.cos(h)
            sn = math.sin(h) / wn
            p0, p1, p2, p3 = q[0], q[1], q[2], q[3]
            e1 = sn * gx
            e2 = sn * gy
            e3 = sn * gz
            q[0] = p0 * c - p1 * e1 - p2 * e2 - p3 * e3
            q[1] = p0 * e1 + p1 * c + p2 * e3 - p3 * e2
            q[2] = p0 * e2 - p1 * e3 + p2 * c + p3 * e1
            q[3] = p0 * e3 + p1 * e2 - p2 * e1 + p3 * c


@njit(cache=True, inline="always")
def step(st, nm, buf, fp, algo, gx, gy, gz, ax, ay, az, mx, my, mz, use_mag, dt):
    """Process one sample (raw gyro rad/s, acc any unit, mag any unit) on the flat state ``st`` / ``nm`` in
    place; returns a status code (:func:`step_named` on their records).

    SKIPPED: gyro or acc non-finite, or dt invalid (state untouched); GYRO_ONLY: acc has zero norm.
    Magnetometer samples that are non-finite or zero fall back to the 6D update.
    """
    return step_named(
        filter_state(st), nmni_state(nm), buf, filter_params(fp), algo, gx, gy, gz, ax, ay, az, mx, my, mz, use_mag, dt
    )


@njit(cache=True, inline="always")
def step_named(s, n, buf, p, algo, gx, gy, gz, ax, ay, az, mx, my, mz, use_mag, dt):
    """:func:`step` on the state records ``s`` (:data:`FILTER_STATE`) and ``n`` (:data:`NMNI_STATE`) with the
    parameter record ``p`` (:data:`FILTER_PARAMS`)."""
    if (
        not (
            math.isfinite(gx)
            and math.isfinite(gy)
            and math.isfinite(gz)
            and math.isfinite(ax)
            and math.isfinite(ay)
            and math.isfinite(az)
        )
        or not (dt >= 0.0)
        or not math.isfinite(dt)
    ):
        return SKIPPED
    na2 = ax * ax + ay * ay + az * az
    use_acc = na2 > 0.0
    na = 1.0 / math.sqrt(na2) if use_acc else 0.0
    if use_mag:
        if not (math.isfinite(mx) and math.isfinite(my) and math.isfinite(mz)):
            use_mag = False
        else:
            nmag = math.sqrt(mx * mx + my * my + mz * mz)
            if nmag > 0.0:
                s.m_norm = nmag
                mx /= nmag
                my /= nmag
                mz /= nmag
            else:
                use_mag = False
    if s.init < 0.5 and not use_acc:
        return SKIPPED
    # the magnetometer direction low-passed (CAL_MAG_TAU) for the first-rest start-up's rest test (zeros without)
    if use_mag:
        km = dt / (CAL_MAG_TAU + dt) if n.m_cur[0] != 0.0 or n.m_cur[1] != 0.0 or n.m_cur[2] != 0.0 else 1.0
        n.m_cur[0] += km * (mx - n.m_cur[0])
        n.m_cur[1] += km * (my - n.m_cur[1])
        n.m_cur[2] += km * (mz - n.m_cur[2])
    else:
        n.m_cur[0] = 0.0
        n.m_cur[1] = 0.0
        n.m_cur[2] = 0.0
    held = n.has_prev > 0.5 and gx == n.prev[0] and gy == n.prev[1] and gz == n.prev[2]
    if held:
        n.held += 1.0
    n.prev[0] = gx
    n.prev[1] = gy
    n.prev[2] = gz
    n.has_prev = 1.0
    if s.init < 0.5:
        ax *= na
        ay *= na
        az *= na
        _init(s, ax, ay, az, mx, my, mz, use_mag, math.sqrt(na2))
        if p.nmni != 0:
            nmni_step(n, buf, p, gx, gy, gz, dt, held, ax, ay, az, True)
        return OK
    still = False
    if p.nmni != 0:
        still = nmni_step(n, buf, p, gx, gy, gz, dt, held, ax * na, ay * na, az * na, use_acc)
        gx = n.g[0]
        gy = n.g[1]
        gz = n.g[2]
    if use_acc:
        ax *= na
        ay *= na
        az *= na
    use_mag = use_mag and use_acc
    if p.improved != 0:
        if p.acc_lowpass_tau > 0.0 and algo <= A_MAHONY:
            # the low-pass averages the raw specific force (linear accelerations average out), not directions
            _improved(
                s,
                n,
                p,
                still,
                algo,
                gx,
                gy,
                gz,
                ax * na2 * na,
                ay * na2 * na,
                az * na2 * na,
                mx,
                my,
                mz,
                use_acc,
                use_mag,
                dt,
            )
            return OK if use_acc else GYRO_ONLY
    if algo == A_MADGWICK:
        _madgwick(s.q, gx, gy, gz, ax, ay, az, mx, my, mz, use_acc, use_mag, p, dt)
    elif algo == A_MAHONY:
        _mahony(s.q, s.e_int, gx, gy, gz, ax, ay, az, mx, my, mz, use_acc, use_mag, p, dt)
    elif algo == A_COMPLEMENTARY:
        if p.tilt_form == TILT_EULER:
            _complementary(s, gx, gy, gz, ax, ay, az, mx, my, mz, use_acc, use_mag, p, dt)
        else:
            _complementary_q(s, gx, gy, gz, ax, ay, az, mx, my, mz, use_acc, use_mag, p, dt)
    else:
        if p.tilt_form == TILT_EULER:
            _kalman(s, gx, gy, gz, ax, ay, az, mx, my, mz, use_acc, use_mag, p, dt)
        else:
            _kalman_q(s, gx, gy, gz, ax, ay, az, mx, my, mz, use_acc, use_mag, p, dt)
    if use_acc:
        return OK
    return GYRO_ONLY


@njit(cache=True)
def run_batch(st, nm, buf, fp, algo, gyr, acc, mag, use_mag, dt, out, status):
    """Loop :func:`step` over arrays; ``dt`` has length 1 (constant) or N. Rows before the first valid
    sample are NaN; a skipped row repeats the previous output.  The records of ``st`` / ``nm`` are
    built once here and the loop runs :func:`step_named` on them."""
    s = filter_state(st)
    nv = nmni_state(nm)
    pr = filter_params(fp)
    q = s.q
    n = gyr.shape[0]
    const_dt = dt.shape[0] == 1
    for i in range(n):
        d = dt[0] if const_dt else dt[i]
        if use_mag:
            code = step_named(
                s,
                nv,
                buf,
                pr,
                algo,
                gyr[i, 0],
                gyr[i, 1],
                gyr[i, 2],
                acc[i, 0],
                acc[i, 1],
                acc[i, 2],
                mag[i, 0],
                mag[i, 1],
                mag[i, 2],
                True,
                d,
            )
        else:
            code = step_named(
                s,
                nv,
                buf,
                pr,
                algo,
                gyr[i, 0],
                gyr[i, 1],
                gyr[i, 2],
                acc[i, 0],
                acc[i, 1],
                acc[i, 2],
                0.0,
                0.0,
                0.0,
                False,
                d,
            )
        status[i] = code
        if s.init > 0.5:
            out[i, 0] = q[0]
            out[i, 1] = q[1]
            out[i, 2] = q[2]
            out[i, 3] = q[3]
        else:
            out[i, 0] = np.nan
            out[i, 1] = np.nan
            out[i, 2] = np.nan
            out[i, 3] = np.nan


@njit(cache=True)
def rotate_frame(fq, out):
    """out[i] = fq ⊗ out[i] in place (world-frame change)."""
    a0, a1, a2, a3 = fq[0], fq[1], fq[2], fq[3]
    for i in range(out.shape[0]):
        b0, b1, b2, b3 = out[i, 0], out[i, 1], out[i, 2], out[i, 3]
        out[i, 0] = a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3
        out[i, 1] = a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2
        out[i, 2] = a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1
        out[i, 3] = a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0


# numba keys this module's cache on this file only: recompile when the compiled helpers it uses change
purge_if_changed(run_batch, [HIK.__file__, MDK.__file__, PARAMS_MODULE.__file__, SLOT_RECORDS_MODULE.__file__])
