"""Workspace graph test: emulated chips -> real driver nodes -> fusion -> inclinometers -> monitor.

The whole suite runs in one process twice over 60 s of sim time (tilt steps, then holding the last pose):
once with the simulated sensor nodes, once with ``sensors: emulated`` (the hardware driver nodes with
``bus: emulated``).  The driver graph has 0 non-finite values and 0 lost sensor samples, and its fusion,
inclinometer and monitor outputs agree with the simulated-sensor graph (the emulated chips play the same truth
through the same error model and seeds: the sensor samples are identical and the downstream outputs agree far
inside the sensor noise).  About 65 s of wall time for the two 60 s runs on an idle 2-core machine."""

import time

import numpy as np
import pytest
from geometry_msgs.msg import Vector3Stamped
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, MagneticField

from imu_driver.common.msg_conv import stamp_to_ns
from imu_driver.common.ros_testing import ros_context, spin_until
from ptu_reference.bringup import run as B

SIM_S = 60.0
IMU_TOPICS = {"/imu/data_raw": 119.0, "/channel_a/imu/data_raw": 50.0, "/channel_b/imu/data_raw": 50.0}
OUT_TOPICS = [
    "/madgwick/imu/rpy",
    "/nmni_madgwick/imu/rpy",
    "/mahony/imu/rpy",
    "/nmni_mahony/imu/rpy",
    "/channel_a/inclination",
    "/channel_b/inclination",
    "/inclination/voted",
]


def _run(sensors: str):
    files = [B.load_param_file(B.DEFAULT_CONFIG)]
    got = {t: [] for t in list(IMU_TOPICS) + ["/imu/mag"] + OUT_TOPICS}
    with ros_context() as ctx:
        b = B.Bringup(
            context=ctx,
            files=files,
            log=lambda m: None,
            options=dict(record=False, rate_factor=20.0, duration=SIM_S, sensors=sensors),
        )
        b.create()
        probe = Node("graph_probe", context=ctx)
        rel = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE)
        be = QoSProfile(depth=20000, reliability=ReliabilityPolicy.BEST_EFFORT)
        for t in IMU_TOPICS:
            probe.create_subscription(
                Imu,
                t,
                lambda m, t=t: got[t].append(
                    (
                        stamp_to_ns(m.header.stamp),
                        m.linear_acceleration.x,
                        m.linear_acceleration.y,
                        m.linear_acceleration.z,
                        m.angular_velocity.x,
                        m.angular_velocity.y,
                        m.angular_velocity.z,
                    )
                ),
                rel,
            )
        probe.create_subscription(
            MagneticField,
            "/imu/mag",
            lambda m: got["/imu/mag"].append(
                (stamp_to_ns(m.header.stamp), m.magnetic_field.x, m.magnetic_field.y, m.magnetic_field.z)
            ),
            rel,
        )
        for t in OUT_TOPICS:
            probe.create_subscription(
                Vector3Stamped,
                t,
                lambda m, t=t: got[t].append((stamp_to_ns(m.header.stamp), m.vector.x, m.vector.y, m.vector.z)),
                be,
            )
        ex = EventsExecutor(context=ctx)
        for n in list(b.nodes.values()) + [probe]:
            ex.add_node(n)
        start = b.bench.core.bench.start_time_s
        w0 = time.monotonic()
        assert spin_until(ex, lambda: b.bench.sim_time_s - start >= SIM_S, 400.0), "graph too slow"
        b.bench.timer.cancel()
        spin_until(ex, lambda: False, 1.0)
        wall = time.monotonic() - w0
        names = sorted(b.nodes)
        diag = {k: dict(getattr(n, "counts", {})) for k, n in b.nodes.items()}
        b.destroy()
        probe.destroy_node()
    return {t: np.array(v) for t, v in got.items()}, names, diag, wall


@pytest.fixture(scope="module")
def runs():
    return {s: _run(s) for s in ("emulated", "sim")}


@pytest.mark.slow
def test_driver_graph_runs_the_driver_nodes(runs):
    names = runs["emulated"][1]
    assert "/lsm9ds1" in names and "/channel_a/lis2dw12" in names and "/channel_b/lis2dw12" in names
    assert not any(n.endswith("_sim") for n in names)
    assert {"/madgwick", "/nmni_mahony", "/monitor", "/channel_a/inclinometer"} <= set(names)


@pytest.mark.slow
def test_no_nan_and_no_lost_sample_over_60_s(runs):
    got, _, diag, _ = runs["emulated"]
    for t, odr in IMU_TOPICS.items():
        a = got[t]
        assert np.all(np.isfinite(a[:, 1:])), t
        k = np.round(a[:, 0] * odr * 1e-9).astype(np.int64)
        assert np.all(np.diff(k) == 1), t  # none lost, none duplicated
        assert len(a) >= odr * (SIM_S - 0.5), (t, len(a))
        np.testing.assert_allclose(a[:, 0], np.round(k * 1e9 / odr), atol=5000)  # stamps on the ODR grid
    assert np.all(np.isfinite(got["/imu/mag"][:, 1:])) and len(got["/imu/mag"]) >= 80 * (SIM_S - 0.5)
    for t in OUT_TOPICS:
        assert len(got[t]) > 100 and np.all(np.isfinite(got[t][:, 1:])), t
    for k in ("/lsm9ds1", "/channel_a/lis2dw12", "/channel_b/lis2dw12"):
        c = diag[k]
        assert c["lost"] == 0 and c["read_errors"] == 0 and c["rejected"] == 0 and c["overruns"] == 0, (k, c)


@pytest.mark.slow
def test_driver_graph_agrees_with_the_simulated_sensor_graph(runs):
    emu, sim = runs["emulated"][0], runs["sim"][0]
    for t in IMU_TOPICS:
        n = min(len(emu[t]), len(sim[t]))
        np.testing.assert_allclose(emu[t][:n, 1:], sim[t][:n, 1:], rtol=1e-9, atol=1e-12)  # the same samples
    n = min(len(emu["/imu/mag"]), len(sim["/imu/mag"]))
    np.testing.assert_allclose(emu["/imu/mag"][:n, 1:], sim["/imu/mag"][:n, 1:], rtol=1e-9, atol=1e-15)
    for t in OUT_TOPICS:
        a, b = emu[t], sim[t]
        # pair the outputs by stamp (the driver's sample clock is within a few ns of the ODR grid)
        j = np.clip(np.searchsorted(b[:, 0], a[:, 0]), 1, len(b) - 1)
        j = np.where(np.abs(b[j - 1, 0] - a[:, 0]) < np.abs(b[j, 0] - a[:, 0]), j - 1, j)
        ok = np.abs(b[j, 0] - a[:, 0]) < 10_000
        assert ok.sum() > 0.9 * min(len(a), len(b)), t
        d = np.abs(a[ok, 1:] - b[j[ok], 1:])
        # 99 % far inside the sensor noise (0.012 m/s^2 ~ 0.07 deg of tilt per sample); the rare larger
        # transients (measured up to 0.16 deg) come from the downstream nodes' best-effort sensor-data
        # subscriptions, which under CPU load can drop a message in one run and not in the other
        dd = np.degrees(d.max(axis=1))
        assert np.percentile(dd, 99) < 0.01 and dd.max() < 0.5, (t, dd.max(), np.percentile(dd, 99))
