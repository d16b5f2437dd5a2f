"""Offline forward-backward smoother: equals its definition (module docstring of nmni_fusion.smoother) on a
synthetic case, beats the causal filter against ground truth, and handles bad input."""
import numpy as np
import pytest

from imu_driver.common.params import ParamError
from imu_driver.common.quaternion import quat_conj, quat_from_axis_angle, quat_integrate, quat_mul, quat_rotate
from nmni_fusion.batch import estimate
from nmni_fusion.smoother import advance, reverse_gyr, smooth, smooth_full

G = 9.81
RATE = 100.0
KW = dict(algorithm="madgwick", nmni=True, variant="improved", beta=0.05, improved_bias_samples=200,
          improved_window=100, output_lead=0.0)


def motion(n=9000, seed=3, bias=(0.01, -0.008, 0.006), rest=500, mag=False):
    """Rest, 3-axis rotation with a gyro bias step after the start-up calibration, final rest.  The truth
    integrates ω[k-1] over [k-1, k] (quat_integrate), i.e. one sample ahead of the kernels' convention."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / RATE
    t = np.arange(n) * dt
    w = np.zeros((n, 3))
    mv = (t >= rest * dt) & (t < (n - rest) * dt)
    tt = t[mv] - rest * dt
    w[mv] = np.stack([0.8 * np.sin(0.9 * tt), 0.6 * np.sin(0.7 * tt + 1), 0.9 * np.sin(0.5 * tt)], axis=1)
    q = quat_integrate([1.0, 0.0, 0.0, 0.0], w, dt)
    lin = np.zeros((n, 3))
    lin[mv] = 1.5 * np.stack([np.sin(2.1 * tt), np.cos(1.7 * tt), 0 * tt], axis=1)  # world-frame linear acc
    acc = quat_rotate(quat_conj(q), np.array([0, 0, G]) + lin) + rng.normal(0, 0.05, (n, 3))
    gyr = w + rng.normal(0, 0.002, (n, 3))
    gyr[rest:] += np.array(bias)
    m = quat_rotate(quat_conj(q), np.array([0.0, 20.0, -40.0])) + rng.normal(0, 0.3, (n, 3)) if mag else None
    return gyr, acc, m, q


def _incl_deg(qe, qr):
    ez = np.array([0.0, 0.0, 1.0])
    ve = quat_rotate(quat_conj(qe), ez)
    vr = quat_rotate(quat_conj(qr), ez)
    return np.degrees(np.arccos(np.clip(np.sum(ve * vr, axis=1), -1, 1)))


def _definition(gyr, acc, mag, a, kw):
    """The smoother written out from its docstring with independent code."""
    n = len(gyr)
    k, f = int(np.floor(a)), a - np.floor(a)
    g2 = np.empty_like(gyr)
    for i in range(n):
        lo, hi = min(i + k, n - 1), min(i + k + 1, n - 1)
        # the same arithmetic as the module (bit-identical: an NMNI gate decision can flip on one ulp)
        g2[i] = gyr[lo] if f == 0.0 or lo == n - 1 else gyr[lo] * (1.0 - f) + gyr[hi] * f
    kw = dict(kw, mag_tau_clean=kw.get("mag_tau_clean", 0.0))   # the docstring: one heading time constant
    qf = estimate(g2, acc, mag, RATE, **kw)
    grev = np.empty_like(g2)
    grev[0] = -g2[n - 1]
    for j in range(1, n):
        grev[j] = -g2[n - j]
    qb = estimate(grev, acc[::-1].copy(), None if mag is None else mag[::-1].copy(), RATE, **kw)[::-1]
    if mag is None:
        d = quat_mul(qf, quat_conj(qb))
        d *= np.where(d[:, 0] < 0, -1.0, 1.0)[:, None]
        h = 2 * np.arctan2(d[:, 3], d[:, 0])
        off = np.arctan2(np.sin(h).sum(), np.cos(h).sum())
        qb = quat_mul(quat_from_axis_angle(np.array([0, 0, 1.0]), np.array(off)), qb)
    out = np.empty_like(qf)
    for i in range(n):
        s = 1.0 if np.dot(qf[i], qb[i]) >= 0 else -1.0
        v = qf[i] + s * qb[i]
        out[i] = v / np.linalg.norm(v)
    return out


@pytest.mark.parametrize("a,use_mag", [(0.0, False), (0.5, False), (0.75, True)])
def test_smoother_equals_its_definition(a, use_mag):
    gyr, acc, mag, _ = motion(n=4000, mag=use_mag)
    q = smooth(gyr, acc, mag, RATE, gyr_advance=a, **KW)
    ref = _definition(gyr, acc, mag, a, KW)
    assert q.shape == ref.shape and np.all(np.isfinite(q))
    # the same kernels on the same inputs: agreement to rounding of the (independent) pre/post-processing
    assert np.max(np.abs(q - ref)) < 1e-9


def test_reverse_and_advance_helpers():
    g = np.arange(15.0).reshape(5, 3)
    r = reverse_gyr(g)
    assert np.array_equal(r[0], -g[4]) and np.array_equal(r[1], -g[4]) and np.array_equal(r[4], -g[1])
    assert np.allclose(advance(g, 0.5)[:4], 0.5 * (g[:4] + g[1:]), atol=1e-12)
    assert np.array_equal(advance(g, 0.5)[4], g[4])          # last sample held
    assert np.array_equal(advance(g, 0.0), g)


def test_smoother_beats_causal_filter_against_truth():
    mv = slice(500, 9000 - 500)
    # constant bias (calibrated by both passes): the fused estimate beats each pass (their lags cancel)
    gyr, acc, _, q = motion(bias=(0.0, 0.0, 0.0))
    full = smooth_full(gyr, acc, None, RATE, gyr_advance=0.0, **KW)
    e_f = _incl_deg(full["q_forward"][mv], q[mv]).mean()
    e_b = _incl_deg(full["q_backward"][mv], q[mv]).mean()
    e_s = _incl_deg(full["q"][mv], q[mv]).mean()
    assert np.array_equal(full["q_forward"], estimate(gyr, acc, None, RATE, **KW))
    assert e_s < 0.95 * min(e_f, e_b), (e_s, e_f, e_b)
    # the truth integrates ω[k-1] over [k-1, k], the kernels ω[k]: the gyro is one sample early, and the
    # time alignment a = -1 (not +1) removes that
    e_m1 = _incl_deg(smooth(gyr, acc, None, RATE, gyr_advance=-1.0, **KW)[mv], q[mv]).mean()
    e_p1 = _incl_deg(smooth(gyr, acc, None, RATE, gyr_advance=1.0, **KW)[mv], q[mv]).mean()
    assert e_m1 < 0.9 * e_s < 0.9 * e_p1, (e_m1, e_s, e_p1)
    # a bias step after the forward pass's start-up calibration: the backward pass calibrates on the final
    # rest, the fusion roughly halves the forward error
    gyr, acc, _, q = motion()
    e_f = _incl_deg(estimate(gyr, acc, None, RATE, **KW)[mv], q[mv]).mean()
    e_s = _incl_deg(smooth(gyr, acc, None, RATE, gyr_advance=0.0, **KW)[mv], q[mv]).mean()
    assert e_s < 0.7 * e_f, (e_s, e_f)


def test_smoother_bad_input_is_skipped_and_params_validated():
    gyr, acc, mag, _ = motion(n=3000, mag=True)
    gyr[1200] = np.nan
    acc[1700] = [np.inf, 0, 0]
    mag[2000] = np.nan
    q = smooth(gyr, acc, mag, RATE, **KW)
    assert np.all(np.isfinite(q)) and np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-9)
    with pytest.raises(ParamError, match="gyr_advance"):
        smooth(gyr, acc, None, RATE, gyr_advance=9.0, **KW)
    with pytest.raises(ParamError, match="bogus"):
        smooth(gyr, acc, None, RATE, bogus=1.0, **KW)
    with pytest.raises(ParamError, match="rate"):
        smooth(gyr, acc, None, float("nan"), **KW)
