"""A real sensor during the procedures: hardware in the loop.  The emulated unit moves; a publisher thread
samples a simulated chip at the emulator's *actual* axis position and publishes sensor_msgs/Imu with wall-clock
stamps (as a hardware driver does); the procedure reads that topic (``--sensor topic``)."""

import math
import os
import threading
import time

import numpy as np
import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
rclpy = pytest.importorskip("rclpy")
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

from imu_driver.common.msg_conv import make_imu, ns_to_stamp  # noqa: E402
from imu_driver.common.quaternion import quat_from_rpy  # noqa: E402
from imu_driver.common.ros_testing import ros_context  # noqa: E402
from imu_driver.sim.sensor import ErrorParams, ImuSimulator  # noqa: E402
from imu_driver.sim.sensor import LIS2DW12_BENCH_ERRORS as SIM_ERRORS  # noqa: E402
from ptu_reference.ptu.emulator import EmulatorServer, PtuModel  # noqa: E402
from ptu_reference.ptu.procedures import calibrate_lut, static_test  # noqa: E402
from ptu_reference.ptu.ros_sensor import TopicImu, TopicInclinometer, TopicRecorder  # noqa: E402
from imu_driver.sim.profiles import body_rate_from_euler  # noqa: E402
from ptu_reference.ptu.sources import SerialPtu, pose_rpy_deg  # noqa: E402

RES = 185.1428 / 3600.0


class HilSensor:
    """Publishes ``chip`` samples at ``rate`` for the emulator's current pose (mount switchable)."""

    def __init__(self, ctx, model, topic, chip, rate, mount, errors, nan_every=0):
        self.node = rclpy.create_node("hil_sensor", context=ctx)
        self.pub = self.node.create_publisher(Imu, topic, qos_profile_sensor_data)
        self.sim = ImuSimulator(chip, None, errors)
        self.model, self.rate, self.mount = model, rate, mount
        self.nan_every, self.n = nan_every, 0
        self._stop = threading.Event()
        self.th = threading.Thread(target=self._run, daemon=True)
        self.th.start()

    def _run(self):
        nxt = time.monotonic()
        while not self._stop.is_set():
            P, T = self.model.axes["P"], self.model.axes["T"]
            rpy = np.radians(np.array(pose_rpy_deg(P.pos * RES, T.pos * RES, self.mount), float)).reshape(1, 3)
            rates = np.radians(
                np.array(
                    pose_rpy_deg(P.vel * RES * self.model.time_scale, T.vel * RES * self.model.time_scale, self.mount),
                    float,
                )
            ).reshape(1, 3)
            omega = body_rate_from_euler(rpy, rates)[0]  # the true body rate of the moving unit
            s = self.sim.imu_sample(time.time_ns(), quat_from_rpy(*rpy[0]), omega, 25.0)
            gyr = np.zeros(3) if s.gyr is None else s.gyr
            acc = s.acc
            self.n += 1
            if self.nan_every and self.n % self.nan_every == 0:
                acc = np.array([math.nan, 0.0, 9.8])  # a corrupt sample: dropped and counted
            self.pub.publish(make_imu(ns_to_stamp(time.time_ns()), "imu_link", gyr, acc))
            nxt += 1.0 / self.rate
            time.sleep(max(0.0, nxt - time.monotonic()))

    def stop(self):
        self._stop.set()
        self.th.join(timeout=5)
        self.node.destroy_node()


@pytest.mark.slow
def test_lut_with_a_topic_inclinometer():
    with EmulatorServer(PtuModel(time_scale=5.0), mode="pty") as srv, ros_context() as ctx:
        hil = HilSensor(
            ctx,
            srv.model,
            "hil/inclinometer",
            "lis2dw12",
            50.0,
            "side_roll",
            ErrorParams.from_dict({**SIM_ERRORS, "seed": 3}),
            nan_every=37,
        )
        rec = TopicRecorder("hil/inclinometer", wait_first_s=10.0)
        try:
            ptu = SerialPtu(srv.path).open()
            incs = {"roll": TopicInclinometer(rec), "pitch": TopicInclinometer(rec)}

            def remount(table):  # the operator turns the sensor on the bracket
                hil.mount = "side_roll" if table == "roll" else "side_pitch"

            rep = calibrate_lut(
                ptu,
                key="atan2",
                lo=-20.0,
                hi=20.0,
                step=5.0,
                dwell_s=0.6,
                settle_s=0.25,
                verify_step=10.0,
                rounds=1,
                inclinometers=incs,
                remount=remount,
            )
            ptu.close()
        finally:
            rec.close()
            hil.stop()
    assert rep.points == {"roll": 9, "pitch": 9}
    s = rep.summary(None)
    assert s["roll"]["verified"] == 4 and s["pitch"]["verified"] == 4
    assert s["roll"]["max_abs_error_deg"] <= 0.2 and s["pitch"]["max_abs_error_deg"] <= 0.2
    assert rec.rejected > 0  # the corrupt samples never reached the table
    assert np.all(np.isfinite(rep.cal.lut.roll.keys))
    # the table's angles are the positions the unit reported (whole positions)
    np.testing.assert_allclose(
        rep.cal.lut.roll.angles_deg / RES, np.round(rep.cal.lut.roll.angles_deg / RES), atol=1e-3
    )


@pytest.mark.slow
def test_static_with_a_topic_imu():
    with EmulatorServer(PtuModel(time_scale=5.0), mode="pty") as srv, ros_context() as ctx:
        hil = HilSensor(
            ctx,
            srv.model,
            "hil/imu",
            "lsm9ds1",
            119.0,
            "upright",
            ErrorParams(seed=1, gyro_noise_std=0.001, gyro_bias=[0.01, -0.015, 0.02], gyro_bias_turn_on_std=0.0),
        )
        rec = TopicRecorder("hil/imu", wait_first_s=10.0)
        try:
            ptu = SerialPtu(srv.path).open()
            r = static_test(ptu, tilt_deg=15.0, duration_s=4.0, imu=TopicImu(rec))
            ptu.close()
        finally:
            rec.close()
            hil.stop()
    rows = {x["filter"]: x for x in r["rows"]}
    assert rows["madgwick"]["yaw_drift_deg"] > 2.0  # 0.02 rad/s bias integrated over 4 s
    assert rows["nmni_madgwick"]["yaw_drift_deg"] < 0.5 * rows["madgwick"]["yaw_drift_deg"]
    assert rows["nmni_mahony"]["pitch_err_deg"] < 1.0 and abs(r["pose_deg"]["tilt"] - 15.0) < RES


@pytest.mark.slow
def test_dynamic_with_a_topic_imu():
    """The polled reference is interpolated to the real IMU's stamps; the filters are scored against it."""
    from ptu_reference.ptu.procedures import dynamic_test

    with EmulatorServer(PtuModel(), mode="pty", baud=9600) as srv, ros_context() as ctx:
        hil = HilSensor(
            ctx,
            srv.model,
            "hil/imu_dyn",
            "lsm9ds1",
            119.0,
            "upright",
            ErrorParams(seed=2, gyro_noise_std=0.001, gyro_bias=[0.01, -0.015, 0.02], gyro_bias_turn_on_std=0.0),
        )
        rec = TopicRecorder("hil/imu_dyn", wait_first_s=10.0)
        try:
            ptu = SerialPtu(srv.path).open()
            r = dynamic_test(ptu, amplitude_deg=30.0, speed_deg_s=20.0, cycles=1, dwell_s=0.5, imu=TopicImu(rec))
            ptu.close()
        finally:
            rec.close()
            hil.stop()
    rows = {x["filter"]: x for x in r["rows"]}
    # the sensor sampled the emulator's true motion; against the polled reference NMNI-Madgwick stays close
    # (timing between the sensor thread, the emulator and the polls matters: 20 °/s keeps a loaded machine's
    # scheduling jitter small against the motion; idle: ~0.2° at 45 °/s)
    assert rows["nmni_madgwick"]["axis_rmse_deg"] < 2.0
    assert rows["nmni_madgwick"]["axis_rmse_deg"] < 0.6 * rows["madgwick"]["axis_rmse_deg"]
    assert rows["nmni_madgwick"]["axis_hold_err_deg"] < rows["madgwick"]["axis_hold_err_deg"]
    assert r["polls"] > 50
