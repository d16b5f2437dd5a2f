"""Magnetic-disturbance rejection of the improved variant (nmni_fusion.magdist): an injected magnet is ignored
and the heading recovers after it is removed; the detector's flag follows the disturbance."""

import math

import numpy as np

from imu_driver.common.quaternion import quat_conj, quat_rotate
from imu_driver.common.synthetic import rest_then_rates
from nmni_fusion import kernels as K
from nmni_fusion.batch import estimate
from nmni_fusion.core import OrientationFilter

G = 9.81
RATE = 100.0
FIELD = np.array([0.0, 20.0, -40.0])  # µT, ENU (north, down-pointing vertical component)
KW = dict(
    algorithm="mahony",
    nmni=True,
    variant="improved",
    improved_bias_samples=200,
    improved_window=100,
    mag_tau=5.0,
    mag_hard_iron=False,
)  # the detector alone (the hard-iron tracker: test_hardiron.py)
T_ON, T_OFF = 60.0, 80.0


def scene(n=12000, seed=5):
    """Slow yaw swings with a small tilt; a magnet (a world-fixed 30 µT field pointing east-up) is near the
    sensor from T_ON to T_OFF s."""
    t, w, q, acc, rng = rest_then_rates(
        lambda tt: np.stack([0.1 * np.sin(0.5 * tt), 0.1 * np.cos(0.4 * tt), 0.6 * np.sin(0.25 * tt)], axis=1),
        n,
        RATE,
        seed,
        acc_noise=0.03,
        g=G,
    )
    field = np.tile(FIELD, (n, 1))
    on = (t >= T_ON) & (t < T_OFF)
    field[on] += np.array([25.0, 0.0, 15.0])
    mag = quat_rotate(quat_conj(q), field) + rng.normal(0, 0.2, (n, 3))
    gyr = w + rng.normal(0, 0.001, (n, 3)) + np.array([0.0, 0.0, 0.002])  # small z bias: heading drifts
    return t, gyr, acc, mag, q, on


def heading_err_deg(qe, qr):
    e = np.array([np.r_[a[0], -a[1:]] for a in qr])  # qr⁻¹
    from imu_driver.common.quaternion import quat_mul

    d = quat_mul(qe, e)
    d *= np.where(d[:, :1] < 0, -1.0, 1.0)
    return np.degrees(np.abs(2.0 * np.arctan2(d[:, 3], d[:, 0])))


def test_injected_magnet_is_ignored_and_heading_recovers():
    t, gyr, acc, mag, q, on = scene()
    q_rej = estimate(gyr, acc, mag, RATE, mag_dist_rejection=True, **KW)
    q_raw = estimate(gyr, acc, mag, RATE, mag_dist_rejection=False, **KW)
    e_rej = heading_err_deg(q_rej, q)
    e_raw = heading_err_deg(q_raw, q)
    before = (t > 40.0) & (t < T_ON)
    during = on & (t > T_ON + 10.0)
    after = t > T_OFF + 20.0
    # before the magnet both agree with the truth
    assert e_rej[before].max() < 2.0 and e_raw[before].max() < 2.0
    # without rejection the magnet pulls the heading away by tens of degrees; with it the heading only drifts
    # with the gyro (0.002 rad/s bias ≈ 0.11 °/s for ≤ 20 s, partly compensated by the in-motion bias)
    assert e_raw[during].mean() > 15.0, e_raw[during].mean()
    assert e_rej[during].max() < 2.0, e_rej[during].max()
    # after the magnet is removed the heading is back at the truth
    assert e_rej[after].max() < 2.0, e_rej[after].max()


def test_detector_flag_follows_the_disturbance():
    t, gyr, acc, mag, q, on = scene()
    f = OrientationFilter(mag_dist_rejection=True, **KW)
    flag = np.zeros(len(t), dtype=bool)
    md = K.state_views(f.st).md  # the detector's record (a view of f.st)
    for k in range(len(t)):
        f.update(gyr[k], acc[k], mag[k], 1.0 / RATE)
        flag[k] = md.dist > 0.5
    # flagged within 0.1 s of the magnet appearing, for the whole disturbance, cleared ≤ 1 s after it ends
    assert flag[(t >= T_ON + 0.1) & (t < T_OFF)].all()
    assert not flag[(t > 10.0) & (t < T_ON)].any()
    assert not flag[t > T_OFF + 1.0].any()
    assert md.count >= 0.99 * (T_OFF - T_ON) * RATE
    # the per-sample and batch paths are the same kernel
    qb = estimate(gyr, acc, mag, RATE, mag_dist_rejection=True, **KW)
    assert np.max(np.abs(qb[-1] - f.q_enu)) < 1e-9 or np.max(np.abs(qb[-1] + f.q_enu)) < 1e-9


def test_rejection_off_by_default_and_invalid_magnet_params_rejected():
    import pytest
    from imu_driver.common.params import ParamError

    t, gyr, acc, mag, q, on = scene(n=2000)
    assert np.array_equal(
        estimate(gyr, acc, mag, RATE, **KW), estimate(gyr, acc, mag, RATE, mag_dist_rejection=False, **KW)
    )
    with pytest.raises(ParamError, match="mag_norm_th"):
        estimate(gyr, acc, mag, RATE, mag_norm_th=-1.0, **KW)
    with pytest.raises(ParamError, match="mag_rejection_factor"):
        estimate(gyr, acc, mag, RATE, mag_rejection_factor=math.inf, **KW)


def started_in_a_disturbed_field(n=9000, seed=6, t_clear=20.0):
    """Switched on in motion (turning at about 1.2 rad/s) with a magnet on the sensor (a 20 µT sensor-frame offset, so the field's
    norm and dip change with every heading), which is taken off at t_clear s: the first sample's field is a wrong
    reference."""
    t, w, q, acc, rng = rest_then_rates(
        lambda tt: np.stack([0.1 * np.sin(0.5 * tt), 0.1 * np.cos(0.4 * tt), 0.3 * np.sin(0.25 * tt) + 1.2], axis=1),
        n,
        RATE,
        seed,
        acc_noise=0.03,
        rest=0.0,
        g=G,
    )
    mag = quat_rotate(quat_conj(q), np.tile(FIELD, (n, 1))) + rng.normal(0, 0.2, (n, 3))
    mag[t < t_clear] += np.array([20.0, 0.0, 5.0])
    gyr = w + rng.normal(0, 0.001, (n, 3))
    return t, gyr, acc, mag, q, t_clear


def test_a_first_reference_in_a_disturbed_field_is_replaced_within_mag_new_first_time():
    """Started in motion in a disturbed field, the first sample's field is a wrong reference.  It stays
    provisional: the clean field, consistent in motion for mag_new_first_time (5 s), replaces it (not after
    mag_new_time, 20 s), and the heading is on the truth soon after; meanwhile the detector decides nothing (the
    field is used at the regular gain, never rejected).  mag_new_first_time = 0 (the first sample's field taken as confirmed) keeps the wrong
    reference and rejects the true field for 20 s of motion."""
    t, gyr, acc, mag, q, t_clear = started_in_a_disturbed_field()
    f = OrientationFilter(mag_dist_rejection=True, **KW)
    md = K.state_views(f.st).md
    conf = np.zeros(len(t), dtype=bool)
    ref = np.zeros(len(t))
    gain_zero = 0
    for k in range(len(t)):
        f.update(gyr[k], acc[k], mag[k], 1.0 / RATE)
        conf[k] = md.confirmed > 0.5
        ref[k] = md.ref_norm
        gain_zero += int(md.dist > 0.5 and md.reject_t > 0.0)
    clean = np.linalg.norm(FIELD)
    # never confirmed in the disturbed field (it changes with every heading); confirmed with the clean field
    # within mag_new_first_time (+ the low-pass and band margins) of the magnet's end
    assert not conf[t < t_clear].any()
    k_conf = int(np.argmax(conf))
    assert conf[-1] and t_clear < t[k_conf] < t_clear + 7.0, t[k_conf]
    assert abs(ref[-1] - clean) < 0.05 * clean, (ref[-1], clean)
    # the provisional reference never rejected (the rejection budget was never used)
    assert gain_zero == 0
    e_new = heading_err_deg(estimate(gyr, acc, mag, RATE, mag_dist_rejection=True, **KW), q)
    e_old = heading_err_deg(estimate(gyr, acc, mag, RATE, mag_dist_rejection=True, mag_new_first_time=0.0, **KW), q)
    late = (t > t_clear + 20.0) & (t < t_clear + 30.0)
    assert e_new[late].max() < 2.0, e_new[late].max()
    assert e_old[late].mean() > 2.0 * e_new[late].mean() + 2.0, (e_old[late].mean(), e_new[late].mean())
