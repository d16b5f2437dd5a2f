"""nmni_fusion.tilt_check: the tilt disagreement of an estimate with the low-passed world-frame specific force is the
estimate's tilt error once the low-pass has run, a linear acceleration that comes and goes averages out, the WARN
comes after tilt_check_time above tilt_check_max and clears when the estimate is right again, NED's up axis points
down its z, and bad arguments are refused."""

import math

import numpy as np
import pytest

from imu_driver.common.quaternion import quat_from_axis_angle, quat_mul, quat_rotate, world_frame_quat
from nmni_fusion.tilt_check import TiltCheck, TiltCheckParams, tilt_disagreement

G = 9.81


def _level(n):
    return np.tile([0.0, 0.0, G], (n, 1))


def test_a_tilt_error_is_the_disagreement_and_warns_after_the_hold_time():
    rate, n = 100.0, 3000
    p = TiltCheckParams()
    q_bad = np.tile(quat_from_axis_angle([1.0, 0.0, 0.0], math.radians(30.0)), (n, 1))
    angle, warn = tilt_disagreement(q_bad, _level(n), rate)
    k_tau = int(p.tilt_check_tau * rate)
    assert np.isnan(angle[: k_tau - 1]).all()  # not reported before the low-pass has run for tau
    assert angle[k_tau + 5] == pytest.approx(30.0, abs=1e-6)
    first = int(np.argmax(warn))
    assert warn.any() and first / rate == pytest.approx(p.tilt_check_tau + p.tilt_check_time, abs=0.05)
    assert warn[first:].all()
    chk = TiltCheck()
    for _ in range(n):
        chk.update(0.0, 0.0, G, *q_bad[0], 1.0 / rate)
    assert chk.warning and chk.warnings == 1 and "30.0 deg" in chk.message() and chk.max_angle == pytest.approx(30.0)


def test_a_right_estimate_under_a_passing_linear_acceleration_does_not_warn():
    rate, n = 100.0, 6000
    t = np.arange(n) / rate
    # the sensor turns about z and shakes sideways with 5 m/s² peaks (0.5 Hz): the estimate is the truth
    q = np.array([quat_from_axis_angle([0.0, 0.0, 1.0], 0.3 * tk) for tk in t])
    lin_world = np.c_[5.0 * np.sin(2 * np.pi * 0.5 * t), 3.0 * np.cos(2 * np.pi * 0.37 * t), np.zeros(n)]
    f_world = lin_world + [0.0, 0.0, G]
    acc = quat_rotate(np.c_[q[:, :1], -q[:, 1:]], f_world)  # into the sensor frame
    angle, warn = tilt_disagreement(q, acc, rate)
    assert not warn.any()
    assert np.nanmax(angle) < 4.0, np.nanmax(angle)


def test_the_warning_clears_when_the_estimate_is_right_again():
    rate = 100.0
    chk = TiltCheck(TiltCheckParams(tilt_check_tau=2.0, tilt_check_max=10.0, tilt_check_time=1.0))
    bad = quat_from_axis_angle([0.0, 1.0, 0.0], math.radians(40.0))
    for _ in range(600):
        chk.update(0.0, 0.0, G, *bad, 1.0 / rate)
    assert chk.warning
    k = 0
    while chk.warning and k < 3000:
        chk.update(0.0, 0.0, G, 1.0, 0.0, 0.0, 0.0, 1.0 / rate)
        k += 1
    # 40 deg decays below 10 deg within about tau * ln(4), then tilt_check_time below it ends the WARN
    assert not chk.warning and k / rate < 5.0, k
    assert chk.warnings == 1
    chk.reset()
    assert math.isnan(chk.angle) and chk.warnings == 0 and not chk.warning


def test_ned_up_axis_and_a_level_sensor():
    up = quat_rotate(world_frame_quat("NED"), [0.0, 0.0, 1.0])
    assert np.allclose(up, [0.0, 0.0, -1.0], atol=1e-12)
    q_ned = quat_mul(world_frame_quat("NED"), [1.0, 0.0, 0.0, 0.0])  # a level sensor, output in NED
    angle, warn = tilt_disagreement(np.tile(q_ned, (1000, 1)), _level(1000), 100.0, up=up)
    assert np.nanmax(angle) < 1e-6 and not warn.any()
    # the same estimate checked against ENU's up would be upside down
    angle, warn = tilt_disagreement(np.tile(q_ned, (1500, 1)), _level(1500), 100.0)
    assert np.nanmin(angle) > 179.0 and warn.any()


def test_off_and_bad_samples_and_bad_arguments():
    off = TiltCheck(TiltCheckParams(tilt_check_tau=0.0))
    for _ in range(100):
        assert math.isnan(off.update(0.0, 0.0, G, 0.0, 1.0, 0.0, 0.0, 0.01))
    assert not off.warning and not off.enabled
    chk = TiltCheck()
    chk.update(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.01)  # a zero specific force is skipped
    chk.update(math.nan, 0.0, G, 1.0, 0.0, 0.0, 0.0, 0.01)
    assert chk.f is None
    with pytest.raises(ValueError, match="N x 4"):
        tilt_disagreement(np.zeros((5, 3)), np.zeros((5, 3)), 100.0)
    with pytest.raises(ValueError, match="rate"):
        tilt_disagreement(np.tile([1.0, 0, 0, 0], (5, 1)), _level(5), 0.0)
