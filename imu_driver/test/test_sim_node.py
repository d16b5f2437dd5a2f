"""In-process rclpy test: bench + simulated sensors; topic names, types, units, frames, stamps, parameters."""

import math

import numpy as np
import pytest
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import QuaternionStamped, Vector3Stamped
from sensor_msgs.msg import Imu, MagneticField, Temperature

from imu_driver.common.msg_conv import stamp_to_ns
from imu_driver.common.ros_testing import ros_context, spin_until
from imu_driver.sim.sensor import ErrorParams, simulate
from imu_driver.sim.node import Lis2dw12SimNode, Lsm9ds1SimNode
from ptu_reference.bench.core import BenchCore
from ptu_reference.bench.node import BenchNode

REMAP = ["--ros-args", "-r", "ptu/truth:=/ptu/truth", "-r", "bench/temperature:=/bench/temperature"]
TOPICS = {
    "/imu/data_raw": Imu,
    "/imu/mag": MagneticField,
    "/imu/temperature": Temperature,
    "/channel_a/imu/data_raw": Imu,
    "/channel_a/imu/temperature": Temperature,
    "/ptu/orientation": QuaternionStamped,
    "/ptu/rpy": Vector3Stamped,
    "/ptu/truth": Imu,
    "/bench/temperature": Temperature,
    "/clock": Clock,
    "/diagnostics": DiagnosticArray,
}


@pytest.fixture(scope="module")
def run():
    with ros_context() as ctx:
        sim_time = [Parameter("use_sim_time", value=True)]
        bench = BenchNode(
            context=ctx,
            parameter_overrides=[
                Parameter("autostart", value=True),
                Parameter("profile", value="back_and_forth"),
                Parameter("cycles", value=1),
                Parameter("axis", value="pitch"),
                Parameter("real_time_factor", value=4.0),
                Parameter("start_delay_s", value=0.7),
            ],
        )
        lsm = Lsm9ds1SimNode(
            context=ctx,
            parameter_overrides=sim_time + [Parameter("frame_id", value="lsm_link"), Parameter("seed", value=5)],
        )
        lis = Lis2dw12SimNode(
            context=ctx,
            namespace="channel_a",
            cli_args=REMAP,
            parameter_overrides=sim_time + [Parameter("frame_id", value="chan_a")],
        )
        probe = Node("probe", context=ctx)
        got = {t: [] for t in TOPICS}
        qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.BEST_EFFORT)
        for t, typ in TOPICS.items():
            probe.create_subscription(typ, t, lambda m, t=t: got[t].append(m), qos)
        ex = EventsExecutor(context=ctx)
        for n in (bench, lsm, lis, probe):
            ex.add_node(n)
        assert spin_until(ex, lambda: bench.finished, 60.0)
        spin_until(
            ex,
            lambda: (
                len(got["/imu/data_raw"]) >= lsm.counts["imu"]
                and len(got["/channel_a/imu/data_raw"]) >= lis.counts["imu"]
                and len(got["/ptu/truth"]) >= bench.core.n
            ),
            5.0,
        )
        names = dict(probe.get_topic_names_and_types())
        yield dict(ctx=ctx, ex=ex, bench=bench, lsm=lsm, lis=lis, got=got, names=names)
        for n in (bench, lsm, lis, probe):
            n.destroy_node()


@pytest.mark.slow
def test_topic_names_and_types(run):
    names = run["names"]
    for t, typ in TOPICS.items():
        assert t in names, t
        assert names[t] == [typ.__module__.split(".")[0] + "/msg/" + typ.__name__], t
    assert "/channel_a/imu/mag" not in names  # the LIS2DW12 has no magnetometer


@pytest.mark.slow
def test_units_frames_covariances(run):
    got = run["got"]
    imu = got["/imu/data_raw"]
    assert len(imu) == run["lsm"].counts["imu"] > 100
    acc = np.array([[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z] for m in imu])
    gyr = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z] for m in imu])
    np.testing.assert_allclose(np.linalg.norm(acc, axis=1), 9.80665, atol=0.08)  # m/s²
    assert 0.7 < np.max(np.abs(gyr[:, 1])) < 0.85  # 45 deg/s in rad/s
    assert all(m.header.frame_id == "lsm_link" for m in imu)
    assert all(m.orientation_covariance[0] == -1.0 for m in imu)
    e = ErrorParams()
    assert imu[0].angular_velocity_covariance[0] == pytest.approx(e.gyro_noise_std**2)
    assert imu[0].linear_acceleration_covariance[4] == pytest.approx(e.acc_noise_std**2)
    mag = np.array([[m.magnetic_field.x, m.magnetic_field.y, m.magnetic_field.z] for m in got["/imu/mag"]])
    np.testing.assert_allclose(np.linalg.norm(mag, axis=1), 49.9e-6, atol=1.5e-6)  # tesla
    temps = [m.temperature for m in got["/imu/temperature"]]
    assert 24.0 < np.mean(temps) < 26.0  # °C
    lis = got["/channel_a/imu/data_raw"]
    assert all(m.header.frame_id == "chan_a" and m.angular_velocity_covariance[0] == -1.0 for m in lis)
    rpy = np.array([[m.vector.x, m.vector.y, m.vector.z] for m in got["/ptu/rpy"]])
    assert abs(math.degrees(rpy[:, 1].max()) - 90.0) < 0.06 and np.all(np.abs(rpy[:, [0, 2]]) < 1e-9)
    assert got["/ptu/orientation"][0].header.frame_id == "map"
    assert any(s.name.startswith("/lsm9ds1_sim: ") for a in got["/diagnostics"] for s in a.status)


@pytest.mark.slow
def test_stamps_rates_and_sim_time(run):
    got = run["got"]
    t = np.array([stamp_to_ns(m.header.stamp) for m in got["/imu/data_raw"]])
    assert np.all(np.diff(t) > 0)
    k = np.round(t * 119e-9).astype(np.int64)
    np.testing.assert_array_equal(t, np.round(k * 1e9 / 119.0).astype(np.int64))  # 119 Hz grid
    assert np.all(np.diff(k) == 1)  # none missing
    tm = np.array([stamp_to_ns(m.header.stamp) for m in got["/imu/mag"]])
    np.testing.assert_array_equal(np.diff(tm), 12_500_000)  # 80 Hz
    tl = np.array([stamp_to_ns(m.header.stamp) for m in got["/channel_a/imu/data_raw"]])
    np.testing.assert_array_equal(np.diff(tl), 20_000_000)  # 50 Hz
    assert t[0] == 1_000_000_000  # bench start_time_s
    clock = [stamp_to_ns(m.clock) for m in got["/clock"]]
    assert np.all(np.diff(clock) >= 0) and clock[-1] >= t[-1]
    assert len(got["/ptu/truth"]) == run["bench"].core.n


def test_node_output_equals_offline_core(run):
    """The node (per-sample stepping over DDS) reproduces the batch simulation.  Both run on this machine, but by
    different numpy paths (per sample vs vectorised), whose SIMD kernels may round differently on another CPU: so
    the comparison allows 1e-12 relative (far below one LSB, 6e-4 m/s^2), not bit equality."""
    bench = run["bench"]
    core = BenchCore(bench.core.profile, bench.core.bench)

    class T:
        t = np.array([core.stamp_ns(i) for i in range(core.n)]) * 1e-9
        q = core.traj.q
        omega = core.traj.omega
        temperature = core.traj.temperature

    res = simulate(T, "lsm9ds1", errors=ErrorParams(seed=5))
    imu = run["got"]["/imu/data_raw"]
    acc = np.array([[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z] for m in imu])
    gyr = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z] for m in imu])
    n = min(len(acc), len(res.acc))
    assert n > 1000
    np.testing.assert_allclose(acc[:n], res.acc[:n], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(gyr[:n], res.gyr[:n], rtol=1e-12, atol=1e-15)
    mag = np.array([[m.magnetic_field.x, m.magnetic_field.y, m.magnetic_field.z] for m in run["got"]["/imu/mag"]])
    m = min(len(mag), len(res.mag))
    np.testing.assert_allclose(mag[:m], res.mag[:m], rtol=1e-12, atol=1e-18)


def test_bad_parameters_rejected_naming_the_parameter(run):
    ctx = run["ctx"]
    with pytest.raises(ValueError, match=r"gyro_full_scale_dps.*allowed values: 245, 500, 2000"):
        Lsm9ds1SimNode(node_name="bad1", context=ctx, parameter_overrides=[Parameter("gyro_full_scale_dps", value=300)])
    with pytest.raises(ValueError, match=r"'profile'.*allowed values"):
        BenchNode(node_name="bad2", context=ctx, parameter_overrides=[Parameter("profile", value="nope")])
    with pytest.raises(ValueError, match=r"'rate'.*allowed values: 119.0, 238.0, 476.0, 952.0"):
        BenchNode(node_name="bad3", context=ctx, parameter_overrides=[Parameter("rate", value=-5.0)])
    lsm = run["lsm"]
    r = lsm.set_parameters([Parameter("acc_full_scale_g", value=3)])[0]
    assert not r.successful and "acc_full_scale_g" in r.reason and "2, 4, 8, 16" in r.reason
    r = lsm.set_parameters([Parameter("gyro_noise_std", value=-1.0)])[0]
    assert not r.successful and "gyro_noise_std" in r.reason
    r = lsm.set_parameters([Parameter("acc_full_scale_g", value=4)])[0]
    assert r.successful and lsm.sim.params.acc_full_scale_g == 4


def test_bad_truth_is_counted_not_fatal(run):
    from imu_driver.common.msg_conv import ns_to_stamp

    lsm = run["lsm"]
    before = dict(lsm.counts)
    late = Imu()
    late.header.stamp = ns_to_stamp(lsm.prev[0] - 1_000_000)  # 1 ms behind the last truth: dropped
    late.orientation.w = 1.0
    lsm._on_truth(late)
    ok = Imu()
    ok.header.stamp.sec = 0  # far back (older than the last truth by > max_truth_gap_s): a restart
    ok.orientation.w = 1.0
    lsm._on_truth(ok)
    m = Imu()
    m.header.stamp.sec = 1
    m.orientation.w = float("nan")
    lsm._on_truth(m)
    m2 = Imu()
    m2.header.stamp.sec = 1  # zero-norm orientation
    m2.orientation.w = 0.0
    lsm._on_truth(m2)
    assert lsm.counts["rejected"] == before["rejected"] + 2
    assert lsm.counts["out_of_order"] == before["out_of_order"] + 1
    assert lsm.counts["jumps_back"] == before["jumps_back"] + 1
    st = lsm._status()[0]
    assert st[1] != 0 and "rejected" in st[2]
