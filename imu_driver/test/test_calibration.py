"""Calibrations of the thesis (chapter I): injected simulator errors are recovered within stated tolerances
(gyro bias, accelerometer offset and gain, hard and soft iron), from arrays and through ``imu-calibrate``
on bags; motion, missing positions, too little coverage and bad files are refused with one line."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from imu_driver.bags.bagio import BagWriter
from imu_driver.hw.calibrate_cli import main
from imu_driver.common.quaternion import quat_slerp
from imu_driver.hw.calibration import (
    Calibration,
    CalibrationError,
    accel_positions,
    accel_six_position,
    gyro_bias,
    mag_min_max,
)
from imu_driver.sim.sensor import GRAVITY, ErrorParams, simulate
from imu_driver.sim.node import imu_message, mag_message

ODR = 119.0


class Traj:
    def __init__(self, t, q, omega):
        self.t, self.q, self.omega = t, q, omega
        self.temperature = np.full(len(t), 25.0)


def _axis_angle(axis, ang):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.r_[np.cos(ang / 2), np.sin(ang / 2) * axis]


# body z-axis up, +x up, ... : the quaternion that puts each body axis along world +z (up)
POSES = {
    "+z": _axis_angle([1, 0, 0], 0.0),
    "-z": _axis_angle([1, 0, 0], np.pi),
    "+x": _axis_angle([0, 1, 0], -np.pi / 2),
    "-x": _axis_angle([0, 1, 0], np.pi / 2),
    "+y": _axis_angle([1, 0, 0], np.pi / 2),
    "-y": _axis_angle([1, 0, 0], -np.pi / 2),
}


def six_pose_traj(hold=2.0, move=1.0):
    t, q, om = [], [], []
    dt = 1.0 / 476
    names = ["+z", "+x", "-x", "+y", "-y", "-z"]
    tt = 0.0
    for i, n in enumerate(names):
        for _ in range(int(hold / dt)):
            t.append(tt), q.append(POSES[n]), om.append([0, 0, 0])
            tt += dt
        if i + 1 < len(names):
            a, b = POSES[n], POSES[names[i + 1]]
            steps = int(move / dt)
            for k in range(steps):
                t.append(tt), q.append(quat_slerp(a[None], b[None], np.array([k / steps]))[0])
                om.append([1.5, 0, 0])
                tt += dt
    return Traj(np.array(t), np.array(q), np.array(om))


def _write_bag(path, res, mag=True):
    with BagWriter(path, flush_period_s=None) as w:
        e = ErrorParams()
        from imu_driver.sim.sensor import ImuSample, MagSample

        for i in range(len(res.t_ns)):
            s = ImuSample(int(res.t_ns[i]), res.gyr[i], res.acc[i], 25.0, None, None, 0)
            w.write("/imu/data_raw", int(res.t_ns[i]), imu_message(s, "imu_link", e, True))
        if mag:
            for i in range(len(res.t_mag_ns)):
                w.write(
                    "/imu/mag",
                    int(res.t_mag_ns[i]),
                    mag_message(MagSample(int(res.t_mag_ns[i]), res.mag[i], None), "imu_link", e),
                )


def test_gyro_bias_recovered_and_motion_refused():
    bias = np.array([0.02, -0.013, 0.031])
    t = np.arange(0, 3.0, 1 / 476)
    tr = Traj(t, np.tile([1.0, 0, 0, 0], (len(t), 1)), np.zeros((len(t), 3)))
    res = simulate(tr, "lsm9ds1", errors=ErrorParams(seed=4, gyro_bias=tuple(bias)))
    b, info = gyro_bias(res.gyr, res.acc, n=100)
    # 4 sigma of a 100-sample mean of 0.0018 rad/s noise, plus half an LSB (8.75 mdps)
    np.testing.assert_allclose(b, bias, atol=4 * 0.0018 / 10 + 0.5 * 8.75e-3 * np.pi / 180)
    sw = Traj(
        t, np.tile([1.0, 0, 0, 0], (len(t), 1)), np.c_[0.3 * np.sin(2 * np.pi * t), np.zeros(len(t)), np.zeros(len(t))]
    )
    moving = simulate(sw, "lsm9ds1", errors=ErrorParams(seed=4, gyro_bias=tuple(bias)))
    with pytest.raises(CalibrationError, match="motion"):
        gyro_bias(moving.gyr, moving.acc, n=100)
    with pytest.raises(CalibrationError, match="100 valid samples"):
        gyro_bias(np.full((150, 3), np.nan), None, n=100)


def test_accel_six_positions_recover_offset_and_gain():
    off, gerr = np.array([0.15, -0.08, 0.21]), np.array([0.02, -0.015, 0.01])
    res = simulate(
        six_pose_traj(), "lsm9ds1", errors=ErrorParams(seed=6, acc_offset=tuple(off), acc_gain_error=tuple(gerr))
    )
    means = accel_positions(res.acc, res.gyr, n=100)
    assert sorted(means) == sorted(POSES)
    o, g = accel_six_position(means)
    tol = 4 * 0.012 / 10 + 0.061e-3 * GRAVITY  # 4 sigma of the means + 1 LSB
    np.testing.assert_allclose(o, off, atol=tol)
    np.testing.assert_allclose(g, 1 + gerr, atol=tol / GRAVITY)
    cal = Calibration(acc_offset=tuple(o), acc_gain=tuple(g))
    for p, m in means.items():  # calibrated: exactly +-1 g on the up axis
        a = cal.apply_acc(m)
        i = "xyz".index(p[1])
        assert abs(a[i] - (GRAVITY if p[0] == "+" else -GRAVITY)) < 2 * tol
    del means["-y"]
    with pytest.raises(CalibrationError, match="missing -y"):
        accel_six_position(means)


def _random_orientations(n, seed=0, axis=None):
    rng = np.random.default_rng(seed)
    if axis is None:
        q = rng.standard_normal((n, 4))
    else:
        ang = rng.uniform(-np.pi, np.pi, n)
        q = np.array([_axis_angle(axis, a) for a in ang])
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_mag_hard_and_soft_iron_and_coverage():
    hard = np.array([12.0, -7.5, 20.0])  # uT
    soft = np.array([1.1, 0.95, 1.02])
    n = 4000
    tr = Traj(np.arange(n) / 80.0, _random_orientations(n), np.zeros((n, 3)))
    e = ErrorParams(seed=3, mag_hard_iron=tuple(hard), mag_soft_iron=(soft[0], 0, 0, 0, soft[1], 0, 0, 0, soft[2]))
    res = simulate(tr, "lsm9ds1", errors=e)
    off, scale, info = mag_min_max(res.mag)
    assert info["coverage"] == 1.0
    np.testing.assert_allclose(off * 1e6, hard, atol=0.6)  # uT: noise 0.1 uT + unreached extremes
    np.testing.assert_allclose(scale, soft.mean() / soft, rtol=0.01)
    flat = simulate(
        Traj(np.arange(n) / 80.0, _random_orientations(n, axis=[0, 0, 1]), np.zeros((n, 3))), "lsm9ds1", errors=e
    )
    with pytest.raises(CalibrationError, match="too little rotation"):  # a circle, not the sphere
        mag_min_max(flat.mag)


def test_calibration_file_round_trip_and_validation(tmp_path):
    c = Calibration(gyro_bias=(0.1, 0.2, -0.3), acc_gain=(1.01, 0.99, 1.0), mag_hard_iron=(1e-5, 0.0, -2e-5))
    p = tmp_path / "c.yaml"
    c.save(p)
    assert Calibration.load(p) == c
    bad = {
        "gyro_bias: [1, 2]": "3 numbers",
        "gyro_bias: [.nan, 0, 0]": "outside",
        "acc_gain: [0, 1, 1]": "outside",
        "foo: 1": "unknown key",
        "version: 2": "version",
        "[1, 2": "not valid YAML",
        "- 1": "mapping",
    }
    for text, msg in bad.items():
        p.write_text(text + "\n")
        with pytest.raises(CalibrationError, match=msg):
            Calibration.load(p)
    with pytest.raises(CalibrationError, match="no such"):
        Calibration.load(tmp_path / "missing.yaml")


@pytest.mark.slow
def test_cli_offline_from_bags(tmp_path, capsys):
    e = ErrorParams(
        seed=8,
        gyro_bias=(0.01, 0.02, -0.015),
        acc_offset=(0.1, -0.2, 0.05),
        acc_gain_error=(0.01, 0.0, -0.02),
        mag_hard_iron=(5.0, -3.0, 8.0),
    )
    bag = tmp_path / "six"
    _write_bag(bag, simulate(six_pose_traj(), "lsm9ds1", errors=e))
    out = tmp_path / "cal.yaml"
    assert main(["gyro", "--bag", str(bag), "--out", str(out)]) == 0
    assert main(["accel", "--bag", str(bag), "--out", str(out)]) == 0
    n = 4000
    mbag = tmp_path / "rot"
    _write_bag(
        mbag, simulate(Traj(np.arange(n) / 80.0, _random_orientations(n, 2), np.zeros((n, 3))), "lsm9ds1", errors=e)
    )
    assert main(["mag", "--bag", str(mbag), "--out", str(out)]) == 0
    c = Calibration.load(out)  # the three calibrations merged in one file
    np.testing.assert_allclose(c.gyro_bias, e.gyro_bias, atol=1e-3)
    np.testing.assert_allclose(c.acc_offset, e.acc_offset, atol=0.01)
    np.testing.assert_allclose(c.acc_gain, 1 + np.array(e.acc_gain_error), atol=1e-3)
    np.testing.assert_allclose(np.array(c.mag_hard_iron) * 1e6, e.mag_hard_iron, atol=0.6)
    capsys.readouterr()
    # refusals: one line, non-zero
    assert main(["gyro", "--bag", str(bag), "--out", str(out), "--skip", "2.2"]) == 1  # during the move
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("imu-calibrate: error:") and "motion" in err[-1]
    assert main(["mag", "--bag", str(bag), "--out", str(out)]) == 1  # 6 poses only
    assert "coverage" in capsys.readouterr().err
    assert main(["gyro", "--bag", str(tmp_path / "nope"), "--out", str(out)]) == 1
    assert "no such bag" in capsys.readouterr().err
    assert main(["accel", "--bag", str(mbag), "--out", str(out)]) == 1  # never at rest
    assert "missing" in capsys.readouterr().err


def test_cli_fails_with_one_line_not_a_traceback(tmp_path):
    exe = Path(sys.executable).parent / "imu-calibrate"
    if not exe.exists():
        pytest.skip("console scripts not installed (scripts/setup.sh)")
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "bag.mcap").write_bytes(b"garbage")
    r = subprocess.run(
        [str(exe), "mag", "--bag", str(tmp_path / "bag"), "--out", str(tmp_path / "c.yaml")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("imu-calibrate: error:")


@pytest.mark.slow
def test_cli_live_gyro_against_an_emulated_driver_node(tmp_path):
    """``imu-calibrate gyro --live`` (a separate process) reads a running driver node (emulated chip)."""
    exe = Path(sys.executable).parent / "imu-calibrate"
    if not exe.exists():
        pytest.skip("console scripts not installed (scripts/setup.sh)")
    import time
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import Imu
    from imu_driver.common.msg_conv import ns_to_stamp
    from imu_driver.common.ros_testing import ros_context
    from imu_driver.hw.node import Lsm9ds1Node

    bias = (0.012, -0.021, 0.007)
    out = tmp_path / "live.yaml"
    with ros_context() as ctx:
        node = Lsm9ds1Node(
            node_name="live_cal",
            context=ctx,
            parameter_overrides=[
                Parameter("bus", value="emulated"),
                Parameter("gyro_bias", value=list(bias)),
                Parameter("autostart", value=True),
            ],
        )
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        p = subprocess.Popen(
            [str(exe), "gyro", "--live", "--out", str(out), "--timeout", "60"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        t = 1_000_000_000
        end = time.monotonic() + 90
        try:
            while p.poll() is None and time.monotonic() < end:
                for _ in range(24):  # 50 ms of truth at 476 Hz, about real time
                    m = Imu()
                    m.header.stamp = ns_to_stamp(t)
                    m.orientation.w = 1.0
                    node._on_truth(m)
                    t += 2_100_840
                ex.spin_once(timeout_sec=0.05)
        finally:
            if p.poll() is None:
                p.kill()
            so, se = p.communicate(timeout=30)
            node.destroy_node()
    assert p.returncode == 0, se[-2000:]
    np.testing.assert_allclose(Calibration.load(out).gyro_bias, bias, atol=1e-3)
