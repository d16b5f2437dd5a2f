"""The robustness matrix (ptu_reference.evaluation.robustness, ``ptu-bench robustness``): every named variant against
VQF on the same data over BROAD started in motion, BROAD in other mountings and synthetic scenes of the suite's
simulator with known truth (rates, held samples, jitter, power-up in motion, vertical mounting).

* ``--smoke`` runs end to end through the CLI, writes the JSON (results-file layout) and the tables; no variant
  goes non-finite or freezes on any condition.
* A run that raises is reported at once, recorded in the JSON and ends the command with status 2; the other runs
  go on.
* The smoke matrix, per condition, for the improved variants: finite, not frozen, 6D inclination RMSE within
  1.1 × VQF's and no worse than the same filter without the improvements, where that holds; where it does not, the
  measured ratio is pinned (ABOVE_VQF_GOAL, ABOVE_UNIMPROVED) so that a regression fails.
* benchmarks/results/robustness.json is a full run covering every condition and variant the code defines; in it
  the frame-invariant filters have the same error in every axis-aligned mounting.
* Started in motion (all shared BROAD trials cut to begin 2 s into their movement): the improved variants'
  inclination RMSE from 5 s after power-up on is bounded against VQF (slow).
BROAD: Laidig, Caruso, Cereatti and Seel, 2021, Data 6(7):72.
"""

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

R = pytest.importorskip("ptu_reference.evaluation.robustness")
broad = pytest.importorskip("ptu_reference.evaluation.broad")
peers = pytest.importorskip("ptu_reference.evaluation.peers")
from nmni_fusion.batch import VARIANTS, estimate  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "robustness.json"
DATA = broad.default_data_dir()
#: started in motion (BROAD cut): the bound on the mean inclination RMSE as a ratio to VQF's (the goal, 1.1)
IN_MOTION_BOUND = {"nmni_madgwick_improved": 1.1, "nmni_mahony_improved": 1.1}
KW = {n: kw for n, kw, _, _ in VARIANTS}
SMOKE_VARIANTS = ("nmni_madgwick", "nmni_mahony", "complementary", "kalman", *R.IMPROVED)

# ---- the smoke matrix: where the goals are not met, the measured ratio (6D inclination RMSE) -----------------
#: Margin on a pinned ratio: the ratio may grow by this factor before the test fails.
PIN_MARGIN = 1.03
#: (variant, condition) -> measured ratio to VQF's where it is NOT ≤ 1.1 (smoke matrix; see the comments).
ABOVE_VQF_GOAL: dict = {}
#: (variant, condition) -> measured ratio to the same filter without the improvements (nmni_madgwick,
#: nmni_mahony) where it is NOT ≤ 1.0 (smoke matrix: two BROAD trials, one seed; the full matrix of
#: benchmarks/results/robustness.json meets it on both: 0.16 and 0.99)
ABOVE_UNIMPROVED = {
    ("nmni_mahony_improved", "broad_mountings"): 1.1939,
    ("nmni_mahony_improved", "power_up_in_motion"): 1.1335,
}
#: Variants whose error does not depend on the mounting (full run, broad_mountings: within 0.05°) and those whose
#: error does: Madgwick (2010)'s closed-form gradient (acc_gradient='published', the form of ahrs and imu_tools)
#: substitutes |q| = 1, which changes ∇f only along q, but that part enters the normalised step β ∇f/|∇f|.
MOUNTING_INVARIANT = {
    "vqf",
    "madgwick",
    "nmni_madgwick",
    "madgwick_b0.04",
    "nmni_madgwick_b0.04",
    "mahony",
    "nmni_mahony",
    "complementary",
    "nmni_complementary",
    "kalman",
    "nmni_kalman",
    "nmni_madgwick_improved",
    "nmni_mahony_improved",
    "nmni_madgwick_smoother",
}
MOUNTING_DEPENDENT = {"madgwick_published"}


def _need_vqf():
    if not peers.available()["vqf"]:
        pytest.skip("vqf (the peer) is not installed")


def _have_broad() -> bool:
    return os.path.isdir(DATA) and any(f.endswith(".hdf5") for f in os.listdir(DATA))


def _trials():
    if not _have_broad():
        pytest.skip(f"BROAD data not found at {DATA}")
    return broad.load_trials(DATA)


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    """One ``ptu-bench robustness --smoke`` (in process) over SMOKE_VARIANTS: (results document, stdout)."""
    _need_vqf()
    import contextlib
    import io

    from ptu_reference.evaluation.cli import main

    out = tmp_path_factory.mktemp("robustness") / "robustness.json"
    args = ["robustness", "--smoke", "--json", str(out), "--variants", ",".join(SMOKE_VARIANTS)]
    if not _have_broad():
        args.append("--no-broad")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(args)
    assert rc == 0
    return json.loads(out.read_text()), buf.getvalue()


def _ratio(m, cond, variant, ref):
    return m["results"][cond][variant]["6d_incl"] / m["results"][cond][ref]["6d_incl"]


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_cli_smoke_run_writes_the_table_and_json(smoke_run):
    doc, text = smoke_run
    assert doc["benchmark"] == "ptu-bench robustness" and doc["written"] and doc["machine"]["cpus"]
    s, m = doc["settings"], doc["figures"]
    assert s["smoke"] and s["vqf_version"] and s["seeds"] == [0] and s["skipped"] == []
    assert m["conditions"] == [c for c in R.CONDITIONS if _have_broad() or c not in R.BROAD_CONDITIONS]
    assert m["variants"] == ["vqf", *[v[0] for v in VARIANTS if v[0] in SMOKE_VARIANTS]]
    for c in m["conditions"]:
        for v in m["variants"]:
            for f in R.FIGURES:
                assert m["results"][c][v][f] is not None and np.isfinite(m["results"][c][v][f]), (c, v, f)
    assert m["failures"] == {c: {} for c in m["conditions"]}, m["failures"]  # nothing froze or went NaN
    assert m["errors"] == {c: {} for c in m["conditions"]}, m["errors"]
    assert "6d_incl (ratio to VQF)" in text and "rate_25hz" in text and "goal ≤ 1.1 × VQF" in text


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_smoke_matrix_improved_variants_finite_and_not_frozen(smoke_run):
    m = smoke_run[0]["figures"]
    for c in m["conditions"]:
        for v in R.IMPROVED:
            assert all(math.isfinite(m["results"][c][v][f]) for f in R.FIGURES), (c, v, m["results"][c][v])
            assert v not in m["failures"][c] and v not in m["errors"][c], (c, v)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_smoke_matrix_improved_variants_within_the_goals_where_they_are_met(smoke_run):
    """6D inclination RMSE ≤ 1.1 × VQF and ≤ 1.0 × the same filter without the improvements, on every condition
    not listed in ABOVE_VQF_GOAL / ABOVE_UNIMPROVED."""
    m = smoke_run[0]["figures"]
    for c in m["conditions"]:
        for v, plain in R.IMPROVED.items():
            if (v, c) not in ABOVE_VQF_GOAL:
                assert _ratio(m, c, v, "vqf") <= R.GOAL, (v, c, _ratio(m, c, v, "vqf"))
            if (v, c) not in ABOVE_UNIMPROVED:
                assert _ratio(m, c, v, plain) <= 1.0, (v, c, plain, _ratio(m, c, v, plain))


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_smoke_matrix_pinned_ratios_above_the_goals_do_not_grow(smoke_run):
    """Where the goals are not met, the measured ratio is pinned (+3 %): a regression fails.  A pinned entry that
    now meets its goal fails too, so that the lists stay the measured state (move it out of the list)."""
    m = smoke_run[0]["figures"]
    for pins, goal, ref in ((ABOVE_VQF_GOAL, R.GOAL, None), (ABOVE_UNIMPROVED, 1.0, "plain")):
        for (v, c), measured in pins.items():
            if c not in m["conditions"]:
                continue  # a BROAD condition without the data
            r = _ratio(m, c, v, R.IMPROVED[v] if ref else "vqf")
            assert r <= measured * PIN_MARGIN, f"{v} on {c}: ratio {r:.4f} grew beyond the pinned {measured}"
            assert r > goal, f"{v} on {c}: ratio {r:.4f} now meets the goal {goal}: remove it from the pinned list"


def test_cli_rejects_unknown_variant(capsys):
    from ptu_reference.evaluation.cli import main

    assert main(["robustness", "--smoke", "--no-broad", "--variants", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown variant 'nope'" in err


@pytest.mark.slow
def test_a_variant_that_raises_is_reported_and_the_others_run(monkeypatch, tmp_path, capsys):
    """One variant with a parameter out of range raises in estimate(): its error is logged at once, recorded in the
    JSON (its cells are nan -> null), the table says ``error``, the other variants are still measured, and the
    command exits 2 with one ``ptu-bench: error:`` line."""
    _need_vqf()
    import nmni_fusion.batch as batch
    from ptu_reference.evaluation.cli import main

    monkeypatch.setattr(R, "SCENES", {"rate_50hz": dict(rate=50.0)})
    bad = ("broken", dict(algorithm="madgwick", nmni=True, beta=-1.0), ("6d", "9d"), "beta out of range")
    monkeypatch.setattr(batch, "VARIANTS", [*[v for v in batch.VARIANTS if v[0] == "nmni_mahony"], bad])
    out = tmp_path / "r.json"
    assert main(["robustness", "--smoke", "--no-broad", "--json", str(out)]) == 2
    cap = capsys.readouterr()
    assert "robustness: ERROR rate_50hz / broken: rate_50hz#0: " in cap.err and "beta" in cap.err
    assert cap.err.strip().splitlines()[-1].startswith("ptu-bench: error: robustness: 1 run(s) raised")
    assert "| broken | error |" in cap.out
    m = json.loads(out.read_text())["figures"]
    assert list(m["errors"]["rate_50hz"]) == ["broken"] and "beta" in m["errors"]["rate_50hz"]["broken"][0]
    assert m["results"]["rate_50hz"]["broken"]["6d_incl"] is None
    assert np.isfinite(m["results"]["rate_50hz"]["nmni_mahony"]["6d_incl"])


@pytest.mark.slow
def test_check_output_detects_a_frozen_and_a_nonfinite_filter():
    tr = R.scene(rate=50.0, seconds=12.0, motion_start=1.0, motion_stop=10.0)
    held = np.tile([1.0, 0.0, 0.0, 0.0], (tr.n, 1))
    assert R.check_output(held, tr) == "frozen"
    bad = tr.quat.copy()
    bad[200] = np.nan
    assert R.check_output(bad, tr) == "non-finite"
    assert R.check_output(tr.quat, tr) == ""


# ---- the results file of the full run ----------------------------------------------------------------------
def _results():
    assert RESULTS.exists(), f"{RESULTS} missing: run ptu-bench robustness --json {RESULTS.relative_to(ROOT)}"
    return json.loads(RESULTS.read_text())


def test_results_file_covers_every_condition_and_variant():
    """A full run (not --smoke) over every condition and every named variant the code defines, every figure a
    number, no run raised, on all shared BROAD trials, with the installed VQF."""
    doc = _results()
    s, m = doc["settings"], doc["figures"]
    assert not s["smoke"] and doc["benchmark"] == "ptu-bench robustness" and doc["written"]
    assert m["conditions"] == list(R.CONDITIONS)
    assert m["variants"] == ["vqf", *[v[0] for v in VARIANTS]]
    assert set(s["variants"]) == {v[0] for v in VARIANTS}
    assert m["metrics"] == list(R.FIGURES) and s["seeds"] == list(R.SEEDS) and s["scenes"].keys() == R.SCENES.keys()
    for c in R.CONDITIONS:
        assert m["errors"][c] == {}, (c, m["errors"][c])
        for v in m["variants"]:
            for f in R.FIGURES:
                x = m["results"][c][v][f]
                assert x is not None and math.isfinite(x) and x > 0, (c, v, f, x)
    n = len(s["trials"])
    assert n >= 1 and s["skipped"] == []
    assert m["runs"]["broad_in_motion"] == n and m["runs"]["broad_mountings"] == 24 * n
    assert all(m["runs"][c] == len(R.SEEDS) for c in R.SCENES)
    if _have_broad():
        assert s["trials"] == [t.name for t in broad.load_trials(DATA)]
    if peers.available()["vqf"]:
        from importlib.metadata import version

        assert s["vqf_version"] == version("vqf")


def test_results_file_improved_variants_within_the_goals_on_every_condition():
    """The full run: each improved variant, on every condition, has its 6D inclination, 6D total and 9D total RMSE
    within 1.1 × VQF's (R.GOAL) and its 6D inclination and 9D total no worse than the same filter without the
    improvements (R.IMPROVED: nmni_madgwick, nmni_mahony)."""
    r = _results()["figures"]["results"]
    for v, plain in R.IMPROVED.items():
        for c in R.CONDITIONS:
            for f in R.FIGURES:
                assert r[c][v][f] <= R.GOAL * r[c]["vqf"][f], (v, c, f, r[c][v][f], r[c]["vqf"][f])
            for f in ("6d_incl", "9d_total"):
                assert r[c][v][f] <= r[c][plain][f], (v, c, f, r[c][v][f], plain, r[c][plain][f])


def test_results_file_frame_invariant_filters_same_error_in_every_mounting():
    """In the full run, the frame-invariant filters' figures change by at most 0.05° over the 24 mountings of any
    BROAD trial; Madgwick (2010)'s closed-form gradient's do change (the docs say so)."""
    m = _results()["figures"]
    assert MOUNTING_INVARIANT | MOUNTING_DEPENDENT == set(m["variants"])  # every variant is classified
    for v in MOUNTING_INVARIANT:
        for f in R.FIGURES:
            assert m["mounting_spread"][v][f]["deg"] <= 0.05, (v, f, m["mounting_spread"][v][f])
    for v in MOUNTING_DEPENDENT:
        assert m["mounting_spread"][v]["6d_incl"]["deg"] > 0.2, (v, m["mounting_spread"][v])


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_started_in_motion_against_vqf():
    """BROAD cut to start 2 s into its movement phase, inclination RMSE from 5 s after power-up, mean over the
    trials: the improved variants within IN_MOTION_BOUND x VQF's on the same data (before the first-rest start-up:
    31.7 deg and more); every variant finite and not frozen.  The offline smoother: not worse than its forward pass
    on any trial (6D inclination; its refinement once started its slow bias low-pass at the first sample, taken in
    motion: up to 85 deg)."""
    _need_vqf()
    cut = [R.cut_in_motion(t) for t in _trials()]
    vqf = np.mean([R.inclination_rmse(peers.run_vqf(c.gyr, c.acc, None, c.rate), c) for c in cut])
    for name, bound in IN_MOTION_BOUND.items():
        errs = []
        for c in cut:
            q = estimate(c.gyr, c.acc, None, rate=c.rate, **KW[name])
            assert R.check_output(q, c) == "", (name, c.name)
            errs.append(R.inclination_rmse(q, c))
        assert np.mean(errs) <= bound * vqf, (name, np.mean(errs), vqf)
    # without the shorter acc low-pass before the first rest (acc_lowpass_tau_uncal) Mahony was above the goal
    old = [
        R.inclination_rmse(
            estimate(c.gyr, c.acc, None, rate=c.rate, **KW["nmni_mahony_improved"], acc_lowpass_tau_uncal=0.0), c
        )
        for c in cut
    ]
    assert np.mean(old) > R.GOAL * vqf, (np.mean(old), vqf)
    from nmni_fusion.smoother import smooth_full

    for c in cut:
        kw = {k: v for k, v in KW["nmni_madgwick_smoother"].items() if k != "offline"}
        r = smooth_full(c.gyr, c.acc, None, c.rate, **kw)
        e_s, e_f = R.inclination_rmse(r["q"], c), R.inclination_rmse(r["q_forward"], c)
        assert e_s <= 1.05 * e_f, (c.name, e_s, e_f)


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_started_in_motion_9d_against_vqf():
    """9D, BROAD cut to start 2 s into its movement phase, total RMSE from 5 s after power-up, mean over the
    trials: the improved variants within the goal (1.1 x VQF's on the same data).  With the first field taken as
    a confirmed reference (mag_new_first_time 0: a tilt still being aligned, or a magnet already on the sensor),
    the true field was rejected afterwards (33_disturbed_attached_magnet_2cm); that setting is checked to stay
    above the goal and well above the shipped one, so that the test can fail."""
    _need_vqf()
    cut = [R.cut_in_motion(t) for t in _trials()]
    vqf = np.mean([R.metrics(peers.run_vqf(c.gyr, c.acc, c.mag, c.rate), c, "9d")["total_rmse_deg"] for c in cut])
    shipped = {}
    for name in R.IMPROVED:
        errs = []
        for c in cut:
            q = estimate(c.gyr, c.acc, c.mag, rate=c.rate, **KW[name])
            assert R.check_output(q, c) == "", (name, c.name)
            errs.append(R.metrics(q, c, "9d")["total_rmse_deg"])
        assert np.mean(errs) <= R.GOAL * vqf, (name, np.mean(errs), vqf)
        shipped[name] = np.mean(errs)
    # before the first rest the heading correction feeds the in-motion bias and follows the field faster
    # (mag_motion_bias_uncal, mag_tau_uncal): without them improved Madgwick is clearly worse started in motion
    without = [
        R.metrics(
            estimate(
                c.gyr,
                c.acc,
                c.mag,
                rate=c.rate,
                **KW["nmni_madgwick_improved"],
                mag_motion_bias_uncal=False,
                mag_tau_uncal=0.0,
            ),
            c,
            "9d",
        )["total_rmse_deg"]
        for c in cut
    ]
    assert np.mean(without) > 1.1 * shipped["nmni_madgwick_improved"], (np.mean(without), shipped)
    old = [
        R.metrics(
            estimate(c.gyr, c.acc, c.mag, rate=c.rate, **KW["nmni_madgwick_improved"], mag_new_first_time=0.0), c, "9d"
        )["total_rmse_deg"]
        for c in cut
    ]
    assert np.mean(old) > R.GOAL * vqf and np.mean(old) > 1.5 * shipped["nmni_madgwick_improved"], (np.mean(old), vqf)


@pytest.fixture(scope="module")
def held_scene():
    """The held_samples scene (gyro new every 2nd read, accelerometer every 4th, read at 100 Hz), one seed."""
    return R.scene(seed=0, name="held_samples", **R.SCENES["held_samples"])


@pytest.mark.timeout(600)
def test_held_accelerometer_keeps_its_strapdown_value(held_scene):
    """A held accelerometer sample was measured at the attitude it arrived at.  The improved variants keep its
    strapdown-frame value (acc_held_strapdown); rotating every repeat with the current attitude tilted it by the
    rotation since then (measured on this scene: 0.29 deg inclination RMSE against 0.06 deg).  Both improved
    variants: at most half the error of that setting and no worse than the same filter without the improvements."""
    c = held_scene
    for name, plain in R.IMPROVED.items():
        e_new = R.inclination_rmse(estimate(c.gyr, c.acc, None, rate=c.rate, **KW[name]), c)
        e_old = R.inclination_rmse(estimate(c.gyr, c.acc, None, rate=c.rate, **KW[name], acc_held_strapdown=False), c)
        e_plain = R.inclination_rmse(estimate(c.gyr, c.acc, None, rate=c.rate, **KW[plain]), c)
        assert e_new <= 0.5 * e_old, (name, e_new, e_old)
        assert e_new <= e_plain, (name, e_new, e_plain)


@pytest.mark.timeout(600)
def test_held_magnetometer_keeps_its_strapdown_value(held_scene):
    """9D on the same scene (the magnetometer repeats with the accelerometer): a held magnetometer sample keeps
    its strapdown-frame value too.  Both improved variants: 9D total RMSE at most 0.6 x that with every repeat
    rotated with the current attitude (measured: 0.14 and 0.15 deg against 0.45), and below the same filter
    without the improvements."""
    c = held_scene

    def tot(**kw):
        return R.metrics(estimate(c.gyr, c.acc, c.mag, rate=c.rate, **kw), c, "9d")["total_rmse_deg"]

    for name, plain in R.IMPROVED.items():
        e_new, e_old, e_plain = tot(**KW[name]), tot(**KW[name], acc_held_strapdown=False), tot(**KW[plain])
        assert e_new <= 0.6 * e_old, (name, e_new, e_old)
        assert e_new <= e_plain, (name, e_new, e_plain)


@pytest.mark.timeout(600)
def test_smoother_on_held_samples_not_worse_than_its_forward_pass(held_scene):
    """The smoother's backward pass reads each held accelerometer value as new at the instant it was measured
    (smoother.reverse_held) and its inclination refinement interpolates between the measured rows; before, the
    refinement rotated every repeat with the current attitude (0.25 deg against the forward pass' 0.05 deg)."""
    from nmni_fusion.smoother import smooth_full

    c = held_scene
    kw = {k: v for k, v in KW["nmni_madgwick_smoother"].items() if k != "offline"}
    r = smooth_full(c.gyr, c.acc, None, c.rate, **kw)
    e_s, e_f, e_b = (R.inclination_rmse(r[k], c) for k in ("q", "q_forward", "q_backward"))
    assert e_s <= 1.05 * e_f, (e_s, e_f)
    # the backward pass: well below the 0.25 deg of a repeat rotated with the current attitude, of the forward
    # pass' order (each starts at its own rest)
    assert e_b <= 0.1 and e_b <= 2.0 * e_f, (e_b, e_f)


def test_reverse_held_gives_each_value_at_its_measurement_instant():
    from nmni_fusion.smoother import reverse_held

    a = np.array([[1.0, 0, 0]] * 3 + [[2.0, 0, 0]] * 3 + [[3.0, 0, 0]] * 2)
    got = reverse_held(a)[::-1][:, 0]
    np.testing.assert_allclose(got, [1, 2, 2, 2, 3, 3, 3, 3])
    b = np.arange(12.0).reshape(4, 3)
    np.testing.assert_allclose(reverse_held(b), b[::-1])


@pytest.mark.timeout(600)
def test_acc_lowpass_before_the_first_rest_changes_nothing_on_a_start_at_rest():
    """acc_lowpass_tau_uncal only acts before a bias is adopted at a first rest; a scene that starts at rest adopts
    it during the start-up average, so the output is the same as without it.  Started in motion (power-up in
    motion), both improved variants are then no worse than the plain NMNI filters."""
    c = R.scene(seed=0, name="rate_100hz", **R.SCENES["rate_100hz"])
    for name in R.IMPROVED:
        q = estimate(c.gyr, c.acc, c.mag, rate=c.rate, **KW[name])
        q0 = estimate(c.gyr, c.acc, c.mag, rate=c.rate, **KW[name], acc_lowpass_tau_uncal=0.0)
        np.testing.assert_allclose(q, q0, atol=1e-12)
    p = R.scene(seed=0, name="power_up_in_motion", **R.SCENES["power_up_in_motion"])
    for name, plain in R.IMPROVED.items():
        e = R.inclination_rmse(estimate(p.gyr, p.acc, None, rate=p.rate, **KW[name]), p)
        e_off = R.inclination_rmse(estimate(p.gyr, p.acc, None, rate=p.rate, **KW[name], acc_lowpass_tau_uncal=0.0), p)
        e_plain = R.inclination_rmse(estimate(p.gyr, p.acc, None, rate=p.rate, **KW[plain]), p)
        assert e < e_off, (name, e, e_off)
        assert e <= e_plain * 1.05, (name, e, e_plain)


@pytest.mark.timeout(600)
def test_other_imu_scene_adopts_the_bias_in_its_short_first_rest():
    """The second real data set's conditions at once (read at 100 Hz, gyro new at ~49 Hz, accelerometer at ~26 Hz,
    x up, moving 1.5 s after power-up): the start-up windows, set in seconds, fill within that first rest although
    only every other gyro read is new, so the improved variants enter the motion with the bias, and their
    inclination error is a fraction of the plain filters' (without the fix, 2 to 4 x above them)."""
    from nmni_fusion.causal import estimate_full

    o = R.scene(seed=1, name="other_imu", **R.SCENES["other_imu"])
    assert o.movement[int(1.5 * o.rate)] and not o.movement[int(1.4 * o.rate)]
    head = int(1.5 * o.rate)
    for name, plain in R.IMPROVED.items():
        kw = dict(KW[name])
        r = estimate_full(o.gyr[:head], o.acc[:head], None, o.rate, kw.pop("algorithm"), kw.pop("nmni"), **kw)
        assert r["bias_calibrated"] and r["held_samples"] > 0.4 * head, name
        e = R.inclination_rmse(estimate(o.gyr, o.acc, None, rate=o.rate, **KW[name]), o)
        e_plain = R.inclination_rmse(estimate(o.gyr, o.acc, None, rate=o.rate, **KW[plain]), o)
        assert e < 0.5 * e_plain, (name, e, e_plain)


def test_lever_arm_scene_adds_the_linear_acceleration():
    """The lever-arm scene: the sensor's specific force departs from gravity by the arm's ω̇ × r + ω × (ω × r)
    while it moves (about 1 m/s² rms), and not at rest."""
    s = R.scene(seed=0, name="lever_arm", seconds=14.0, **R.SCENES["lever_arm"])
    dev = np.abs(np.linalg.norm(s.acc, axis=1) - 9.81)
    mv = s.movement & (np.arange(s.acc.shape[0]) / s.rate > 4.0)
    assert np.sqrt(np.mean(dev[mv] ** 2)) > 0.3
    assert np.sqrt(np.mean(dev[: int(2.5 * s.rate)] ** 2)) < 0.05


def test_a_start_in_motion_with_a_large_gyro_bias_does_not_run_away():
    """Switched on in motion with a turn-on gyro bias of (6, -4.8, 3.6) deg/s (an uncalibrated consumer gyro; the
    LSM9DS1's typical zero-rate level is ±30 dps): until its first rest the improved Madgwick's tilt follows the
    low-passed specific force at most at 2β.  With β = 0.02 (0.04 rad/s) it could not follow the drift and ran away
    (6D inclination RMSE 38.6 deg against VQF's 13.1 deg when this test was written); the shipped β keeps it at or
    below VQF and near the improved Mahony, whose proportional correction has no such cap."""
    from dataclasses import replace

    c = R.scene(seed=3, rate=100.0, motion_start=0.2)
    c = replace(c, gyr=c.gyr + np.radians([6.0, -4.8, 3.6]))
    mad = R.inclination_rmse(estimate(c.gyr, c.acc, None, rate=c.rate, **KW["nmni_madgwick_improved"]), c)
    mah = R.inclination_rmse(estimate(c.gyr, c.acc, None, rate=c.rate, **KW["nmni_mahony_improved"]), c)
    vqf = R.inclination_rmse(_vqf_q(c), c)
    assert mad <= 1.1 * vqf and mad <= 1.2 * mah, (mad, mah, vqf)
    capped = R.inclination_rmse(
        estimate(c.gyr, c.acc, None, rate=c.rate, **dict(KW["nmni_madgwick_improved"], beta=0.02)), c
    )
    assert capped > 2.0 * mad, (capped, mad)  # the cap is what this guards


def _vqf_q(c):
    from ptu_reference.evaluation import peers

    return peers.run_vqf(c.gyr, c.acc, None, c.rate)
