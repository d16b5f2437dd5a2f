"""Magnetic-disturbance detection and rejection for the improved variant's heading-only magnetometer
correction (numba, no ROS).  Called by ``kernels._improved`` once per 9D sample.

The decision follows VQF's (Laidig & Seel, "VQF: Highly accurate IMU orientation estimation with bias
estimation and magnetic disturbance rejection", Information Fusion 91:187-204, 2023; reference code
``dlaidig/vqf`` ``vqf/cpp/vqf.cpp`` ``VQF::updateMag``, defaults ``magNormTh = 0.1``, ``magDipTh = 10°``,
``magMinUndisturbedTime = 0.5 s``, ``magNewTime = 20 s``, ``magMaxRejectionTime = 60 s``,
``magRejectionFactor = 2``, ``magRefTau = 20 s``):

* the field is *undisturbed* while its norm is within ``norm_th·|ref|`` of the reference norm and its dip angle
  (``-asin(m_z/|m|)`` in the world frame) within ``dip_th`` of the reference dip, for at least
  ``min_undisturbed`` s; the reference follows the undisturbed field with time constant ``ref_tau``;
* a *new* field (a candidate that stayed consistent for ``new_time`` s of motion) replaces the reference
  (e.g. a permanently changed environment); VQF's first reference is the first candidate consistent for
  ``magNewFirstTime`` of motion;
* while disturbed the heading correction is off for up to ``max_reject`` s (then it runs at 1/``factor`` of its
  gain), the rejection budget recharges at ``factor``× real time while undisturbed.

Differences from VQF (kept only where BROAD cross-validation showed they help, see README):

* the first reference is the first sample's field after the tilt alignment (VQF has none until a candidate has
  been consistent for ``magNewFirstTime`` of motion), the filter's initial heading being taken from that same
  sample.  It is provisional (``confirmed`` 0) until the field has stayed within :data:`FIRST_BAND` (half) of the
  bands around it for ``new_first_time`` s (switched on at rest, below ``new_min_gyr`` and before any motion:
  ``rest_first_time`` s, so a magnet that appears seconds later is a disturbance; a pause after a start in
  motion confirms nothing), or until a candidate has been consistent to half the bands for ``new_first_time`` s
  of motion, which then replaces it (as VQF's first reference).  While unconfirmed, reference and candidate are
  running means of their field (VQF's ``ref_tau`` low-pass would keep much of a candidate's first, transitional
  sample), and the detector decides nothing: the field is used at the regular gain (VQF uses 1/``factor`` of it,
  its rejection budget starting spent; on BROAD cut to start in motion the regular gain was the better of the
  two).  Otherwise a recording that starts in motion, or in a disturbed field, keeps a wrong first reference and
  rejects the true field;
* ``recover_tau``: when a disturbance ends, the heading correction runs with the shorter time constant
  ``recover_tau`` for ``recover_time`` s, so the gyro drift accumulated during the rejection is removed
  quickly (0 = off, VQF's behaviour);
* the current norm/dip are low-passed by a first-order filter (``current_tau``; VQF: 2nd-order Butterworth).

State block (``st[o:o+MD_SIZE]``, the ``MD_*`` offsets): read as a record by :func:`mag_state`
(:data:`MAG_STATE`, e.g. ``md.ref_norm``).  Parameters: the kernels' record ``kernels.FILTER_PARAMS``
under ImprovedParams' names (``mp.mag_norm_th``, ``mp.mag_dip_th_rad`` ...).
"""

from __future__ import annotations

import math

from numba import njit

from imu_driver.common.slot_records import record_view, slot_record

# state offsets
MD_REF_NORM = 0
MD_REF_DIP = 1
MD_UNDIST_T = 2
MD_REJECT_T = 3
MD_CAND_NORM = 4
MD_CAND_DIP = 5
MD_CAND_T = 6
MD_DIST = 7  # 1 = disturbance detected
MD_RECOVER_T = 8  # remaining fast-recovery time (s)
MD_COUNT = 9  # number of disturbed samples (for diagnostics)
MD_LP_NORM = 10  # low-passed norm / dip of the current field
MD_LP_DIP = 11
MD_CONFIRMED = 12  # 1 once the reference is confirmed (mag_new_first_time)
MD_REF_AGE = 13  # time averaged into the provisional reference (s)
MD_CAND_AGE = 14  # time averaged into the candidate (s)
MD_MOVED = 15  # 1 once the sensor moved (≥ mag_new_min_gyr) before the reference was confirmed
MD_FIRST_T = 16  # time the field has stayed within FIRST_BAND of the bands of the provisional reference (s)
MD_SIZE = 17

#: the first reference is confirmed, and a first candidate accepted, on this fraction of the disturbance bands (a
#: magnet on the sensor that changes the field by less than the bands, e.g. BROAD's 4 cm trial, would otherwise
#: confirm its own field in 5 s of motion)
FIRST_BAND = 0.5


#: The state block as a record (:func:`mag_state`): every field a scalar (``md.ref_norm``, ``md.dist``, ...).
MAG_STATE = slot_record(
    [
        ("ref_norm", MD_REF_NORM, ()),  # reference field norm
        ("ref_dip", MD_REF_DIP, ()),  # reference dip angle (rad)
        ("undist_t", MD_UNDIST_T, ()),  # time the field has been consistent with the reference (s)
        ("reject_t", MD_REJECT_T, ()),  # rejection time used up (s)
        ("cand_norm", MD_CAND_NORM, ()),  # new-field candidate norm
        ("cand_dip", MD_CAND_DIP, ()),  # new-field candidate dip (rad)
        ("cand_t", MD_CAND_T, ()),  # time (of motion) the candidate has been consistent (s)
        ("dist", MD_DIST, ()),  # 1 = disturbance detected
        ("recover_t", MD_RECOVER_T, ()),  # remaining fast-recovery time (s)
        ("count", MD_COUNT, ()),  # number of disturbed samples (diagnostics)
        ("lp_norm", MD_LP_NORM, ()),  # low-passed norm of the current field
        ("lp_dip", MD_LP_DIP, ()),  # low-passed dip of the current field (rad)
        ("confirmed", MD_CONFIRMED, ()),  # 1 once the reference is confirmed
        ("ref_age", MD_REF_AGE, ()),  # time averaged into the provisional reference (s)
        ("cand_age", MD_CAND_AGE, ()),  # time averaged into the candidate (s)
        ("moved", MD_MOVED, ()),  # 1 once the sensor moved before the reference was confirmed
        ("first_t", MD_FIRST_T, ()),  # time within FIRST_BAND of the provisional reference's bands (s)
    ],
    MD_SIZE,
)


@njit(cache=True, inline="always")
def mag_state(b):
    """The state block ``b`` (length MD_SIZE) as a :data:`MAG_STATE` record (a view: writes go to ``b``)."""
    return b.view(MAG_STATE)[0]


def mag_views(b):
    """Python side: the state block as a ``numpy.record`` with the same field names, sharing its memory."""
    return record_view(b, MAG_STATE)


@njit(cache=True, inline="always")
def _mean_gain(age, kref, dt):
    """Gain of a running mean over ``age`` s of samples ``dt`` apart, never below the low-pass gain ``kref`` it
    turns into."""
    return max(kref, dt / age) if age > 0.0 else kref


@njit(cache=True, inline="always")
def mag_gate(md, mp, gyr_norm, norm, dip, kmag, dt):
    """Update the detector state ``md`` (:data:`MAG_STATE` record) with one world-frame field sample (``norm`` in
    the sensor's unit, ``dip`` rad) under the parameters ``mp`` (the ``kernels.FILTER_PARAMS`` record); return the
    heading-correction gain (1/s) to use for this sample (``kmag`` when undisturbed)."""
    if not (mp.mag_dist_rejection != 0):
        return kmag
    if not (norm > 0.0) or not math.isfinite(norm):
        return kmag
    nth = mp.mag_norm_th
    dth = mp.mag_dip_th_rad
    kref = dt / (mp.mag_ref_tau + dt) if mp.mag_ref_tau > 0.0 else 1.0
    ct = mp.mag_current_tau
    if md.lp_norm == 0.0 or ct <= 0.0:
        md.lp_norm = norm
        md.lp_dip = dip
    else:
        kc = dt / (ct + dt)
        md.lp_norm += kc * (norm - md.lp_norm)
        md.lp_dip += kc * (dip - md.lp_dip)
    norm = md.lp_norm
    dip = md.lp_dip
    moving = gyr_norm >= mp.mag_new_min_gyr_rad
    first = mp.mag_new_first_time
    if md.ref_norm == 0.0:
        # first sample: it is the reference (and the filter's initial heading came from it), provisional until
        # confirmed (a start in motion or in a disturbed field gives a wrong one)
        md.ref_norm = norm
        md.ref_dip = dip
        md.cand_norm = norm
        md.cand_dip = dip
        md.undist_t = mp.mag_min_undisturbed_time
        md.dist = 0.0
        md.confirmed = 0.0 if first > 0.0 else 1.0
        md.ref_age = dt
        md.cand_age = dt
        md.moved = 0.0
        md.first_t = 0.0
        return kmag
    was = md.dist > 0.5
    confirmed = md.confirmed > 0.5
    rn = md.ref_norm
    if abs(norm - rn) < nth * rn and abs(dip - md.ref_dip) < dth:
        md.undist_t += dt
        if md.undist_t >= mp.mag_min_undisturbed_time:
            md.dist = 0.0
            kr = kref
            if not confirmed:
                # a provisional reference is the running mean of the field consistent with it
                md.ref_age += dt
                kr = _mean_gain(md.ref_age, kref, dt)
            md.ref_norm += kr * (norm - rn)
            md.ref_dip += kr * (dip - md.ref_dip)
    else:
        md.undist_t = 0.0
        md.dist = 1.0
    cb = 1.0
    if not confirmed:
        # confirmed once within FIRST_BAND of the bands for new_first_time s (switched on at rest, before any
        # motion: rest_first_time s)
        cb = FIRST_BAND
        if moving:
            md.moved = 1.0
        if abs(norm - rn) < cb * nth * rn and abs(dip - md.ref_dip) < cb * dth:
            md.first_t += dt
        else:
            md.first_t = 0.0
        if md.first_t >= (first if md.moved > 0.5 else mp.mag_rest_first_time):
            md.confirmed = 1.0
    cn = md.cand_norm
    if abs(norm - cn) < cb * nth * cn and abs(dip - md.cand_dip) < cb * dth:
        if moving:
            md.cand_t += dt
        kc = kref
        if not confirmed:
            # the first candidate is the running mean of its field (it may become the first confirmed reference)
            md.cand_age += dt
            kc = _mean_gain(md.cand_age, kref, dt)
        md.cand_norm += kc * (norm - cn)
        md.cand_dip += kc * (dip - md.cand_dip)
        if (md.dist > 0.5 and md.cand_t >= mp.mag_new_time) or (not confirmed and md.cand_t >= first):
            md.ref_norm = md.cand_norm
            md.ref_dip = md.cand_dip
            md.dist = 0.0
            md.undist_t = mp.mag_min_undisturbed_time
            md.confirmed = 1.0
    else:
        md.cand_t = 0.0
        md.cand_norm = norm
        md.cand_dip = dip
        md.cand_age = dt
    k = kmag
    fac = mp.mag_rejection_factor
    if md.dist > 0.5:
        md.count += 1.0
        if md.confirmed < 0.5:
            # a provisional reference decides nothing: the field is used as it is (regular gain)
            pass
        elif md.reject_t <= mp.mag_max_rejection_time:
            md.reject_t += dt
            k = 0.0
        else:
            k = kmag / fac
    else:
        md.reject_t = max(md.reject_t - fac * dt, 0.0)
        if was:
            md.recover_t = mp.mag_recover_time
        if md.recover_t > 0.0 and mp.mag_recover_tau > 0.0:
            md.recover_t -= dt
            kr = 1.0 / mp.mag_recover_tau
            if kr > k:
                k = kr
    return k
