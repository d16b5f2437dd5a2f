"""Hard-iron tracking of the improved variant (nmni_fusion.hardiron): a magnet attached to the sensor is
estimated and removed, so the heading keeps its magnetic reference; the tracker returns to the raw field when the
magnet is taken off; an undisturbed recording is not changed at all; a world-fixed magnet (not an offset) is
rejected; a permanently changed field is followed after the rejection limit."""

import numpy as np
import pytest

from imu_driver.common.quaternion import quat_conj, quat_mul, quat_rotate
from imu_driver.common.synthetic import rest_then_rates
from nmni_fusion import hardiron as HIK
from nmni_fusion import kernels as K
from nmni_fusion.batch import estimate
from nmni_fusion.core import OrientationFilter

G = 9.81
RATE = 100.0
FIELD = np.array([0.0, 20.0, -40.0])  # µT, ENU
OFFSET = np.array([-4.0, 6.0, 25.0])  # µT, sensor frame: the attached magnet
KW = dict(
    algorithm="mahony",
    nmni=True,
    variant="improved",
    improved_bias_samples=200,
    improved_window=100,
    mag_tau=5.0,
    mag_dist_rejection=False,
)  # the tracker alone (with magdist: the last assertion below)
T_ON, T_OFF = 40.0, 90.0


def motion(n, seed=3):
    """Rest for 5 s, then tumbling: tilts of up to ~60° about changing axes, and yaw swings."""
    t, w, q, acc, rng = rest_then_rates(
        lambda tt: np.stack([0.9 * np.sin(0.7 * tt), 0.8 * np.cos(0.45 * tt), 0.7 * np.sin(0.3 * tt)], axis=1),
        n,
        RATE,
        seed,
        acc_noise=0.03,
        g=G,
    )
    gyr = w + rng.normal(0, 0.001, (n, 3)) + np.array([0.0, 0.0, 0.002])  # z bias: the heading drifts
    return t, gyr, acc, q, rng


def heading_err_deg(qe, qr):
    d = quat_mul(qe, quat_conj(qr))
    d *= np.where(d[:, :1] < 0, -1.0, 1.0)
    return np.degrees(np.abs(2.0 * np.arctan2(d[:, 3], d[:, 0])))


def run_per_sample(gyr, acc, mag, dt=1.0 / RATE, **kw):
    """The per-sample path; returns the filter's tracker record (a view of its state), the orientations, the
    tracker mode and the offset estimate (sensor unit) after every sample."""
    f = OrientationFilter(**dict(KW, **kw))
    hi = K.state_views(f.st).hi
    n = len(gyr)
    qe, mode, b = np.empty((n, 4)), np.empty(n), np.empty((n, 3))
    for k in range(n):
        f.update(gyr[k], acc[k], mag[k], dt)
        qe[k] = f.q
        mode[k] = hi.mode
        b[k] = hi.b * hi.ref_norm
    return hi, qe, mode, b


def attached_scene(n=14000):
    t, gyr, acc, q, rng = motion(n)
    mag = quat_rotate(quat_conj(q), np.tile(FIELD, (n, 1))) + rng.normal(0, 0.3, (n, 3))
    on = (t >= T_ON) & (t < T_OFF)
    mag[on] += OFFSET
    return t, gyr, acc, mag, q, on


def test_attached_magnet_is_estimated_and_removed():
    t, gyr, acc, mag, q, on = attached_scene()
    hi, qe, mode, b = run_per_sample(gyr, acc, mag)
    e_hi = heading_err_deg(qe, q)
    e_off = heading_err_deg(estimate(gyr, acc, mag, RATE, mag_hard_iron=False, **KW), q)
    e_rej = heading_err_deg(estimate(gyr, acc, mag, RATE, **dict(KW, mag_hard_iron=False, mag_dist_rejection=True)), q)
    before = (t > 20.0) & (t < T_ON)
    settled = on & (t > T_ON + 10.0)
    after = t > T_OFF + 10.0
    assert not (mode[(t > 2.0) & (t < T_ON)] > 0).any()
    # the offset is known within 1 µT ten seconds after the magnet appeared, and the corrected field is used
    assert np.abs(b[settled] - OFFSET).max() < 1.0, np.abs(b[settled] - OFFSET).max()
    assert (mode[settled] == HIK.USE_CORRECTED).mean() > 0.95
    assert hi.n_events >= 1 and hi.n_comp > 0.9 * settled.sum()
    # the heading stays on the truth through the disturbance; the uncorrected field pulls it off by degrees
    assert e_hi[before].max() < 2.0 and e_hi[settled].max() < 2.0, (e_hi[before].max(), e_hi[settled].max())
    assert e_off[settled].mean() > 3.0 * e_hi[settled].mean() + 2.0, (e_off[settled].mean(), e_hi[settled].mean())
    # better than rejecting the field for the whole disturbance (the heading then runs on the gyro alone)
    assert e_hi[settled].mean() < e_rej[settled].mean(), (e_hi[settled].mean(), e_rej[settled].mean())
    # magnet removed: the heading stays on the truth; the offset re-converges to 0 and, once the raw field
    # explains the data at least as well as the offset model, the tracker is back on the raw field with b = 0
    assert e_hi[after].max() < 2.0, e_hi[after].max()
    assert np.abs(b[after]).max() < 1.0, np.abs(b[after]).max()
    late = t > T_OFF + 30.0
    assert (mode[late] == 0).all() and np.all(b[late] == 0.0)
    # the shipped default: the tracker in front of magdist's rejection -- the same result through the disturbance
    kw = dict(KW, mag_dist_rejection=True)
    e_def = heading_err_deg(estimate(gyr, acc, mag, RATE, **kw), q)
    assert e_def[before].max() < 2.0 and e_def[settled].max() < 2.0 and e_def[after].max() < 2.0


def test_undisturbed_recording_is_not_changed():
    t, gyr, acc, q, rng = motion(6000, seed=8)
    mag = quat_rotate(quat_conj(q), np.tile(FIELD, (len(t), 1))) + rng.normal(0, 0.3, (len(t), 3))
    a = estimate(gyr, acc, mag, RATE, **KW)
    b = estimate(gyr, acc, mag, RATE, mag_hard_iron=False, **KW)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    f = OrientationFilter(**KW)
    for k in range(len(t)):
        f.update(gyr[k], acc[k], mag[k], 1.0 / RATE)
    hi = K.state_views(f.st).hi
    assert hi.n_events == 0 and hi.n_comp == 0 and hi.n_rej == 0
    assert hi.ref_count == -1.0 and abs(hi.ref_norm - np.linalg.norm(FIELD)) < 0.1


def test_world_fixed_magnet_is_rejected_not_fitted():
    """A magnet next to the path (fixed in the world) is no sensor-frame offset: the tracker must not 'explain'
    it; the heading runs on the gyro meanwhile and returns to the truth afterwards."""
    t, gyr, acc, q, rng = motion(14000, seed=4)
    n = len(t)
    field = np.tile(FIELD, (n, 1))
    on = (t >= T_ON) & (t < T_OFF - 20.0)
    field[on] += np.array([25.0, 0.0, 15.0])
    mag = quat_rotate(quat_conj(q), field) + rng.normal(0, 0.3, (n, 3))
    e_hi = heading_err_deg(estimate(gyr, acc, mag, RATE, **KW), q)
    e_off = heading_err_deg(estimate(gyr, acc, mag, RATE, mag_hard_iron=False, **KW), q)
    during = on & (t > T_ON + 5.0)
    assert e_off[during].mean() > 15.0, e_off[during].mean()
    assert e_hi[during].max() < 3.0, e_hi[during].max()
    assert e_hi[t > T_OFF].max() < 2.0


def test_permanently_changed_field_is_followed_after_the_rejection_limit():
    """The environment changes for good (another field, magnetic north turned by 30°; no sensor-frame offset):
    the tracker rejects it for mag_max_rejection_time s (the heading stays on the old north), then the heading
    follows the new field at the reduced gain.  The reference is never replaced (see hardiron's docstring)."""
    t, gyr, acc, q, rng = motion(14000, seed=6)
    n = len(t)
    field = np.tile(FIELD, (n, 1))
    a = np.radians(30.0)
    new = np.array([20.0 * np.sin(a) + 0.0, 20.0 * np.cos(a), -30.0])  # north 30° east, other dip and norm
    field[t >= T_ON] = new
    mag = quat_rotate(quat_conj(q), field) + rng.normal(0, 0.3, (n, 3))
    limit = 20.0
    hi, qe, mode, _ = run_per_sample(gyr, acc, mag, mag_max_rejection_time=limit)
    e_old = heading_err_deg(qe, q)  # against the old north (the truth's frame)
    window = (t > T_ON + 1.0) & (t < T_ON + limit)
    # rejected (a few samples may pass where the tilt happens to move on a cone that an offset explains too)
    assert (mode[window] == HIK.REJECT).mean() > 0.95, np.bincount(mode[window].astype(int))
    assert e_old[window].max() < 3.0, e_old[window].max()
    assert abs(hi.ref_norm - np.linalg.norm(FIELD)) < 0.5
    # after the limit the estimate turns towards the new north (30° away from the old one)
    late = t > T_ON + limit + 60.0
    assert 22.0 < e_old[late].mean() < 40.0, e_old[late].mean()


def test_rejection_is_bounded_in_time():
    """An offset the motion never reveals (the sensor only yaws, so tilt never observes the offset's horizontal
    part) is rejected for mag_max_rejection_time s at most; then the raw field is used again at a reduced gain:
    the output is the same as with an unbounded rejection until the limit, and differs after it."""
    n = 9000
    dt = 1.0 / RATE
    t, w, q, acc, rng = rest_then_rates(
        lambda tt: np.stack([0.0 * tt, 0.0 * tt, 0.5 * np.sin(0.3 * tt)], axis=1), n, RATE, 1, acc_noise=0.03, g=G
    )
    mag = quat_rotate(quat_conj(q), np.tile(FIELD, (n, 1))) + rng.normal(0, 0.3, (n, 3))
    t_on, limit = 20.0, 15.0
    mag[t >= t_on] += np.array([12.0, 0.0, 10.0])
    gyr = w + rng.normal(0, 0.001, (n, 3))
    hi, qa, _, _ = run_per_sample(gyr, acc, mag, dt, mag_max_rejection_time=limit)
    assert hi.n_events == 1 and hi.n_comp == 0 and hi.t_rej > limit
    qb = estimate(gyr, acc, mag, RATE, mag_max_rejection_time=1e5, **KW)
    same = t < t_on + limit - 0.5
    later = t > t_on + limit + 2.0
    np.testing.assert_allclose(qa[same], qb[same], rtol=0, atol=1e-12)
    assert np.abs(qa[later] - qb[later]).max() > 1e-4


def test_parameters_reach_the_kernel():
    f = OrientationFilter(mag_hard_iron_vert_th=0.2, mag_hard_iron_ok_time=0.7, mag_max_rejection_time=33.0, **KW)
    p = K.params_view(f.config.fp)  # the record the kernels read (hardiron reads the same fields)
    assert p.mag_hard_iron and p.mag_hard_iron_vert_th == pytest.approx(0.2)
    assert p.mag_hard_iron_ok_time == pytest.approx(0.7) and p.mag_max_rejection_time == pytest.approx(33.0)
    assert not K.params_view(OrientationFilter(mag_hard_iron=False, **KW).config.fp).mag_hard_iron


def test_switched_on_in_motion_with_the_magnet_on_the_reference_is_the_clean_field():
    """Switched on while tumbling with the magnet already on the sensor: the first second's field is no
    reference.  With magdist (the default) the tracker takes magdist's reference once that is confirmed: not
    while the magnet is on (its field changes with every tilt), but the clean field after it is taken off; the
    heading is then on the truth.  Averaging the first second instead (mag_new_first_time = 0, the tracker's own
    reference) makes the disturbed field the reference, and the clean field is rejected from then on."""
    t, w, q, acc, rng = rest_then_rates(
        lambda tt: np.stack([0.9 * np.sin(0.7 * tt), 0.8 * np.cos(0.45 * tt), 0.7 * np.sin(0.3 * tt) + 0.3], axis=1),
        9000,
        RATE,
        11,
        acc_noise=0.03,
        rest=0.0,
        g=G,
    )
    gyr = w + rng.normal(0, 0.001, w.shape)
    mag = quat_rotate(quat_conj(q), np.tile(FIELD, (len(t), 1))) + rng.normal(0, 0.3, (len(t), 3))
    t_off = 30.0
    mag[t < t_off] += OFFSET
    kw = dict(KW, mag_dist_rejection=True)
    hi, qe, mode, b = run_per_sample(gyr, acc, mag, **kw)
    clean = np.linalg.norm(FIELD)
    assert hi.ref_count == -1.0 and abs(hi.ref_norm - clean) < 0.05 * clean, (hi.ref_norm, clean)
    late = t > t_off + 30.0
    e_new = heading_err_deg(qe, q)
    assert e_new[late].max() < 2.0, e_new[late].max()
    assert (mode[late] == 0).all()
    e_old = heading_err_deg(estimate(gyr, acc, mag, RATE, **dict(kw, mag_new_first_time=0.0)), q)
    assert e_old[late].mean() > 2.0 * e_new[late].mean() + 2.0, (e_old[late].mean(), e_new[late].mean())
