"""The kernels read the filter / NMNI / Kalman / magnetic-disturbance state through named records
(structured dtypes over the flat ``st`` / ``nm`` arrays).  Pinned here:

* the record fields sit exactly on the documented slots and are views (writes through a record change the flat
  array, in compiled code and on the Python side);
* the Kalman axis (``kf.theta``, ``kf.b``, ``kf.P``) against an independent matrix-form transcription of
  II.4-II.15 (both process models);
* Madgwick 6D / 9D batch steps against ``ahrs.filters.Madgwick`` step by step (the published reference);
* every algorithm (6D / 9D, NMNI on / off, thesis / improved, magnetic-disturbance rejection on) through
  ``run_batch`` (records made once) equals the per-sample ``step`` path (records made per call) to 1e-12, with
  the same final state.
All references are computed in this run; nothing is read from disk.
"""

import math

import numpy as np
import pytest
from numba import njit

from imu_driver.common.quaternion import quat_conj, quat_mul
from nmni_fusion import kernels as K
from nmni_fusion import magdist as MDK
from nmni_fusion.core import OrientationFilter, make_config

RATE = 100.0

# (field, first slot, number of slots): the layout as documented next to the S_* / NM_* / MD_* constants
FILTER_FIELDS = [
    ("q", 0, 4),
    ("e_int", 4, 3),
    ("kal_roll", 7, 6),
    ("kal_pitch", 13, 6),
    ("kal_yaw", 19, 6),
    ("rpy", 25, 3),
    ("init", 28, 1),
    ("a_lp", 29, 3),
    ("q_g", 32, 4),
    ("delta", 36, 4),
    ("b_motion", 40, 3),
    ("mag_init_k", 43, 1),
    ("bw", 44, 6),
    ("bw_coef", 50, 4),
    ("mag_hold", 54, 1),
    ("m_norm", 56, 1),
    ("md", 57, 17),
    ("hi", 75, 30),
    ("b_kf", 105, 3),
    ("acc_init_t", 108, 1),
    ("acc_init_n", 109, 1),
    ("mb_t", 110, 1),
    ("r_lp", 111, 9),
    ("r_bw", 120, 18),
    ("r_bw_init", 138, 1),
    ("a_raw_prev", 139, 3),
    ("a_held_e", 142, 3),
    ("a_held_ok", 145, 1),
    ("acc_tau", 146, 1),
    ("m_raw_prev", 147, 3),
    ("m_held_e", 150, 3),
    ("m_held_ok", 153, 1),
    ("reavg", 154, 1),
]
NMNI_FIELDS = [
    ("count", 0, 1),
    ("bias", 1, 3),
    ("th", 4, 3),
    ("stationary", 7, 3),
    ("g", 10, 3),
    ("renov", 13, 1),
    ("cal_restarts", 14, 1),
    ("cal_outliers", 15, 1),
    ("pend", 16, 1),
    ("psum", 17, 3),
    ("moving", 20, 1),
    ("prev", 21, 3),
    ("has_prev", 24, 1),
    ("a_ref", 25, 3),
    ("adopt", 28, 1),
    ("calibrated", 29, 1),
    ("held", 30, 1),
    ("m_cur", 31, 3),
    ("m_ref", 34, 3),
    ("prior", 37, 3),
    ("prior_ok", 40, 1),
    ("cal_k", 41, 1),
    ("cal_nb", 42, 1),
    ("cal_hold", 43, 1),
]
KALMAN_FIELDS = [("theta", 0, 1), ("b", 1, 1), ("P", 2, 4)]
MAG_FIELDS = [
    (n, i, 1)
    for i, n in enumerate(
        (
            "ref_norm",
            "ref_dip",
            "undist_t",
            "reject_t",
            "cand_norm",
            "cand_dip",
            "cand_t",
            "dist",
            "recover_t",
            "count",
            "lp_norm",
            "lp_dip",
            "confirmed",
            "ref_age",
            "cand_age",
            "moved",
            "first_t",
        )
    )
]


@pytest.mark.parametrize(
    "dtype, fields, size",
    [
        (K.FILTER_STATE, FILTER_FIELDS, K.STATE_SIZE),
        (K.NMNI_STATE, NMNI_FIELDS, K.NM_SIZE),
        (K.KALMAN_AXIS, KALMAN_FIELDS, K.KF_SIZE),
        (MDK.MAG_STATE, MAG_FIELDS, MDK.MD_SIZE),
    ],
)
def test_record_fields_sit_on_the_documented_slots(dtype, fields, size):
    assert dtype.itemsize == 8 * size
    assert list(dtype.names) == [f[0] for f in fields]
    for name, slot, n in fields:
        fdt, off = dtype.fields[name][:2]
        assert off == 8 * slot and fdt.itemsize == 8 * n, name


def test_python_views_alias_the_flat_arrays():
    for views, fields, size in [
        (K.state_views, FILTER_FIELDS, K.STATE_SIZE),
        (K.nmni_views, NMNI_FIELDS, K.NM_SIZE),
        (K.kalman_views, KALMAN_FIELDS, K.KF_SIZE),
        (MDK.mag_views, MAG_FIELDS, MDK.MD_SIZE),
    ]:
        for name, slot, n in fields:
            a = np.zeros(size)
            r = views(a)
            v = getattr(r, name)
            if n == 1:
                setattr(r, name, 7.0)
            elif isinstance(v, np.ndarray):
                v.flat[n - 1] = 7.0
            else:  # a nested record: the last slot of its last field
                last = getattr(v, v.dtype.names[-1])
                if isinstance(last, np.ndarray):
                    last.flat[-1] = 7.0
                else:
                    setattr(v, v.dtype.names[-1], 7.0)
            expect = np.zeros(size)
            expect[slot + n - 1] = 7.0
            np.testing.assert_array_equal(a, expect, err_msg=name)
    st = np.zeros(K.STATE_SIZE)
    K.state_views(st).kal_pitch.P[0, 1] = 3.0
    K.state_views(st).md.dist = 1.0
    assert st[K.S_KP + 3] == 3.0 and st[K.S_MD + MDK.MD_DIST] == 1.0


@njit
def _poke(st, nm):
    s = K.filter_state(st)
    s.init = 1.0
    s.q[2] = 2.0
    s.kal_pitch.P[0, 1] = 3.0
    s.kal_yaw.b = 3.5
    s.md.dist = 4.0
    s.bw[1, 1] = 5.0
    s.m_norm = 5.5
    n = K.nmni_state(nm)
    n.bias[1] = 6.0
    n.cal_outliers = 7.0
    n.count += 1.0


def test_compiled_records_write_the_flat_slots():
    st = np.zeros(K.STATE_SIZE)
    nm = np.zeros(K.NM_SIZE)
    _poke(st, nm)
    expect = np.zeros(K.STATE_SIZE)
    expect[[K.S_INIT, K.S_Q + 2, K.S_KP + 3, K.S_KY + 1, K.S_MD + MDK.MD_DIST, K.S_BW + 3, K.S_MNORM]] = [
        1.0,
        2.0,
        3.0,
        3.5,
        4.0,
        5.0,
        5.5,
    ]
    np.testing.assert_array_equal(st, expect)
    expect = np.zeros(K.NM_SIZE)
    expect[[K.NM_BIAS + 1, K.NM_CAL_OUTLIERS, K.NM_COUNT]] = [6.0, 7.0, 1.0]
    np.testing.assert_array_equal(nm, expect)


# ---- Kalman axis against a matrix-form transcription of II.4-II.15 ----------------------------------------------
def _kalman_matrix(x, P, z, rate, dt, q_acc, q_bias, r, form):
    B = np.array([[1.0, -dt], [0.0, 1.0]])
    H = np.array([[1.0, 0.0]])
    x = B @ x if form == K.KF_NO_INPUT else B @ x + np.array([dt, 0.0]) * rate
    Q = np.diag([q_acc, q_bias]) * dt
    P = B @ P @ B.T + Q
    S = (H @ P @ H.T)[0, 0] + r
    Kg = P @ H.T / S
    x = x + Kg[:, 0] * (z - x[0])
    P = (np.eye(2) - Kg @ H) @ P
    return x, P


@pytest.mark.parametrize("form", [K.KF_RATE_INPUT, K.KF_NO_INPUT])
def test_kalman_axis_matches_matrix_form(form):
    rng = np.random.default_rng(5)
    s = np.array([0.1, 0.01, 0.5, 0.02, 0.02, 0.3])
    x, P = s[:2].copy(), s[2:].reshape(2, 2).copy()
    for _ in range(500):
        z, rate, dt = rng.normal(0.0, 0.5), rng.normal(0.0, 0.3), rng.uniform(0.002, 0.02)
        th = K.kalman_step(s, z, rate, dt, 0.001, 0.003, 0.03, form)
        x, P = _kalman_matrix(x, P, z, rate, dt, 0.001, 0.003, 0.03, form)
        kf = K.kalman_views(s)
        assert th == kf.theta
        np.testing.assert_allclose([kf.theta, kf.b], x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(kf.P, P, rtol=0, atol=1e-12)


# ---- synthetic input --------------------------------------------------------------------------------------------
def _data(n=2500, seed=11):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    gyr = np.c_[0.6 * np.sin(t), 0.4 * np.cos(0.7 * t), 0.3 * np.sin(0.3 * t)] + rng.normal(0, 0.01, (n, 3))
    gyr[:1600] = rng.normal(0.0, 0.002, (1600, 3)) + 0.01  # start-up rest (improved: 1000 + 500 samples)
    acc = np.c_[2.0 * np.sin(0.2 * t), 1.5 * np.cos(0.1 * t), np.full(n, 9.81)] + rng.normal(0, 0.05, (n, 3))
    acc[:1600] = np.array([0.3, -0.2, 9.80]) + rng.normal(0, 0.05, (1600, 3))  # at rest the specific force is steady
    mag = np.c_[np.full(n, 5.0), np.full(n, 20.0), np.full(n, -40.0)] + rng.normal(0, 0.5, (n, 3))
    mag[1900:2100] *= 1.8  # a magnetic disturbance
    acc[50] = np.nan  # skipped
    acc[1700] = 0.0  # gyro only
    mag[1750] = np.nan  # 6D fallback
    return gyr, acc, mag


def _batch(cfg, gyr, acc, mag):
    st, nm, buf = np.zeros(K.STATE_SIZE), np.zeros(K.NM_SIZE), np.zeros((cfg.buf_len, 3))
    n = gyr.shape[0]
    out, status = np.empty((n, 4)), np.empty(n, dtype=np.int8)
    use_mag = mag is not None
    K.run_batch(
        st,
        nm,
        buf,
        cfg.fp,
        cfg.code,
        gyr,
        acc,
        mag if use_mag else np.zeros((1, 3)),
        use_mag,
        np.array([1.0 / RATE]),
        out,
        status,
    )
    return out, status, st, nm


R_NWU_TO_ENU = np.array([math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)])


@pytest.mark.parametrize("nine", [False, True])
def test_madgwick_batch_steps_match_ahrs(nine):
    ahrs_filters = pytest.importorskip("ahrs.filters", reason="ahrs (test dependency) not installed")
    gyr, acc, mag = (a[:600].copy() for a in _data())
    gyr[:] = np.random.default_rng(2).normal(0.0, 0.5, gyr.shape)
    beta, dt = 0.1, 1.0 / RATE
    # Madgwick (2010)'s closed forms: the ones ahrs runs (the default is the thesis' general form)
    cfg = make_config("madgwick", False, beta=beta, acc_gradient="published", mag_gradient="published")
    out, status, _, _ = _batch(cfg, gyr, acc, mag if nine else None)
    worst, compared = 0.0, 0
    ref = ahrs_filters.Madgwick(gain=beta, Dt=dt)
    for k in range(52, len(gyr)):
        if status[k] != K.OK or status[k - 1] == K.SKIPPED or (nine and not np.all(np.isfinite(mag[k]))):
            continue
        if nine:
            qn = quat_mul(quat_conj(R_NWU_TO_ENU), out[k - 1])
            qr = ref.updateMARG(qn, gyr=gyr[k], acc=acc[k], mag=mag[k], dt=dt)
            q = quat_mul(R_NWU_TO_ENU, np.array(qr, dtype=float))
        else:
            q = np.array(ref.updateIMU(out[k - 1], gyr=gyr[k], acc=acc[k], dt=dt), dtype=float)
        worst = max(worst, np.abs(q - out[k]).max())
        compared += 1
    assert compared > 500 and worst < 1e-9, (compared, worst)


# ---- every algorithm: batch (records once) == per-sample step (records per call) ---------------------------------
CASES = [
    (a, nmni, nine, {})
    for a in ("madgwick", "mahony", "complementary", "kalman")
    for nmni in (False, True)
    for nine in (False, True)
]
CASES += [(a, True, nine, dict(variant="improved")) for a in ("madgwick", "mahony") for nine in (False, True)]
CASES += [(a, True, True, dict(variant="improved", mag_dist_rejection=True)) for a in ("madgwick", "mahony")]
CASES += [
    ("madgwick", True, False, dict(variant="improved", acc_lowpass_order=1, rest_bias_tau=5.0, joint_gating=False)),
    ("kalman", True, True, dict(kalman_form="no_input")),
]


@pytest.mark.slow
@pytest.mark.parametrize("algorithm, nmni, nine, kw", CASES)
def test_batch_equals_per_sample_step(algorithm, nmni, nine, kw):
    gyr, acc, mag = _data()
    cfg = make_config(algorithm, nmni, rate=RATE, **kw)
    out, status, st, nm = _batch(cfg, gyr, acc, mag if nine else None)
    f = OrientationFilter(config=cfg)
    names = {v: k for k, v in {"ok": K.OK, "gyro_only": K.GYRO_ONLY, "skipped": K.SKIPPED}.items()}
    for k in range(len(gyr)):
        code = f.update(gyr[k], acc[k], mag[k] if nine else None, 1.0 / RATE)
        assert code == names[int(status[k])]
        if f.initialized:
            np.testing.assert_allclose(out[k], K.state_views(f.st).q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(st, f.st, rtol=0, atol=1e-12)
    np.testing.assert_allclose(nm, f.nm, rtol=0, atol=1e-12)
    s, n = K.state_views(st), K.nmni_views(nm)
    assert s.init == 1.0 and np.all(np.isfinite(out[60:]))
    if nmni:
        assert n.count >= cfg.buf_len and np.all(n.th > 0.0)  # calibrated, thresholds set
    if kw.get("mag_dist_rejection"):
        assert s.md.count > 0  # the disturbance was detected
