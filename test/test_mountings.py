"""Any mounting: every orientation filter works in the 24 axis-aligned mountings and in random orientations,
including pitch ±90° (x axis up or down).

A simulated LSM9DS1 scene with exact truth (ptu_reference.evaluation.robustness.scene) is rotated into each
mounting (robustness.mount: the sensor data in the new frame, the truth q ⊗ q_mount), and every filter runs on it:

* Madgwick, Mahony, their NMNI and improved variants give the same inclination error in every axis-aligned
  mounting of this gentle scene within 0.05° and stay close under random orientations.  None of them names an
  axis (Madgwick's gradient in the thesis' general form; Madgwick (2010)'s closed form, the option
  acc_gradient='published', has a part along q that depends on the mounting and enters its normalisation, which
  shows on BROAD's faster motion: test_robustness.py checks the mounting spread of every variant in
  benchmarks/results/robustness.json);
* complementary and Kalman in their default quaternion form give the same error in every mounting, and on end they
  are at least as good as the thesis' Euler form (kept as an option; singular at pitch ±90° by construction).
"""

import math

import numpy as np
import pytest

R = pytest.importorskip("ptu_reference.evaluation.robustness")
from nmni_fusion.batch import estimate  # noqa: E402
from nmni_fusion.params import RECOMMENDED  # noqa: E402

INVARIANT = [
    ("madgwick", dict(algorithm="madgwick", nmni=False)),
    ("nmni_madgwick", dict(algorithm="madgwick", nmni=True)),
    ("mahony", dict(algorithm="mahony", nmni=False)),
    ("nmni_mahony", dict(algorithm="mahony", nmni=True)),
    ("nmni_madgwick_improved", dict(algorithm="madgwick", nmni=True, **RECOMMENDED)),
    ("nmni_mahony_improved", dict(algorithm="mahony", nmni=True, variant="improved")),
]
TILT = [(a, nmni) for a in ("complementary", "kalman") for nmni in (False, True)]


@pytest.fixture(scope="module")
def base():
    return R.scene(rate=100.0, seconds=30.0, seed=4)


def _incl(kw, trial, mode="6d"):
    q = estimate(trial.gyr, trial.acc, trial.mag if mode == "9d" else None, rate=trial.rate, **kw)
    assert np.all(np.isfinite(q)), kw
    assert R.check_output(q, trial) == "", kw
    return R.metrics(q, trial, mode)["inclination_rmse_deg"]


@pytest.mark.slow
@pytest.mark.parametrize("name, kw", INVARIANT)
def test_frame_invariant_filters_same_error_in_every_axis_mounting(base, name, kw):
    errs = [_incl(kw, R.mount(base, qm)) for qm in R.axis_mountings()]
    assert max(errs) - min(errs) <= 0.05, (name, min(errs), max(errs))
    rnd = [
        _incl(kw, R.mount(base, qm)) for qm in R.random_mountings(100, seed=1)[:: (4 if "improved" not in name else 10)]
    ]
    # random orientations mix the axes (NMNI gates per axis): close, not identical
    assert max(rnd) <= errs[0] + max(0.1, 0.1 * errs[0]), (name, errs[0], max(rnd))


@pytest.mark.slow
@pytest.mark.parametrize("algorithm, nmni", TILT)
def test_complementary_and_kalman_quaternion_form_in_every_mounting(base, algorithm, nmni):
    kw = dict(algorithm=algorithm, nmni=nmni)
    upright = _incl(kw, base)
    errs = [_incl(kw, R.mount(base, qm)) for qm in R.axis_mountings() + R.random_mountings(100, seed=2)[::5]]
    # the quaternion form has no preferred axis: the same error in every mounting, pitch ±90° included
    assert max(errs) <= upright + 0.05, (algorithm, nmni, upright, max(errs))


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["complementary", "kalman"])
def test_quaternion_form_on_end_no_worse_than_the_euler_form(base, algorithm):
    """The thesis' Euler form (tilt_form='euler') stays an option; on end (pitch ±90°) its Euler rates divide by
    cos(pitch) and roll_acc is undefined.  The quaternion form has no such point: on end it is at least as good."""
    euler = max(
        _incl(dict(algorithm=algorithm, nmni=True, tilt_form="euler"), R.mount(base, qm))
        for qm in R.pitch90_mountings()
    )
    quat = max(_incl(dict(algorithm=algorithm, nmni=True), R.mount(base, qm)) for qm in R.pitch90_mountings())
    assert quat <= euler + 0.05, (quat, euler)


def test_mountings_are_the_rotation_group_of_the_cube():
    ms = R.axis_mountings()
    assert len(ms) == 24
    assert len({tuple(np.round(np.abs(q), 6)) for q in ms}) <= 24
    for q in ms:
        m = R.rotate_vectors(q, np.eye(3))
        assert np.allclose(np.abs(m).sum(axis=1), 1.0) and math.isclose(np.linalg.det(m), 1.0, abs_tol=1e-9)
    assert len(R.pitch90_mountings()) == 8
