"""The improved 9D variant before its first rest (a start in motion, no bias adopted yet): the heading correction's
rate feeds the in-motion bias estimate (``mag_motion_bias_uncal``, only from a field the disturbance detector has
confirmed and finds undisturbed) and the field is followed at 1/mag_tau_uncal; once a bias has been adopted at a
rest both stop.

A sensor turning about the vertical never shows its z bias to the accelerometer: a first-order heading loop
driven by a constant yaw-rate error b settles at a lag of b·τ, and only the magnetometer can tell the bias."""

import math
import os
import sys

import numpy as np

from imu_driver.common.quaternion import quat_conj, quat_rotate
from imu_driver.common.synthetic import rest_then_rates
from nmni_fusion.batch import estimate, estimate_full
from nmni_fusion.core import OrientationFilter
from nmni_fusion import kernels as K

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_mag_clean import FIELD, G, heading_lag_deg  # noqa: E402

RATE = 100.0
B_Z = 0.01  # rad/s gyro z bias (0.57 °/s)
KW = dict(algorithm="madgwick", nmni=True, variant="improved", beta=0.02, mag_hard_iron=False)
OFF = dict(mag_motion_bias_uncal=False, mag_tau_uncal=0.0)


def turning(n=int(120 * RATE), rest=0.0, seed=5):
    """Turning about the vertical (0.25 ± 0.15 rad/s) with small tilt swings from ``rest`` s on; z bias B_Z
    throughout."""
    t, w, q, acc, rng = rest_then_rates(
        lambda tt: np.stack(
            [0.02 * np.sin(0.5 * tt), 0.02 * np.cos(0.4 * tt), 0.25 + 0.15 * np.sin(0.13 * tt)], axis=1
        ),
        n,
        RATE,
        seed,
        acc_noise=0.02,
        rest=rest,
        g=G,
    )
    mag = quat_rotate(quat_conj(q), np.tile(FIELD, (n, 1))) + rng.normal(0, 0.1, (n, 3))
    gyr = w + rng.normal(0, 0.0005, (n, 3))
    gyr[:, 2] += B_Z
    return t, gyr, acc, mag, q


def _late(lag, t, a=80.0):
    return float(np.mean(np.abs(lag[t >= a])))


def test_heading_feed_learns_the_vertical_bias_in_motion():
    """Never at rest: with the feed the heading lag goes to ~0 (the bias is learnt); without it the loop settles
    at b·τ (mag_tau_clean 9 s here: the field is clean from the start)."""
    t, gyr, acc, mag, q = turning()
    f = estimate_full(gyr, acc, mag, RATE, **KW)
    assert not f["bias_calibrated"]  # never a rest: the start-up bias was never adopted
    with_feed = _late(heading_lag_deg(f["q"], q), t)
    without = _late(heading_lag_deg(estimate(gyr, acc, mag, RATE, **KW, **OFF), q), t)
    assert with_feed < 0.5, with_feed
    assert without > 0.6 * math.degrees(B_Z * 9.0), without
    assert with_feed < 0.25 * without, (with_feed, without)


def test_heading_feed_estimate_is_the_bias():
    """The in-motion bias estimate (state record) converges to the z bias the accelerometer cannot see."""
    t, gyr, acc, mag, q = turning()
    f = OrientationFilter(**KW)
    for i in range(len(t)):
        f.update(gyr[i], acc[i], mag[i], dt=1.0 / RATE)
    b = K.state_views(f.st).b_motion
    assert abs(b[2] - B_Z) < 0.15 * B_Z, b
    # the same filter without the feed has not learnt it
    g = OrientationFilter(**KW, **OFF)
    for i in range(len(t)):
        g.update(gyr[i], acc[i], mag[i], dt=1.0 / RATE)
    assert abs(K.state_views(g.st).b_motion[2] - B_Z) > 0.5 * B_Z


def test_uncalibrated_heading_gain_is_faster():
    """Feed off, the tilt correction alone learning little of the z bias: the lag settles near b·mag_tau_uncal
    (4 s), and at least 1.5 × longer with mag_tau_clean (9 s) instead."""
    t, gyr, acc, mag, q = turning()
    fast = _late(heading_lag_deg(estimate(gyr, acc, mag, RATE, **KW, mag_motion_bias_uncal=False), q), t)
    slow = _late(heading_lag_deg(estimate(gyr, acc, mag, RATE, **KW, **OFF), q), t)
    assert 0.7 * math.degrees(B_Z * 4.0) < fast < 1.1 * math.degrees(B_Z * 4.0), fast
    assert slow > 1.5 * fast, (slow, fast)


def test_after_a_first_rest_neither_acts():
    """A start at rest adopts the bias there (after 1 s): the uncalibrated settings act only until then (the z
    bias is then the adopted one)."""
    t, gyr, acc, mag, q = turning(rest=5.0)
    a = estimate_full(gyr, acc, mag, RATE, **KW)
    b = estimate_full(gyr, acc, mag, RATE, **KW, **OFF)
    assert a["bias_calibrated"] and b["bias_calibrated"]
    assert abs(a["bias"][2] - B_Z) < 0.1 * B_Z, a["bias"]
    # before the adoption (1 s) the heading gain differed; that difference has decayed, and nothing else differs
    d = heading_lag_deg(a["q"], b["q"])
    assert float(np.max(np.abs(d[t >= 60.0]))) < 0.01, float(np.max(np.abs(d[t >= 60.0])))
