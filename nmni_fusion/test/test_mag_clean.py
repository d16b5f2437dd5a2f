"""Clean-field heading gain of the improved 9D variant (mag_tau_clean / mag_clean_time / mag_clean_band): a field
that has stayed clean is followed at 1/mag_tau_clean, a disturbance switches back to 1/mag_tau for
mag_clean_time, and the clean gain never slows a shorter mag_tau.

A first-order heading loop driven by a constant yaw-rate error b settles at a lag of b·τ, which is what is measured
(with the in-motion bias estimation off, so that b stays in the loop)."""

import pytest
import math

import numpy as np

from imu_driver.common.quaternion import quat_conj, quat_mul, quat_rotate
from imu_driver.common.synthetic import rest_then_rates
from nmni_fusion import kernels as K
from nmni_fusion.batch import estimate
from nmni_fusion.core import OrientationFilter

G = 9.81
RATE = 100.0
B_Z = 0.003  # rad/s gyro z bias (0.17 °/s): the heading error it drives is b·τ
FIELD = np.array([0.0, 20.0, -40.0])  # µT, ENU
KW = dict(
    algorithm="mahony",
    nmni=True,
    variant="improved",
    improved_bias_samples=200,
    improved_window=100,
    motion_bias_tau=0.0,
    mag_hard_iron=False,
    mag_dist_rejection=True,
    mag_tau=20.0,
    mag_tau_clean=12.0,
    mag_clean_time=30.0,
)
T_ON, T_OFF = 100.0, 110.0  # the magnet (magnet scene only)


def scene(magnet: bool, n=int(240 * RATE), seed=3):
    """Rotation about the vertical at a steady 0.3 rad/s with small tilt swings after 5 s of rest; the gyro has a
    z bias B_Z.  With ``magnet`` a world-fixed 25 µT east / 15 µT up field is added from T_ON to T_OFF s."""
    t, w, q, acc, rng = rest_then_rates(
        lambda tt: np.stack([0.01 * np.sin(0.5 * tt), 0.01 * np.cos(0.4 * tt), np.full(tt.shape, 0.3)], axis=1),
        n,
        RATE,
        seed,
        acc_noise=0.02,
        g=G,
    )
    mv = t >= 5.0
    field = np.tile(FIELD, (n, 1))
    if magnet:
        field[(t >= T_ON) & (t < T_OFF)] += np.array([25.0, 0.0, 15.0])
    mag = quat_rotate(quat_conj(q), field) + rng.normal(0, 0.1, (n, 3))
    gyr = w + rng.normal(0, 0.0005, (n, 3))
    gyr[mv, 2] += B_Z  # the bias appears with the motion (the start-up rest learns none)
    return t, gyr, acc, mag, q


def heading_lag_deg(qe, qr):
    """Signed heading of the error rotation q_est ⊗ q_ref⁻¹ about the world vertical (deg)."""
    d = quat_mul(qe, np.column_stack([qr[:, 0], -qr[:, 1:]]))
    d *= np.where(d[:, :1] < 0, -1.0, 1.0)
    return np.degrees(2.0 * np.arctan2(d[:, 3], d[:, 0]))


def _steady(lag, t, a, b):
    return float(np.mean(np.abs(lag[(t >= a) & (t < b)])))


def test_clean_field_lag_is_bias_times_clean_tau():
    t, gyr, acc, mag, q = scene(magnet=False)
    for tc, tau in ((12.0, 12.0), (0.0, 20.0)):  # clean gain on (τ = 12 s) / off (τ = mag_tau = 20 s)
        lag = heading_lag_deg(estimate(gyr, acc, mag, RATE, **dict(KW, mag_tau_clean=tc)), q)
        want = math.degrees(B_Z * tau)
        got = _steady(lag, t, 150.0, 240.0)
        assert abs(got - want) < 0.12 * want, (tc, got, want)


def test_clean_tau_never_slows_a_shorter_mag_tau():
    t, gyr, acc, mag, q = scene(magnet=False)
    lag = heading_lag_deg(estimate(gyr, acc, mag, RATE, **dict(KW, mag_tau=5.0)), q)
    want = math.degrees(B_Z * 5.0)
    assert abs(_steady(lag, t, 100.0, 240.0) - want) < 0.15 * want


@pytest.mark.slow
def test_disturbance_holds_mag_tau_for_clean_time_then_returns_to_the_clean_gain():
    t, gyr, acc, mag, q = scene(magnet=True)
    f = OrientationFilter(**KW)
    sv = K.state_views(f.st)
    hold = np.zeros(len(t))
    dist = np.zeros(len(t), dtype=bool)
    qe = np.zeros((len(t), 4))
    for k in range(len(t)):
        assert f.update(gyr[k], acc[k], mag[k], 1.0 / RATE) == "ok"
        qe[k] = f.q
        hold[k] = sv.mag_hold
        dist[k] = sv.md.dist > 0.5
    # clean before the magnet; the hold is at mag_clean_time for the whole disturbance
    assert (hold[(t > 20.0) & (t < T_ON)] == 0.0).all()
    assert dist[(t >= T_ON + 0.1) & (t < T_OFF)].all()
    assert (hold[(t >= T_ON + 0.1) & (t < T_OFF)] == 30.0).all()
    # after the disturbance clears the hold counts down at 1 s/s and the clean gain returns ≤ 31.5 s after T_OFF
    end = int(np.nonzero(hold == 30.0)[0][-1])
    assert T_OFF - 0.5 <= t[end] <= T_OFF + 1.5, t[end]
    down = (t > t[end] + 1.0) & (t < t[end] + 29.0)
    assert np.all(np.diff(hold[down]) < 0.0)
    assert abs(hold[int(end + 10 * RATE)] - 20.0) < 0.05
    assert (hold[t > T_OFF + 31.6] == 0.0).all()
    lag = heading_lag_deg(qe, q)
    # the heading is never pulled by the magnet (rejected), the lag relaxes toward b·mag_tau during the hold and
    # is back at b·mag_tau_clean after it
    assert np.abs(lag[(t >= T_ON) & (t < T_OFF + 30.0)]).max() < math.degrees(B_Z * 20.0) + 1.0
    assert _steady(lag, t, t[end] + 20.0, t[end] + 30.0) > math.degrees(B_Z * 12.0) * 1.15
    want = math.degrees(B_Z * 12.0)
    assert abs(_steady(lag, t, 200.0, 240.0) - want) < 0.12 * want
    # the per-sample and the batch paths are the same kernel
    qb = estimate(gyr, acc, mag, RATE, **KW)
    assert np.max(np.abs(heading_lag_deg(qb, q) - lag)) < 1e-6
