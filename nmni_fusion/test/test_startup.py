"""Start-up: no filter holds its output for a calibration.

* From the first valid sample every filter integrates the gyro (powered up while turning, it follows the turn).
* The start-up bias is adopted at the first real rest, whenever it comes (after a motion; not during a slow
  rotation, which the accelerometer shows), and gating begins only then.
* The thesis' start-up (rest assumed at power-up) stays available: its calibration samples are output as zero rate.
* Held (repeated) gyro samples are not new information: they neither fill the calibration window nor change the
  threshold (the noise estimate); they are counted.
* N and n are durations: the same windows in seconds at any rate.
* A stored bias is used from the first sample (batch ``bias=``; per-sample ``OrientationFilter(bias=...)``).
Scenes are generated here with an exact strapdown truth (imu_driver.common.quaternion).
"""

import math

import numpy as np
import pytest

from imu_driver.common.quaternion import quat_conj, quat_integrate, quat_mul, quat_rotate
from nmni_fusion.batch import estimate_full
from nmni_fusion.core import OrientationFilter, make_config
from nmni_fusion.params import THESIS_STARTUP, THESIS_STARTUP_IMPROVED, ImprovedParams

RATE = 100.0
BIAS = np.array([0.01, -0.015, 0.02])  # rad/s
VARIANTS = [
    (a, v)
    for a in ("madgwick", "mahony", "complementary", "kalman")
    for v in ("thesis", "improved")
    if not (v == "improved" and a in ("complementary", "kalman"))
]


def _scene(rates, seconds, seed=0, gyr_noise=0.002, acc_noise=0.03):
    """Strapdown scene: body rates ``rates(t)`` (rad/s, (M, 3)) from t = 0, exact orientation, gyro = rate + BIAS +
    noise, acc = specific force + noise."""
    rng = np.random.default_rng(seed)
    n = int(seconds * RATE)
    t = np.arange(n) / RATE
    w = rates(t)
    q = quat_integrate([1.0, 0.0, 0.0, 0.0], w, 1.0 / RATE)
    acc = quat_rotate(quat_conj(q), np.array([0.0, 0.0, 9.81])) + rng.normal(0, acc_noise, (n, 3))
    gyr = w + BIAS + rng.normal(0, gyr_noise, (n, 3))
    return t, gyr, acc, q


def _angle_deg(qa, qb):
    d = quat_mul(qa, quat_conj(qb))
    return np.degrees(2 * np.arccos(np.clip(np.abs(d[..., 0]), 0, 1)))


def _incl_deg(qa, qb):
    up = np.array([0.0, 0.0, 1.0])
    va, vb = quat_rotate(quat_conj(qa), up), quat_rotate(quat_conj(qb), up)
    return np.degrees(np.arccos(np.clip(np.sum(va * vb, axis=-1), -1, 1)))


def _calibrated_per_sample(f, gyr, acc, mag=None):
    """Run ``f`` sample by sample; per sample, whether a bias has been adopted at a rest."""
    cal = []
    for i in range(len(gyr)):
        f.update(gyr[i], acc[i], None if mag is None else mag[i], dt=1.0 / RATE)
        cal.append(f.bias_calibrated)
    return np.array(cal)


def _tilt_then_rest(t):
    """Turning about x at 40 deg/s for 3 s (0.5 s ramps), then at rest."""
    w = np.zeros((t.size, 3))
    w[:, 0] = np.radians(40.0) * np.clip(np.minimum(t / 0.5, (3.0 - t) / 0.5), 0, 1)
    return w


@pytest.mark.parametrize("algorithm, variant", VARIANTS)
def test_every_filter_integrates_from_the_first_sample(algorithm, variant):
    """Powered up while turning at 40 deg/s: within the turn the estimate follows it (the thesis start-up, which
    outputs zero rate while it calibrates, does not)."""
    t, gyr, acc, q_true = _scene(_tilt_then_rest, 8.0)
    r = estimate_full(gyr, acc, rate=RATE, algorithm=algorithm, nmni=True, variant=variant)
    assert np.all(np.isfinite(r["q"]))
    turn = (t > 1.0) & (t < 3.0)
    err = _angle_deg(r["q"][turn], q_true[turn])
    # 40 deg/s held at zero for 1-3 s would be 30-110 deg off; integrating, only the (not yet known) bias and the
    # correction lag remain
    assert np.max(err) < 6.0, (algorithm, variant, np.max(err))
    if (algorithm, variant) not in (("kalman", "thesis"), ("madgwick", "thesis")):
        # (the thesis' Kalman noises, and Madgwick's β = 0.40 rad/s with its general-form gradient, which moves
        # the attitude at 23 deg/s whatever the error, weight the accelerometer so much that they barely need the
        # gyro on this scene; the others lag a held-at-zero rate by degrees)
        thesis = estimate_full(
            gyr,
            acc,
            rate=RATE,
            algorithm=algorithm,
            nmni=True,
            variant=variant,
            **(THESIS_STARTUP_IMPROVED if variant == "improved" else THESIS_STARTUP),
        )
        assert np.max(_angle_deg(thesis["q"][turn], q_true[turn])) > 2 * np.max(err)


@pytest.mark.parametrize("algorithm, variant", VARIANTS)
def test_bias_adopted_at_the_first_rest_after_a_motion(algorithm, variant):
    t, gyr, acc, q_true = _scene(_tilt_then_rest, 12.0)
    f = OrientationFilter(algorithm, True, variant=variant)
    calibrated = np.zeros(t.size, bool)
    for i in range(t.size):
        f.update(gyr[i], acc[i], dt=1.0 / RATE)
        calibrated[i] = f.bias_calibrated
    first = int(np.argmax(calibrated))
    assert calibrated[-1] and not calibrated[t < 3.0].any()
    n_bias = f.config.n_bias
    # adopted one full window after the motion ended (3 s), not later than two
    assert 3.0 + n_bias / RATE - 0.05 <= t[first] <= 3.0 + 2 * n_bias / RATE + 0.2, t[first]
    np.testing.assert_allclose(f.bias, BIAS, atol=0.002)
    assert not f.calibrating  # gating has begun (a threshold exists)
    assert np.all(f.threshold > 0)
    # at the end of the rest the inclination agrees with the truth again (6D: the heading drifted while the bias
    # was unknown, and nothing observes it)
    assert _incl_deg(np.array([f.q]), q_true[-1:])[0] < 1.0


def test_slow_rotation_at_power_up_is_not_taken_for_a_rest():
    """5 deg/s about x from power-up for 6 s: the gyro alone looks steady, the accelerometer turns (30 deg): no
    bias is adopted while turning, the turn is integrated; the bias comes at the rest after it."""

    def slow(t):
        w = np.zeros((t.size, 3))
        w[:, 0] = np.radians(5.0) * (t < 6.0)
        return w

    t, gyr, acc, q_true = _scene(slow, 12.0, gyr_noise=0.001)
    f = OrientationFilter("mahony", True, variant="improved")
    cal = _calibrated_per_sample(f, gyr, acc)
    assert not cal[t < 6.0].any() and cal[-1]
    np.testing.assert_allclose(f.bias, BIAS, atol=0.002)


def test_thesis_startup_outputs_zero_rate_while_calibrating():
    t, gyr, acc, _ = _scene(_tilt_then_rest, 3.0)
    f = OrientationFilter("madgwick", True, **THESIS_STARTUP)
    assert f.config.n_bias == 100 and f.config.n_window == 10
    for i in range(50):
        f.update(gyr[i], acc[i], dt=1.0 / RATE)
        assert np.all(f.gated_rate == 0.0)
    g = OrientationFilter("madgwick", True)
    for i in range(50):
        g.update(gyr[i], acc[i], dt=1.0 / RATE)
    np.testing.assert_allclose(g.gated_rate, gyr[49], atol=1e-12)  # first rest: raw rate minus bias 0
    assert not g.bias_calibrated


def _rest(seconds, rate, seed):
    rng = np.random.default_rng(seed)
    n = int(seconds * rate)
    gyr = BIAS + rng.normal(0, 0.002, (n, 3))
    acc = np.array([0.0, 0.0, 9.81]) + rng.normal(0, 0.03, (n, 3))
    return gyr, acc


def test_held_samples_do_not_fill_the_window_or_shrink_the_noise_estimate():
    """The same rest samples, once as they are and once each read twice (a sensor that updates at half the read
    rate): the held copies are counted, the calibration needs twice the reads, and bias and threshold are
    the same."""
    gyr, acc = _rest(6.0, RATE, 3)
    kw = dict(nmni_bias_samples=200, nmni_window=40)
    a = estimate_full(gyr, acc, rate=RATE, algorithm="madgwick", **kw)
    held_g = np.repeat(gyr, 2, axis=0)
    held_a = np.repeat(acc, 2, axis=0)
    b = estimate_full(held_g, held_a, rate=2 * RATE, algorithm="madgwick", **kw)
    assert b["held_samples"] == gyr.shape[0] and a["held_samples"] == 0
    np.testing.assert_allclose(b["bias"], a["bias"], atol=1e-12)
    np.testing.assert_allclose(b["threshold"], a["threshold"], atol=1e-12)
    f = OrientationFilter("madgwick", True, **kw)
    for i in range(2 * 239):  # 239 new samples: one short of N + n = 240
        f.update(held_g[i], held_a[i], dt=0.5 / RATE)
    assert f.calibrating
    f.update(held_g[478], held_a[478], dt=0.5 / RATE)
    assert not f.calibrating and f.held_samples == 239


@pytest.mark.parametrize("hold", [1, 2, 4])
@pytest.mark.parametrize("variant", ["thesis", "improved"])
def test_a_window_set_in_seconds_spans_its_duration_with_held_samples(variant, hold):
    """A gyro that updates every ``hold`` reads: a window set in seconds (the default) fills in its duration with
    only the new samples in it, so the start-up takes N + n reads' worth of time at any update rate (with a hold of
    2 it would take twice as long if held reads did not count, and a 1.5 s rest at power-up would be missed); the
    bias is still the mean of the new samples only."""
    gyr_new, acc = _rest(6.0, RATE, 5)
    idx = (np.arange(gyr_new.shape[0]) // hold) * hold
    gyr = gyr_new[idx]
    kw = {} if variant == "thesis" else dict(variant="improved")
    f = OrientationFilter("mahony", True, **kw)
    reads = None
    for i in range(gyr.shape[0]):
        f.update(gyr[i], acc[i], dt=1.0 / RATE)
        if not f.calibrating:
            reads = i + 1
            break
    expect = f.config.n_bias + f.config.n_window  # the windows' duration in reads
    assert reads is not None and abs(reads - expect) <= hold, (reads, expect)
    assert f.held_samples == reads - len(np.unique(idx[:reads]))
    new = np.unique(idx[:reads])
    n_b = int(np.searchsorted(new, f.config.n_bias - 1, side="right"))  # new samples within the bias duration
    np.testing.assert_allclose(f.bias, gyr_new[new[:n_b]].mean(axis=0), atol=2e-3 / math.sqrt(n_b) * 4)
    np.testing.assert_allclose(f.bias, BIAS, atol=3e-3)


def test_held_read_does_not_confirm_a_motion_onset():
    """Improved onset confirmation: one gyro sample above the threshold at rest is held back; a held repeat of it
    is the same sample and confirms nothing, so the next still sample drops it: the orientation ends where it
    ends after the lone spike.  Two different (new) moving samples confirm the onset and turn it."""
    gyr, acc = _rest(3.0, RATE, 7)
    spike = BIAS + np.array([0.0, 0.0, 0.2])  # 11 deg/s on z for one sample: far above the rest threshold
    spike2 = spike + np.array([0.0, 0.0, 1e-4])

    def turn(samples):
        f = OrientationFilter("mahony", True, variant="improved")
        for i in range(gyr.shape[0]):
            f.update(gyr[i], acc[i], dt=1.0 / RATE)
        assert not f.calibrating
        q0 = f.q.copy()
        for g in samples:
            f.update(g, acc[0], dt=1.0 / RATE)
        return math.degrees(2 * math.acos(min(1.0, abs(float(np.dot(f.q, q0))))))

    rest = [gyr[0], gyr[1], gyr[2]]
    lone = turn([spike, gyr[3]] + rest)
    held = turn([spike, spike] + rest)
    confirmed = turn([spike, spike2] + rest)
    assert abs(held - lone) < 1e-3, (held, lone)
    assert confirmed > lone + 0.15, (confirmed, lone)  # 2 x 0.2 rad/s x 10 ms = 0.23 deg


@pytest.mark.parametrize("rate", [25.0, 119.0, 1000.0])
def test_windows_are_durations(rate):
    cfg = make_config("madgwick", True, rate=rate)
    assert cfg.n_bias == max(1, round(0.84 * rate)) and cfg.n_window == max(1, round(0.084 * rate))
    imp = make_config("mahony", True, rate=rate, variant="improved")
    ip = ImprovedParams()
    assert (ip.improved_bias_time, ip.improved_window_time) == (1.0, 0.3)
    assert imp.n_bias == max(1, round(1.0 * rate)) and imp.n_window == max(1, round(0.3 * rate))
    # the per-sample filter resolves them from the first Δt
    f = OrientationFilter("mahony", True, variant="improved")
    f.update([0.0, 0.0, 0.0], [0.0, 0.0, 9.81], dt=1.0 / rate)
    assert f.config.n_bias == imp.n_bias
    # the thesis counts stay available
    th = make_config("madgwick", True, rate=rate, **THESIS_STARTUP)
    assert (th.n_bias, th.n_window) == (100, 10)


def test_stored_bias_is_used_from_the_first_sample():
    """Powered up in motion with a known bias: starting from the stored bias tracks better than from 0 until a
    rest; both agree once the rest has given the bias."""
    t, gyr, acc, q_true = _scene(_tilt_then_rest, 10.0)
    kw = dict(algorithm="mahony", variant="improved")
    zero = estimate_full(gyr, acc, rate=RATE, **kw)
    stored = estimate_full(gyr, acc, rate=RATE, bias=BIAS, **kw)
    turn = t < 3.0
    e0 = _angle_deg(zero["q"][turn], q_true[turn])
    e1 = _angle_deg(stored["q"][turn], q_true[turn])
    assert np.sqrt(np.mean(e1**2)) < 0.7 * np.sqrt(np.mean(e0**2))
    np.testing.assert_allclose(stored["bias"], zero["bias"], atol=1e-9)
    with pytest.raises(ValueError, match="bias"):
        estimate_full(gyr, acc, rate=RATE, bias=[math.nan, 0, 0], **kw)


def _tilts_then_yaw_then_rest(t):
    """20 s of tilting about x and y (whole periods: level again at 20 s), 3 s of turning about the vertical at
    20 deg/s (a robot turning on the spot), then at rest."""
    w = np.zeros((t.size, 3))
    m = t < 20.0
    w[m, 0] = 0.6 * np.sin(2 * np.pi * t[m] / 5.0)
    w[m, 1] = 0.5 * np.sin(2 * np.pi * t[m] / 4.0)
    w[(t >= 20.0) & (t < 23.0), 2] = np.radians(20.0)
    return w


@pytest.mark.parametrize("algorithm", ["madgwick", "mahony"])
def test_steady_turn_after_a_motion_is_not_taken_for_a_rest(algorithm):
    """6D: a steady turn about the vertical changes neither the gyro nor the accelerometer; after 20 s in motion the
    improved variant's own in-motion bias estimate shows that a 20 deg/s "bias" is no rest: no bias is adopted
    while turning (before, the turn rate was adopted as the bias), the true one at the rest after it."""
    t, gyr, acc, _ = _scene(_tilts_then_yaw_then_rest, 30.0)
    f = OrientationFilter(algorithm, True, variant="improved")
    cal = _calibrated_per_sample(f, gyr, acc)
    assert not cal[t < 23.0].any() and cal[-1]
    np.testing.assert_allclose(f.bias, BIAS, atol=0.003)


def test_9d_steady_turn_at_power_up_is_not_taken_for_a_rest():
    """9D: turning about the vertical at 15 deg/s from power-up for 4 s: the magnetometer direction turns, so no bias
    is adopted while turning (in 6D, at power-up, nothing can tell such a turn from a bias); the true bias at the
    rest after it."""

    def turn(t):
        w = np.zeros((t.size, 3))
        w[:, 2] = np.radians(15.0) * (t < 4.0)
        return w

    t, gyr, acc, q_true = _scene(turn, 10.0)
    rng = np.random.default_rng(1)
    mag = quat_rotate(quat_conj(q_true), np.array([0.0, 20.0, -40.0])) + rng.normal(0, 0.5, (t.size, 3))
    f = OrientationFilter("madgwick", True, variant="improved", beta=0.02)
    cal = _calibrated_per_sample(f, gyr, acc, mag)
    assert not cal[t < 4.0].any() and cal[-1]
    np.testing.assert_allclose(f.bias, BIAS, atol=0.003)


def test_in_motion_bias_is_read_through_the_low_passed_rotation():
    """Started in motion, turning continuously (no rest): the correction acts on the strapdown-frame specific force
    low-passed over τ, so it sees the bias through the rotation low-passed the same way.  Mapping it back through
    that rotation (the default) learns the bias faster than through the current one (measured after 120 s:
    0.34 against 0.61 deg/s of the 1.54 deg/s bias left)."""
    from nmni_fusion import kernels as K

    def rates(t):
        return 0.3 * np.stack([1.2 * np.sin(0.5 * t), 0.9 * np.sin(0.37 * t + 1), 1.5 * np.sin(0.23 * t + 2)], 1)

    t, gyr, acc, _ = _scene(rates, 120.0, seed=2)
    err = {}
    for lp in (True, False):
        f = OrientationFilter("madgwick", True, variant="improved", beta=0.02, motion_bias_lp_rotation=lp)
        sv = K.state_views(f.st)
        for i in range(t.size):
            f.update(gyr[i], acc[i], dt=1.0 / RATE)
        err[lp] = math.degrees(np.linalg.norm(sv.b_motion + f.bias - BIAS))
    assert err[True] < 0.6 * math.degrees(np.linalg.norm(BIAS)) and err[True] < 0.8 * err[False], err


@pytest.mark.parametrize("variant", ["nmni_madgwick_improved", "nmni_mahony_improved"])
def test_specific_force_average_restarts_at_the_first_rest(variant):
    """Improved, a start in motion: the strapdown drifted with the unknown bias (BIAS, ~1.5 deg/s) while the
    specific force was averaged and low-passed in its frame.  At the first rest the bias is adopted and the
    start-up average restarts there (adopt_reaverage): the inclination over the rest is at the accelerometer's
    noise level at once, against the low-pass' slow settling of the tilt it carried without the restart."""
    t, gyr, acc, q_true = _scene(_tilt_then_rest, 12.0, seed=4)
    from nmni_fusion.batch import VARIANTS as NAMED

    kw = {n: k for n, k, _, _ in NAMED}[variant]  # the named variants (β = 0.1; Kp = 3)
    on = estimate_full(gyr, acc, None, rate=RATE, **kw)
    off = estimate_full(gyr, acc, None, rate=RATE, **kw, adopt_reaverage=False)
    assert on["bias_calibrated"] and off["bias_calibrated"]
    rest = t >= 5.0  # the bias is adopted one window (1 s) after the motion ends (3 s); the rest after it
    e_on = float(np.sqrt(np.mean(_incl_deg(on["q"][rest], q_true[rest]) ** 2)))
    e_off = float(np.sqrt(np.mean(_incl_deg(off["q"][rest], q_true[rest]) ** 2)))
    assert e_on < 0.1, e_on
    assert e_on < 0.5 * e_off, (e_on, e_off)
