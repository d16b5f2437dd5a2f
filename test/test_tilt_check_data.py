"""The output check (nmni_fusion.tilt_check) on real and simulated data: no WARN on any BROAD trial (started at rest or
in motion) nor on the robustness scenes (lever arm, 25 Hz, held samples, x up) for the improved variants, whose
disagreement stays far below the threshold; a WARN within 20 s of the motion for each wiring fault an integrator
makes (gyro in deg/s, a gyro axis flipped, two gyro or two accelerometer axes swapped).
BROAD: Laidig, Caruso, Cereatti and Seel, 2021, Data 6(7):72."""

from dataclasses import replace

import numpy as np
import pytest

from nmni_fusion.batch import estimate, variant_kwargs
from nmni_fusion.tilt_check import TiltCheckParams, tilt_disagreement
from ptu_reference.evaluation import broad
from ptu_reference.evaluation import robustness as R

IMPROVED = ("nmni_madgwick_improved", "nmni_mahony_improved")
#: the largest disagreements seen here: about 4 deg on BROAD's fast translation trials, 10 deg when one of them is
#: started in motion (its first 5 s of linear acceleration are the whole low-pass then): a healthy estimate must
#: stay below 0.6 x the threshold
HEALTHY_MAX = 0.6 * TiltCheckParams().tilt_check_max


def _check(trial, name, mag=False):
    q = estimate(trial.gyr, trial.acc, trial.mag if mag else None, trial.rate, **variant_kwargs(name))
    return tilt_disagreement(q, trial.acc, trial.rate)


def _broad():
    folder = broad.default_data_dir()
    try:
        return broad.load_trials(folder)
    except broad.BroadError as e:
        pytest.skip(f"BROAD data not available ({e})")


@pytest.mark.parametrize("name", IMPROVED)
def test_no_warning_on_broad(name):
    worst = {}
    for tr in _broad():
        for label, t in ((tr.name, tr), (f"{tr.name} in motion", R.cut_in_motion(tr, **R.IN_MOTION))):
            angle, warn = _check(t, name)
            assert not warn.any(), f"{label}: WARN at {np.argmax(warn) / t.rate:.1f} s"
            worst[label] = float(np.nanmax(angle))
    label = max(worst, key=worst.get)
    assert worst[label] < HEALTHY_MAX, (label, worst[label])


@pytest.mark.parametrize(
    "scene",
    ["lever_arm", "rate_25hz", "rate_1000hz", "held_samples", "power_up_in_motion", "vertical_mounting", "other_imu"],
)
def test_no_warning_on_the_robustness_scenes(scene):
    tr = R.scene(seed=0, **R.SCENES[scene])
    for name in IMPROVED:
        for mag in (False, True):
            angle, warn = _check(tr, name, mag)
            assert not warn.any() and np.nanmax(angle) < HEALTHY_MAX, (name, mag, np.nanmax(angle))


def _faults(tr):
    g_flip = tr.gyr.copy()
    g_flip[:, 1] *= -1.0
    return {
        "gyro in deg/s": replace(tr, gyr=np.degrees(tr.gyr)),
        "gyro y flipped": replace(tr, gyr=g_flip),
        "gyro x and y swapped": replace(tr, gyr=tr.gyr[:, [1, 0, 2]]),
        "accelerometer x and y swapped": replace(tr, acc=tr.acc[:, [1, 0, 2]]),
    }


@pytest.mark.parametrize("name", IMPROVED)
def test_each_wiring_fault_warns_within_20_s_of_the_motion(name):
    tr = R.scene(seed=0, rate=100.0)  # at rest for 3 s, then turning
    start = float(np.argmax(tr.movement)) / tr.rate
    for fault, bad in _faults(tr).items():
        angle, warn = _check(bad, name)
        assert warn.any(), (fault, np.nanmax(angle))
        assert np.argmax(warn) / tr.rate - start < 20.0, (fault, np.argmax(warn) / tr.rate)
