"""Core of nmni_fusion on synthetic signals: NMNI rules, per-sample == batch, frames, 9D heading, TF
inversion, parameter validation, bad input."""

import math
import os

import numpy as np
import pytest

from imu_driver.common.quaternion import (
    convert_world_frame,
    quat_angle,
    quat_conj,
    quat_from_rpy,
    quat_integrate,
    quat_mul,
    quat_rotate,
    world_frame_quat,
)
from nmni_fusion.batch import estimate, estimate_full
from nmni_fusion.core import OrientationFilter, make_config, tf_rotation
from nmni_fusion.params import ALGORITHMS, THESIS_STARTUP, NmniParams

G = 9.81
RATE = 100.0


def rotating(n=3000, seed=0, bias=(0.01, -0.02, 0.015), rest=300):
    """Rest, then a smooth 3-axis rotation; returns gyr, acc, mag (body), true q (ENU)."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / RATE
    t = np.arange(n) * dt
    w = np.zeros((n, 3))
    m = t >= rest * dt
    tt = t[m] - rest * dt
    w[m] = np.stack([0.6 * np.sin(0.7 * tt), 0.5 * np.sin(1.1 * tt + 1), 0.8 * np.sin(0.4 * tt)], axis=1)
    q = quat_integrate(quat_from_rpy(0.1, -0.05, 0.3), w, dt)
    acc = quat_rotate(quat_conj(q), np.array([0, 0, G])) + rng.normal(0, 0.02, (n, 3))
    b_enu = np.array([0.0, 20.0, -40.0])
    mag = quat_rotate(quat_conj(q), b_enu) + rng.normal(0, 0.2, (n, 3))
    gyr = w + np.array(bias) + rng.normal(0, 0.002, (n, 3))
    return gyr, acc, mag, q


@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("nmni", [False, True])
@pytest.mark.parametrize("nine", [False, True])
def test_per_sample_equals_batch(algorithm, nmni, nine):
    gyr, acc, mag, _ = rotating(n=1200)
    gyr[500] = np.nan  # a skipped sample on both paths
    acc[600] = 0.0  # a gyro-only sample
    params = (
        {"variant": "improved", "rest_bias_tau": 2.0, "improved_bias_samples": 100, "improved_window": 10}
        if nmni
        else {}
    )
    qb = estimate(gyr, acc, mag if nine else None, rate=RATE, algorithm=algorithm, nmni=nmni, **params)
    f = OrientationFilter(algorithm, nmni, **params)
    qs = np.empty_like(qb)
    for k in range(len(gyr)):
        f.update(gyr[k], acc[k], mag[k] if nine else None, 1.0 / RATE)
        qs[k] = f.q
    assert np.max(np.abs(qs - qb)) < 1e-9


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_tracks_rotation_6d_and_9d(algorithm):
    gyr, acc, mag, q = rotating(n=4000)
    gains = {
        "madgwick": {"beta": 0.05},
        "mahony": {"kp": 0.5, "ki": 0.0},
        "complementary": {"alpha": 0.98},
        "kalman": {"Q_acc": 0.001, "Q_bias": 0.0003, "R": 0.03},
    }[algorithm]
    q9 = estimate(gyr, acc, mag, rate=RATE, algorithm=algorithm, nmni=True, **gains)
    err9 = np.degrees(quat_angle(quat_mul(q9, quat_conj(q))))
    assert np.sqrt(np.mean(err9[500:] ** 2)) < 3.0, algorithm
    q6 = estimate(gyr, acc, None, rate=RATE, algorithm=algorithm, nmni=True, **gains)
    e = quat_mul(q6, quat_conj(q))
    incl = np.degrees(2 * np.arccos(np.clip(np.sqrt(e[:, 0] ** 2 + e[:, 3] ** 2), 0, 1)))
    assert np.sqrt(np.mean(incl[500:] ** 2)) < 3.0, algorithm


def test_nine_d_initial_heading_from_mag():
    _, acc, mag, q = rotating(n=50)
    out = estimate(np.zeros((50, 3)), acc, mag, rate=RATE, algorithm="madgwick", nmni=False)
    assert np.degrees(quat_angle(quat_mul(out[0], quat_conj(q[0])))) < 1.5


def test_nmni_rules_bias_threshold_gating_renovation():
    N, n = 100, 10
    ars = math.radians(0.00875)
    rng = np.random.default_rng(1)
    bias = np.array([0.01, -0.02, 0.03])
    gyr = np.tile(bias, (400, 1)) + rng.normal(0, 0.001, (400, 3))
    acc = np.tile([0.0, 0.0, G], (400, 1))
    f = OrientationFilter("madgwick", True, **THESIS_STARTUP)  # the thesis' start-up: N, n samples at power-up
    for k in range(N + n):
        f.update(gyr[k], acc[k], dt=0.01)
        assert np.all(f.gated_rate == 0.0)
    assert np.allclose(f.bias, gyr[:N].mean(axis=0), atol=1e-15)
    th = np.max(np.abs(gyr[N : N + n] - gyr[:N].mean(axis=0)), axis=0)
    assert np.allclose(f.threshold, th, atol=1e-15)
    # below the threshold -> 0; slightly above (< ARS) -> 0 and the threshold renovates; well above -> passes
    b = f.bias
    f.update(b + 0.5 * th, acc[0], dt=0.01)
    assert np.all(f.gated_rate == 0.0) and np.all(f.stationary)
    up = th + 0.5 * ars
    f.update(b + up, acc[0], dt=0.01)
    assert np.all(f.gated_rate == 0.0)
    assert np.allclose(f.threshold, up)
    big = np.array([0.3, -0.2, 0.1])
    f.update(b + big, acc[0], dt=0.01)
    assert np.allclose(f.gated_rate, big) and not np.any(f.stationary)
    assert np.allclose(f.threshold, up)  # moving samples do not renovate
    # memory is bounded: the sample store is exactly N + W rows per axis
    assert f.buf.shape == (N + n, 3)


def test_restart_calibration_learns_new_bias():
    f = OrientationFilter("mahony", True, **THESIS_STARTUP)
    acc = np.array([0.0, 0.0, G])
    rng = np.random.default_rng(3)  # sensor noise: an exactly repeated sample is a held one, not new data
    for _ in range(200):
        f.update(np.array([0.01, 0.0, 0.0]) + rng.normal(0, 1e-4, 3), acc, dt=0.01)
    f.restart_calibration()
    assert f.calibrating
    for _ in range(120):
        f.update(np.array([0.05, 0.0, 0.0]) + rng.normal(0, 1e-4, 3), acc, dt=0.01)
    assert not f.calibrating
    assert abs(f.bias[0] - 0.05) < 1e-4


def test_world_frames_are_consistent_rotations():
    gyr, acc, mag, _ = rotating(n=800)
    for nine in (None, mag):
        enu = estimate(gyr, acc, nine, rate=RATE, world_frame="ENU")
        for frame in ("NED", "NWU"):
            other = estimate(gyr, acc, nine, rate=RATE, world_frame=frame)
            assert np.allclose(other, convert_world_frame(enu, frame), atol=1e-12)
            # a world-fixed vector: ENU up is NED down, ENU north is NWU +x
            v_s = np.array([0.3, -0.4, 0.8])
            v_enu = quat_rotate(enu[-1], v_s)
            v_f = quat_rotate(other[-1], v_s)
            assert np.allclose(quat_rotate(world_frame_quat(frame), v_enu), v_f, atol=1e-12)
    ned = estimate(gyr, acc, rate=RATE, world_frame="NED")
    up_ned = quat_rotate(quat_conj(ned[0]), np.array([0, 0, -1.0]))  # world up in the sensor frame
    assert np.allclose(up_ned, acc[0] / np.linalg.norm(acc[0]), atol=1e-3)


def test_tf_reverse_is_the_inverse():
    q = quat_from_rpy(0.3, -0.2, 1.1)
    fwd = tf_rotation(q)
    rev = tf_rotation(q, reverse=True)
    v = np.array([1.0, 2.0, 3.0])
    assert np.allclose(quat_rotate(rev, quat_rotate(fwd, v)), v)
    assert np.allclose(quat_mul(fwd, rev), [1, 0, 0, 0])
    assert np.allclose(fwd, q)


def test_parameter_validation_names_the_parameter():
    g = np.zeros((10, 3))
    a = np.tile([0, 0, G], (10, 1))
    with pytest.raises(ValueError, match="'betta'"):
        estimate(g, a, rate=RATE, betta=0.1)
    with pytest.raises(ValueError, match="'beta'"):
        estimate(g, a, rate=RATE, beta=-1.0)
    with pytest.raises(ValueError, match="'beta'"):
        estimate(g, a, rate=RATE, algorithm="mahony", beta=0.1)
    with pytest.raises(ValueError, match="'algorithm'"):
        estimate(g, a, rate=RATE, algorithm="ekf")
    with pytest.raises(ValueError, match="'world_frame'"):
        estimate(g, a, rate=RATE, world_frame="XYZ")
    with pytest.raises(ValueError, match="'nmni_window'"):
        estimate(g, a, rate=RATE, nmni_window=-1)
    with pytest.raises(ValueError, match="'rate'"):
        estimate(g, a, rate=None)
    with pytest.raises(ValueError):
        estimate(g[:, :2], a, rate=RATE)


def test_bad_samples_never_give_nan():
    gyr, acc, mag, _ = rotating(n=400)
    gyr[100] = [np.inf, 0, 0]
    acc[150] = [np.nan, 0, 0]
    acc[200] = 0.0
    mag[250] = 0.0
    mag[260] = np.nan
    out = estimate_full(gyr, acc, mag, rate=RATE)
    assert np.all(np.isfinite(out["q"]))
    assert out["status"][100] == 2 and out["status"][150] == 2 and out["status"][200] == 1
    assert np.array_equal(out["q"][100], out["q"][99])
    assert np.allclose(np.linalg.norm(out["q"], axis=1), 1.0)


def test_improved_rest_bias_reestimation_follows_bias_change():
    rng = np.random.default_rng(3)
    n = 3000
    gyr = rng.normal(0, 0.001, (n, 3)) + 0.01
    gyr[1000:] += 0.0004  # slow bias change after calibration, hidden in the noise
    acc = np.tile([0.0, 0.0, G], (n, 1))
    thesis = estimate_full(gyr, acc, rate=RATE, nmni=True)
    improved = estimate_full(
        gyr,
        acc,
        rate=RATE,
        nmni=True,
        variant="improved",
        rest_bias_tau=2.0,
        improved_bias_samples=0,
        improved_window=0,
    )
    assert abs(improved["bias"][2] - 0.0104) < 3e-4
    assert abs(thesis["bias"][2] - 0.01) < 3e-4  # the thesis learns the bias only at start-up


def test_config_file_matches_spec():
    from nmni_fusion.node import all_specs, config_yaml

    path = os.path.join(os.path.dirname(__file__), "..", "config", "nmni_fusion.yaml")
    with open(path) as fh:
        assert fh.read() == config_yaml()
    names = [n for s in all_specs() for n in s.names()]
    assert len(names) == len(set(names))
    assert (
        NmniParams().nmni_bias_time == 0.84
        and NmniParams().nmni_window_time == 0.084
        and make_config().record.beta == 0.40
    )


@pytest.mark.parametrize("variant", ["thesis", "improved"])
@pytest.mark.parametrize("nine", [False, True])
def test_first_sample_without_dt_runs_again_once_the_rate_is_known(variant, nine):
    """A node's first sample has no Δt, so windows set in seconds cannot be resolved yet: it runs with NMNI off, is
    kept, and runs again once the second sample gives the rate.  The per-sample filter then equals the batch
    engine (which knows the rate from the start) on every sample, also with a stored bias."""
    from nmni_fusion.batch import estimate_full

    rng = np.random.default_rng(11)
    rate = 100.0
    n = 400
    gyr = np.array([0.01, -0.02, 0.015]) + rng.normal(0, 0.002, (n, 3))
    gyr[250:] += [0.3, -0.2, 0.4]  # a motion after the start-up rest
    acc = np.array([0.3, -0.2, 9.8]) + rng.normal(0, 0.03, (n, 3))
    mag = np.array([20.0, 0.0, -40.0]) + rng.normal(0, 0.3, (n, 3)) if nine else None
    for bias in (None, [0.005, -0.01, 0.012]):
        kw = {} if variant == "thesis" else dict(variant="improved")
        ref = estimate_full(gyr, acc, mag, rate, "madgwick", True, bias=bias, **kw)
        f = OrientationFilter("madgwick", True, bias=bias, **kw)
        q = np.empty((n, 4))
        for i in range(n):
            f.update(gyr[i], acc[i], None if mag is None else mag[i], dt=0.0 if i == 0 else 1.0 / rate)
            q[i] = f.q
        sign = np.sign(np.sum(q * ref["q"], axis=1))[:, None]
        # (the same kernels on one machine; without the re-run the two differ by ~1e-3)
        np.testing.assert_allclose(q, sign * ref["q"], atol=1e-9)
        np.testing.assert_allclose(f.bias, ref["bias"], atol=1e-12)


def test_variant_kwargs_names_every_variant_and_refuses_an_unknown_one():
    from nmni_fusion.batch import VARIANTS, variant_kwargs

    for name, kw, _, _ in VARIANTS:
        got = variant_kwargs(name)
        assert got == kw and got is not kw  # a copy: a caller's change cannot reach the table
    with pytest.raises(KeyError, match="no variant named 'nope'"):
        variant_kwargs("nope")
