"""Improved-variant extensions on synthetic signals: in-motion gyro-bias estimation from the tilt-correction
rate, and the 2nd-order (Butterworth) strapdown-frame acc low-pass."""

import math

import numpy as np
import pytest

from imu_driver.common.quaternion import quat_conj, quat_integrate, quat_rotate
from nmni_fusion import kernels as K
from nmni_fusion.batch import estimate
from nmni_fusion.core import OrientationFilter

G = 9.81
RATE = 100.0


def spinning(n=20000, seed=1, step=(0.02, -0.015, 0.01), rest=500):
    """Rest (the NMNI calibration sees bias 0), then a 3-axis rotation with a gyro bias step."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / RATE
    t = np.arange(n) * dt
    w = np.zeros((n, 3))
    m = t >= rest * dt
    tt = t[m] - rest * dt
    w[m] = np.stack([0.5 * np.sin(0.3 * tt), 0.4 * np.sin(0.23 * tt + 1), 0.6 * np.sin(0.17 * tt)], axis=1)
    q = quat_integrate([1.0, 0.0, 0.0, 0.0], w, dt)
    acc = quat_rotate(quat_conj(q), np.array([0, 0, G])) + rng.normal(0, 0.05, (n, 3))
    gyr = w + rng.normal(0, 0.001, (n, 3))
    gyr[rest:] += np.array(step)
    return gyr, acc, q


def _incl_err_deg(qe, qr):
    """Inclination error (deg) per sample: angle between the estimated and the true vertical in the body."""
    ez = np.array([0.0, 0.0, 1.0])
    ve = quat_rotate(quat_conj(qe), ez)
    vr = quat_rotate(quat_conj(qr), ez)
    return np.degrees(np.arccos(np.clip(np.sum(ve * vr, axis=1), -1, 1)))


def test_in_motion_bias_estimate_converges_and_lowers_tilt_error():
    gyr, acc, q = spinning()
    kw = dict(
        algorithm="madgwick", nmni=True, variant="improved", beta=0.1, improved_bias_samples=200, improved_window=100
    )
    f = OrientationFilter(motion_bias_tau=20.0, **kw)
    for k in range(len(gyr)):
        f.update(gyr[k], acc[k], None, 1.0 / RATE)
    b = K.state_views(f.st).b_motion
    # the learnt in-motion bias approaches the bias step that appeared after the start-up calibration
    # (without the extension the residual would be the whole step: relative error 1)
    step = np.array([0.02, -0.015, 0.01])
    assert np.linalg.norm(b - step) < 0.3 * np.linalg.norm(step), b
    on = estimate(gyr, acc, rate=RATE, motion_bias_tau=20.0, **kw)
    off = estimate(gyr, acc, rate=RATE, motion_bias_tau=0.0, **kw)
    late = slice(len(gyr) // 2, None)
    e_on = _incl_err_deg(on[late], q[late]).mean()
    e_off = _incl_err_deg(off[late], q[late]).mean()
    assert e_on < 0.6 * e_off, (e_on, e_off)


@pytest.mark.parametrize("order", [1, 2])
def test_lowpass_orders_track_tilt_and_per_sample_equals_batch(order):
    gyr, acc, q = spinning(n=6000, step=(0.0, 0.0, 0.0))
    kw = dict(
        algorithm="mahony",
        nmni=True,
        variant="improved",
        acc_lowpass_order=order,
        improved_bias_samples=200,
        improved_window=100,
    )
    qb = estimate(gyr, acc, rate=RATE, **kw)
    f = OrientationFilter(**kw)
    qs = np.empty_like(qb)
    for k in range(len(gyr)):
        f.update(gyr[k], acc[k], None, 1.0 / RATE)
        qs[k] = f.q
    assert np.max(np.abs(qs - qb)) < 1e-9
    assert _incl_err_deg(qb[1000:], q[1000:]).mean() < 1.0


def test_butterworth_rejects_oscillating_linear_acceleration_better_than_first_order():
    """A 1 Hz linear acceleration of 2 m/s² on a sensor at rest: the 2nd-order low-pass (-40 dB/decade)
    leaves less tilt ripple than the first-order one with the same τ."""
    n = 6000
    t = np.arange(n) / RATE
    acc = np.tile([0.0, 0.0, G], (n, 1))
    acc[1000:, 0] += 2.0 * np.sin(2 * math.pi * 1.0 * t[1000:])
    gyr = np.zeros((n, 3))
    gyr[:, 0] = 1e-4 * np.random.default_rng(0).standard_normal(n)
    err = {}
    for order in (1, 2):
        qe = estimate(
            gyr, acc, rate=RATE, algorithm="mahony", nmni=False, variant="improved", acc_lowpass_order=order, kp=20.0
        )
        err[order] = np.max(_incl_err_deg(qe[3000:], np.tile([1.0, 0, 0, 0], (n - 3000, 1))))
    assert err[2] < 0.5 * err[1], err


@pytest.mark.parametrize("rate,beta", [(25.0, 0.02), (25.0, 0.4), (100.0, 0.4)])
def test_improved_madgwick_does_not_chatter_at_rest(rate, beta):
    """Madgwick's normalised gradient step turns by 2·atan(β·Δt) whatever the tilt error; towards the improved
    variant's smooth low-passed direction it would overshoot at rest every sample (madgwick_step_limit off).  With
    the step limit the tilt holds still at rest and stays on the true vertical."""
    rng = np.random.default_rng(3)
    n = int(40 * rate)
    g = np.array([0.3, -0.2, 0.93])
    g = G * g / np.linalg.norm(g)
    acc = g + rng.normal(0, 0.02, (n, 3))
    gyr = rng.normal(0, 0.002, (n, 3)) + np.array([0.004, -0.003, 0.002])
    truth_tilt = math.degrees(math.acos(g[2] / G))
    step_deg = math.degrees(2.0 * math.atan(beta / rate))

    def vertical(**kw):
        """The world vertical in the sensor frame over the last 15 s (at rest)."""
        q = estimate(gyr, acc, None, rate=rate, variant="improved", beta=beta, **kw)
        return quat_rotate(quat_conj(q), np.array([0.0, 0.0, 1.0]))[-int(15 * rate) :]

    def steps_deg(v):
        """Angle (deg) the estimated vertical turns from each sample to the next."""
        return np.degrees(np.arccos(np.clip(np.sum(v[1:] * v[:-1], axis=1), -1.0, 1.0)))

    on, off = vertical(), vertical(madgwick_step_limit=False)
    assert np.all(np.isfinite(on))
    # without the limit: about one step of chatter per sample (the defect this setting removes)
    assert np.mean(steps_deg(off)) > 0.5 * step_deg
    # with it: the vertical moves by the low-passed noise only (< 0.005 deg per sample) and sits on the truth
    assert np.mean(steps_deg(on)) < 0.005
    tilt = np.degrees(np.arccos(np.clip(on[:, 2], -1.0, 1.0)))
    assert abs(np.mean(tilt) - truth_tilt) < 0.1
