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
KW = dict(
    algorithm="madgwick",
    nmni=True,
    variant="improved",
    beta=0.05,
    improved_bias_samples=200,
    improved_window=100,
    output_lead=0.0,
)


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


def _advance_def(gyr, a):
    n = len(gyr)
    k, f = int(np.floor(a)), a - np.floor(a)
    g2 = np.empty_like(gyr)
    for i in range(n):
        lo, hi = min(max(i + k, 0), n - 1), min(max(i + k + 1, 0), n - 1)
        # the same arithmetic as the module (bit-identical: an NMNI gate decision can flip on one ulp)
        g2[i] = gyr[lo] if f == 0.0 or lo == n - 1 else gyr[lo] * (1.0 - f) + gyr[hi] * f
    return g2


def _zero_phase_def(x, tau, dt):
    """Docstring step 6's low-pass in direct form I over the input padded with the mean of its first and last
    ``tau`` seconds; history of each pass = its first row (steady state)."""
    fc = np.sqrt(2.0) / (2.0 * np.pi * tau)
    c = np.tan(np.pi * fc * dt)
    d = c * c + np.sqrt(2.0) * c + 1.0
    b = np.array([c * c, 2.0 * c * c, c * c]) / d
    a1, a2 = 2.0 * (c * c - 1.0) / d, (1.0 - np.sqrt(2.0) * c + c * c) / d

    def one(u):
        y = np.empty_like(u)
        x1 = x2 = y1 = y2 = u[0]
        for i in range(len(u)):
            y[i] = b[0] * u[i] + b[1] * x1 + b[2] * x2 - a1 * y1 - a2 * y2
            x2, x1, y2, y1 = x1, u[i], y1, y[i]
        return y

    w = int(min(len(x), max(1, round(tau / dt))))
    xp = np.vstack([np.mean(x[:w], axis=0), x, np.mean(x[len(x) - w :], axis=0)])
    return np.stack([one(one(xp[:, j])[::-1])[::-1] for j in range(x.shape[1])], axis=1)[1:-1]


def _refine_def(gyr, acc, qs, tau, adv, btau, up=(0.0, 0.0, 1.0)):
    """Docstring step 6 with independent code (all rows valid)."""
    n, dt = len(qs), 1.0 / RATE
    g = _advance_def(gyr, adv)
    ws = np.zeros((n, 3))
    for k in range(1, n):
        d = quat_mul(quat_conj(qs[k - 1]), qs[k])
        d = -d if d[0] < 0 else d
        s = np.linalg.norm(d[1:])
        if s > 0:
            ws[k] = d[1:] / s * 2.0 * np.arctan2(s, d[0]) / dt
    ws[0] = g[0] - (g[1] - ws[1])  # r[0] = r[1]
    b = _zero_phase_def(g - ws, btau, dt) if btau > 0 else 0.0 * g
    w = g - b
    qi = np.empty((n, 4))
    qi[0] = qs[0]
    for k in range(1, n):
        q = qi[k - 1] + 0.5 * quat_mul(qi[k - 1], np.array([0.0, *w[k]])) * dt
        qi[k] = q / np.linalg.norm(q)
    lp = _zero_phase_def(quat_rotate(qi, acc), tau, dt)
    out = np.empty_like(qs)
    for k in range(n):
        v = quat_rotate(quat_conj(qi[k]), lp[k])
        v /= np.linalg.norm(v)
        u = quat_rotate(quat_conj(qs[k]), np.asarray(up))
        r = np.array([1.0 + v @ u, *np.cross(v, u)])
        q = quat_mul(qs[k], r / np.linalg.norm(r))
        out[k] = q / np.linalg.norm(q)
    return out


def _definition(gyr, acc, mag, a, kw, incl=None):
    """The smoother written out from its docstring with independent code; ``incl`` = (incl_tau, incl_advance,
    bias_tau) of step 6 (None: the module's defaults)."""
    from nmni_fusion.smoother import SmootherParams

    incl = incl or (SmootherParams().incl_tau, SmootherParams().incl_advance, SmootherParams().bias_tau)
    n = len(gyr)
    g2 = _advance_def(gyr, a)
    qf = estimate(g2, acc, None, RATE, **kw)
    grev = np.empty_like(g2)
    grev[0] = -g2[n - 1]
    for j in range(1, n):
        grev[j] = -g2[n - j]
    qb = estimate(grev, acc[::-1].copy(), None, RATE, **kw)[::-1]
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
    if incl[0] > 0:
        out = _refine_def(gyr, acc, out, *incl)
    if mag is not None:
        # step 7: the forward and backward 9D runs' headings against the refined estimate, averaged where they agree
        from nmni_fusion.smoother import SmootherParams

        sp = SmootherParams()
        dt = 1.0 / RATE

        def psi_of(qq):
            d = quat_mul(qq, quat_conj(out))
            d *= np.where(d[:, 0] < 0, -1.0, 1.0)[:, None]
            return np.unwrap(2 * np.arctan2(d[:, 3], d[:, 0]))

        pf = psi_of(estimate(g2, acc, mag, RATE, **kw))
        pb = psi_of(estimate(grev, acc[::-1].copy(), mag[::-1].copy(), RATE, **kw)[::-1])
        pb += 2 * np.pi * np.round(np.median(pf - pb) / (2 * np.pi))
        dd = np.abs(_zero_phase_def((pb - pf)[:, None], sp.heading_window / 2, dt)[:, 0])
        k = int(round(0.1 / dt))
        blocks = [dd[i : i + k].max() for i in range(0, n, k)]
        h = int(round(sp.heading_window / (k * dt)))
        mx = [max(blocks[max(0, j - h) : j + h + 1]) for j in range(len(blocks))]
        dd = np.array([mx[i // k] for i in range(n)])
        lo, hi = np.radians(sp.heading_agree), np.radians(sp.heading_disagree)
        w = 0.5 * np.clip((hi - dd) / (hi - lo), 0, 1)
        psi = _zero_phase_def((pf + w * (pb - pf))[:, None], sp.heading_tau, dt)[:, 0]
        out = quat_mul(quat_from_axis_angle(np.array([0, 0, 1.0]), psi), out)
        out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out


@pytest.mark.parametrize(
    "a,use_mag,incl",
    [(0.0, False, (0.0, 0.0, 0.0)), (0.5, False, None), (0.75, True, None), (0.5, False, (2.0, -1.0, 0.0))],
)
@pytest.mark.slow
def test_smoother_equals_its_definition(a, use_mag, incl):
    gyr, acc, mag, _ = motion(n=4000, mag=use_mag)
    extra = {} if incl is None else dict(incl_tau=incl[0], incl_advance=incl[1], bias_tau=incl[2])
    q = smooth(gyr, acc, mag, RATE, gyr_advance=a, **extra, **KW)
    ref = _definition(gyr, acc, mag, a, KW, incl)
    assert q.shape == ref.shape and np.all(np.isfinite(q))
    # the same kernels on the same inputs: agreement to rounding of the (independent) pre/post-processing
    # (step 6's recursions: ~1e-12 per step over 4000 samples)
    assert np.max(np.abs(q - ref)) < 1e-9


def test_refinement_beats_the_fused_passes_and_keeps_their_heading():
    """Linear acceleration that both passes see: the zero-phase strapdown-frame low-pass of step 6 averages it
    out better than the fused passes, and the refinement changes the inclination only."""
    mv = slice(500, 9000 - 500)
    gyr, acc, _, q = motion()
    # the synthetic truth's gyro is one sample early (see below): incl_advance = -1 aligns it
    full = smooth_full(gyr, acc, None, RATE, gyr_advance=-1.0, incl_advance=-1.0, **KW)
    e_fused = _incl_deg(full["q_fused"][mv], q[mv]).mean()
    e_ref = _incl_deg(full["q"][mv], q[mv]).mean()
    assert e_ref < 0.8 * e_fused, (e_ref, e_fused)  # measured 0.56° vs 0.82°
    # the correction q ⊗ q_fused⁻¹ is a rotation about a horizontal world axis (no twist about the vertical):
    # the heading is the fused passes'
    d = quat_mul(full["q"], quat_conj(full["q_fused"]))
    assert np.max(np.abs(d[:, 3])) < 1e-9 and np.max(np.degrees(2 * np.arccos(np.abs(d[mv, 0])))) > 0.1
    # off: the fused passes unchanged
    off = smooth_full(gyr, acc, None, RATE, gyr_advance=-1.0, incl_tau=0.0, **KW)
    assert np.array_equal(off["q"], off["q_fused"]) and np.array_equal(off["q_fused"], full["q_fused"])


def test_refinement_bad_rows_and_world_frame():
    gyr, acc, mag, _ = motion(n=3000, mag=True)
    ok = smooth_full(gyr, acc, mag, RATE, **KW)
    gyr[1200] = np.nan
    acc[1700] = 0.0
    full = smooth_full(gyr, acc, mag, RATE, **KW)
    q = full["q"]
    assert np.all(np.isfinite(q)) and np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-9)
    # the skipped rows (the passes lose one gyro interval) move the refined estimate no more than the passes
    # (its residual rate and strapdown-frame acc are interpolated over them, not dropped)
    e_pass = np.max(_incl_deg(full["q_fused"], ok["q_fused"]))
    assert e_pass > 0.01 and np.max(_incl_deg(q, ok["q"])) < e_pass + 0.02
    # absurd finite values (a bus glitch): skipped and counted like the NaN rows, not averaged in
    gyr2, acc2 = gyr.copy(), acc.copy()
    gyr2[900] = [1e30, 0.0, 0.0]
    acc2[2100] = [0.0, 1e30, 0.0]
    bad = smooth_full(gyr2, acc2, mag, RATE, **KW)
    assert bad["implausible"] == 2 and full["implausible"] == 0
    e_pass2 = np.max(_incl_deg(bad["q_fused"], ok["q_fused"]))
    assert np.all(np.isfinite(bad["q"])) and np.max(_incl_deg(bad["q"], ok["q"])) < e_pass2 + 0.02
    from imu_driver.common.plausibility import Plausibility

    pl = Plausibility()  # the suite's LSM9DS1 bounds (this synthetic mag is not in tesla: 6D here)
    assert np.all(np.isfinite(smooth(gyr2, acc2, None, RATE, plausibility=pl, **KW)))
    assert pl.total == 2 and pl.counts["gyro"] == 1 and pl.counts["acc"] == 1
    # NED output: the same orientations in the other frame (the refinement uses the frame's up axis)
    from imu_driver.common.quaternion import convert_world_frame

    ned = smooth(gyr, acc, mag, RATE, world_frame="NED", **KW)
    d = quat_mul(ned, quat_conj(convert_world_frame(q, "NED")))
    assert np.max(np.degrees(2 * np.arcsin(np.clip(np.linalg.norm(d[:, 1:], axis=1), 0, 1)))) < 1e-5


def test_reverse_and_advance_helpers():
    g = np.arange(15.0).reshape(5, 3)
    r = reverse_gyr(g)
    assert np.array_equal(r[0], -g[4]) and np.array_equal(r[1], -g[4]) and np.array_equal(r[4], -g[1])
    assert np.allclose(advance(g, 0.5)[:4], 0.5 * (g[:4] + g[1:]), atol=1e-12)
    assert np.array_equal(advance(g, 0.5)[4], g[4])  # last sample held
    assert np.array_equal(advance(g, 0.0), g)


def test_smoother_beats_causal_filter_against_truth():
    mv = slice(500, 9000 - 500)
    # constant bias (calibrated by both passes): the fused estimate beats each pass (their lags cancel)
    gyr, acc, _, q = motion(bias=(0.0, 0.0, 0.0))
    full = smooth_full(gyr, acc, None, RATE, gyr_advance=0.0, incl_tau=0.0, **KW)
    e_f = _incl_deg(full["q_forward"][mv], q[mv]).mean()
    e_b = _incl_deg(full["q_backward"][mv], q[mv]).mean()
    e_s = _incl_deg(full["q"][mv], q[mv]).mean()
    assert np.array_equal(full["q_forward"], estimate(gyr, acc, None, RATE, **KW))
    assert e_s < 0.95 * min(e_f, e_b), (e_s, e_f, e_b)
    # the truth integrates ω[k-1] over [k-1, k], the kernels ω[k]: the gyro is one sample early, and the
    # time alignment a = -1 (not +1) removes that
    e_m1 = _incl_deg(smooth(gyr, acc, None, RATE, gyr_advance=-1.0, incl_tau=0.0, **KW)[mv], q[mv]).mean()
    e_p1 = _incl_deg(smooth(gyr, acc, None, RATE, gyr_advance=1.0, incl_tau=0.0, **KW)[mv], q[mv]).mean()
    assert e_m1 < 0.9 * e_s < 0.9 * e_p1, (e_m1, e_s, e_p1)
    # a bias step after the forward pass's start-up calibration: the backward pass calibrates on the final
    # rest, the fusion roughly halves the forward error
    gyr, acc, _, q = motion()
    e_f = _incl_deg(estimate(gyr, acc, None, RATE, **KW)[mv], q[mv]).mean()
    e_s = _incl_deg(smooth(gyr, acc, None, RATE, gyr_advance=0.0, incl_tau=0.0, **KW)[mv], q[mv]).mean()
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
    with pytest.raises(ParamError, match="incl_tau"):
        smooth(gyr, acc, None, RATE, incl_tau=-1.0, **KW)
    with pytest.raises(ParamError, match="bogus"):
        smooth(gyr, acc, None, RATE, bogus=1.0, **KW)
    with pytest.raises(ParamError, match="rate"):
        smooth(gyr, acc, None, float("nan"), **KW)


def test_smoother_started_in_motion_is_not_worse_than_its_forward_pass():
    """A recording that starts mid-motion (a robot switched on while moving): the first gyro rate is not a rest
    rate, and the refinement's slow bias low-pass must not start from it (it would carry it for ~bias_tau)."""
    gyr, acc, _, q_ref = motion(n=9000, rest=500)
    cut = 1500  # 10 s into the rotation
    gyr, acc, q_ref = gyr[cut:], acc[cut:], q_ref[cut:]
    assert np.linalg.norm(gyr[0]) > 0.3  # really in motion at the first sample
    full = smooth_full(gyr, acc, None, RATE, **KW)
    skip = int(5 * RATE)

    def rms(q):
        return float(np.sqrt(np.mean(_incl_deg(q, q_ref)[skip:] ** 2)))

    e_s, e_f = rms(full["q"]), rms(full["q_forward"])
    assert np.all(np.isfinite(full["q"])) and e_s <= 1.05 * e_f, (e_s, e_f)


def test_zero_phase_low_pass_does_not_start_from_one_sample():
    from nmni_fusion.smoother import _zero_phase

    dt = 1.0 / 285.714
    x = np.tile([0.5, -0.2, 0.1], (40000, 1))
    x[0] = [3.0, 3.0, 3.0]  # one sample taken in motion
    y = _zero_phase(x, 100.0, dt)
    # the padding averages the first 100 s: the spike weighs 1/28571 (started at it, the whole output moved ~1)
    assert np.max(np.abs(y - x[1])) < 1e-3
    c = np.tile([0.5, -0.2, 0.1], (500, 1))
    assert np.allclose(_zero_phase(c, 4.0, dt), c, atol=1e-12)


def test_9d_backward_run_starting_in_a_disturbed_field_is_not_used():
    """The recording ends in a disturbed field (the last 40 s beside an iron structure: a world-fixed offset of
    ~24 µT).  A backward 9D run starts on that field and takes it as its reference; averaged with the causal
    filter it would turn the heading by tens of degrees.  Where the two runs disagree the smoother keeps the
    causal heading: its total error stays below the causal filter's."""
    gyr, acc, mag, q_ref = motion(n=12000, mag=True, rest=1500)
    n = len(gyr)
    mag[n - 4000 :] += quat_rotate(quat_conj(q_ref[n - 4000 :]), np.array([18.0, -10.0, 12.0]))

    def total_rms(q):
        d = quat_mul(q, quat_conj(q_ref))
        e = np.degrees(2 * np.arccos(np.clip(np.abs(d[:, 0]), 0, 1)))[500:]
        return float(np.sqrt(np.mean(e**2)))

    causal = total_rms(estimate(gyr, acc, mag, RATE, **KW))
    ours = total_rms(smooth(gyr, acc, mag, RATE, **KW))
    averaged = total_rms(smooth(gyr, acc, mag, RATE, heading_agree=179.0, heading_disagree=180.0, **KW))
    assert ours <= causal, (ours, causal)  # measured 2.7 vs 3.4
    assert averaged > 3 * causal, (averaged, causal)  # measured 30.9: the check is what keeps it out
