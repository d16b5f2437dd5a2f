"""Bag timing as ``ros2 bag record``: log time = receive time on the recorder's ROS clock (sim time), publish time
from the middleware (MessageInfo source_timestamp), header stamps untouched -- so a driver's latency shows in the
recording; replay tools choose header or log time explicitly (``--time``)."""

import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

DELAY_S = 0.2  # the injected driver delay: imu/data_raw is stamped this long before it is published
PERIOD_NS = 10_000_000
TOL_S = 0.035  # the recorder's sim clock advances with /clock (10 ms steps): a few steps of slack


def _record(tmp_path, stamp_source=None, n=60):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, MagneticField

    from imu_driver.bags.recorder import RecorderNode
    from imu_driver.common.msg_conv import make_imu, make_mag, ns_to_stamp
    from imu_driver.common.ros_testing import ros_context, spin_until

    out = tmp_path / f"rec_{stamp_source or 'default'}"
    params = [
        Parameter("output", value=str(out)),
        Parameter("topics", value="imu/data_raw,imu/mag"),
    ]
    if stamp_source:
        params.append(Parameter("stamp_source", value=stamp_source))
    t0 = 1_000_000_000_000  # sim time 1000 s
    wall = []
    with ros_context() as ctx:
        feeder = rclpy.create_node("driver", context=ctx)
        clock = feeder.create_publisher(Clock, "/clock", 10)
        imu = feeder.create_publisher(Imu, "imu/data_raw", 10)
        mag = feeder.create_publisher(MagneticField, "imu/mag", 10)
        clock.publish(Clock(clock=ns_to_stamp(t0)))
        rec = RecorderNode(context=ctx, parameter_overrides=params)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(rec)
        ex.add_node(feeder)
        try:
            assert spin_until(ex, lambda: rec.get_parameter("use_sim_time").value, 5.0)
            assert spin_until(ex, lambda: imu.get_subscription_count() > 0 and mag.get_subscription_count() > 0, 5.0)
            for k in range(n):
                t = t0 + (k + 1) * PERIOD_NS
                clock.publish(Clock(clock=ns_to_stamp(t)))
                spin_until(ex, lambda: rec.get_clock().now().nanoseconds >= t, 1.0)  # the recorder's clock is at t
                wall.append(time.time_ns())
                # the slow driver: its samples are stamped when measured, DELAY_S before they are published
                imu.publish(make_imu(ns_to_stamp(t - int(DELAY_S * 1e9)), "imu_link", [0.0, 0.0, 0.0], [0.0, 0.0, 9.8]))
                mag.publish(make_mag(ns_to_stamp(t), "imu_link", [2e-5, 0.0, -4e-5]))  # a prompt one
                spin_until(ex, lambda: False, 0.005)
            assert spin_until(
                ex, lambda: rec.counts.get("/imu/data_raw", 0) >= n and rec.counts.get("/imu/mag", 0) >= n, 10.0
            )
        finally:
            rec.close()
            rec.destroy_node()
            feeder.destroy_node()
    return out, (min(wall), max(wall))


def test_log_time_is_receive_time_and_shows_the_driver_delay(tmp_path):
    from imu_driver.bags.bagio import read_arrays

    out, (w0, w1) = _record(tmp_path)
    a = read_arrays(out)
    imu, mag = a["imu/data_raw"], a["imu/mag"]
    lag_imu = (imu["log_t_ns"] - imu["t_ns"]) * 1e-9
    lag_mag = (mag["log_t_ns"] - mag["t_ns"]) * 1e-9
    # header stamps untouched: exactly what the driver stamped
    np.testing.assert_array_equal(np.diff(imu["t_ns"]), PERIOD_NS)
    assert imu["t_ns"][0] == 1_000_000_000_000 + PERIOD_NS - int(DELAY_S * 1e9)
    # log time (sim clock at receipt) - header stamp = the injected delay, within the clock's step slack
    assert np.all(np.abs(lag_imu - DELAY_S) < TOL_S), (lag_imu.min(), lag_imu.max())
    assert np.all(np.abs(lag_mag) < TOL_S), (lag_mag.min(), lag_mag.max())
    assert np.all(imu["log_t_ns"] >= 1_000_000_000_000)  # sim time, not wall time
    # publish time: the middleware's source timestamp (the publisher's wall clock), not the log time
    for x in (imu, mag):
        assert np.all((x["pub_t_ns"] >= w0 - 1_000_000_000) & (x["pub_t_ns"] <= w1 + 1_000_000_000))
    # the replay tools choose the time base explicitly
    from imu_driver.bags.replay import _summary, load_raw

    _, arr_log = _summary(out, None, "log")
    np.testing.assert_allclose(arr_log["imu/data_raw"]["t"], imu["log_t_ns"] * 1e-9, rtol=0, atol=1e-9)
    _, arr_hdr = _summary(out, None, "header")
    np.testing.assert_allclose(arr_hdr["imu/data_raw"]["t"], imu["t_ns"] * 1e-9, rtol=0, atol=1e-9)
    by_log, _ = load_raw(out, ["imu/data_raw"], "log")
    by_hdr, _ = load_raw(out, ["imu/data_raw"], "header")
    assert [m[1] for m in by_log] == imu["log_t_ns"].tolist()
    assert [m[1] for m in by_hdr] == imu["t_ns"].tolist()


def test_stamp_source_header_makes_log_time_the_header_stamp(tmp_path):
    from imu_driver.bags.bagio import read_arrays

    out, _ = _record(tmp_path, "header", n=20)
    a = read_arrays(out)
    for topic in ("imu/data_raw", "imu/mag"):
        np.testing.assert_array_equal(a[topic]["log_t_ns"], a[topic]["t_ns"])


ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
LATENCY_MAX_S = 0.5  # publish -> receive inside one process: milliseconds; far more is a stall or another clock
RECORDER_ON_SYSTEM_CLOCK = "recorder:\n  ros__parameters:\n    use_sim_time: false\n    auto_sim_time: false\n"


def _suite_bringup(tmp_path, overlay: str | None):
    """Run ``suite-bringup`` (this checkout's code: PYTHONPATH before the installed packages) with the bench, the
    LSM9DS1 and the recorder, in its own DDS domain; returns the bag, its messages as (topic, log_time,
    publish_time) decoded by the ``mcap`` reader, the run's wall-clock window (ns) and the CLI's output."""
    import os
    import subprocess
    import sys

    from mcap.reader import make_reader

    from imu_driver.common.ros_testing import checkout_env

    out = tmp_path / "bag"
    configs = [str(ROOT / "ptu_reference" / "config" / "bringup.yaml")]
    if overlay:
        (tmp_path / "overlay.yaml").write_text(overlay)
        configs.append(str(tmp_path / "overlay.yaml"))
    env = checkout_env(ROS_DOMAIN_ID=str(201 + os.getpid() % 30))  # not the domain of this test process
    args = ["--only", "lsm9ds1_sim", "--duration", "3", "--output", str(out), "--quiet"]
    for c in configs:
        args += ["--config", c]
    exe = __import__("pathlib").Path(sys.executable).with_name("suite-bringup")
    w0 = time.time_ns()
    r = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=240, env=env)
    w1 = time.time_ns()
    assert r.returncode == 0, r.stderr[-3000:]
    msgs = []
    for f in sorted(out.glob("*.mcap")):
        with open(f, "rb") as fh:
            for _schema, channel, m in make_reader(fh).iter_messages():
                msgs.append((channel.topic, m.log_time, m.publish_time))
    return out, msgs, (w0, w1), r.stdout + r.stderr


@pytest.mark.slow
def test_suite_bringup_records_the_middleware_publish_time(tmp_path):
    """Inside suite-bringup (rclpy's EventsExecutor) the recorder writes the middleware's publish time: with the
    recorder on the system clock, log time - publish time is the publish -> receive latency, positive and small,
    on every message that was sent while the recorder was listening (latched /tf_static: sent before it)."""
    _, msgs, _, text = _suite_bringup(tmp_path, RECORDER_ON_SYSTEM_CLOCK)
    assert "without a middleware publish time" not in text  # no fallback to the log time
    live = [(tp, lt, pt) for tp, lt, pt in msgs if tp != "/tf_static"]
    topics = {tp for tp, _, _ in live}
    assert {"/imu/data_raw", "/imu/mag", "/ptu/orientation", "/diagnostics"} <= topics
    assert len(live) > 500
    lat = np.array([lt - pt for _, lt, pt in live]) * 1e-9
    assert np.all(lat > 0), f"{int(np.sum(lat <= 0))} messages with publish time >= log time"
    assert np.all(lat < LATENCY_MAX_S), (np.median(lat), lat.max())
    print(f"publish -> log latency: median {np.median(lat) * 1e3:.2f} ms, max {lat.max() * 1e3:.2f} ms, n={lat.size}")


@pytest.mark.slow
def test_suite_bringup_default_bag_logs_sim_time_and_publishes_system_time(tmp_path):
    """suite-bringup's own configuration (every node on the bench's sim time) is ros2 bag record --use-sim-time:
    log time = sim time at receipt, publish time = the publisher's system clock (rosbag2 records send_timestamp
    from the middleware too), so the two differ by the clocks' offset, never equal."""
    from imu_driver.bags.bagio import read_arrays

    out, msgs, (w0, w1), text = _suite_bringup(tmp_path, None)
    assert "without a middleware publish time" not in text and len(msgs) > 500
    log = np.array([lt for _, lt, _ in msgs])
    pub = np.array([pt for _, _, pt in msgs])
    assert log.max() < 60 * 1_000_000_000  # sim seconds from the bench's start (start_time_s 1 s)
    assert np.all((pub >= w0) & (pub <= w1)), "publish times outside the run's wall-clock window"
    imu = read_arrays(out, ["/imu/data_raw"])["imu/data_raw"]  # the suite's reader gives the same publish times
    np.testing.assert_array_equal(imu["pub_t_ns"], [pt for tp, _, pt in msgs if tp == "/imu/data_raw"])


def test_a_message_without_a_source_timestamp_gets_the_log_time_and_is_counted(tmp_path):
    """Where the middleware gives no source timestamp (0), the publish time is the log time, and the recorder
    counts it (diagnostics, and suite-bringup's bag line); a message with one keeps it."""
    from rclpy.parameter import Parameter
    from rclpy.serialization import serialize_message

    from imu_driver.bags.bagio import read_arrays
    from imu_driver.bags.recorder import RecorderNode
    from imu_driver.common.msg_conv import make_imu, ns_to_stamp
    from imu_driver.common.ros_testing import ros_context

    out = tmp_path / "rec"
    data = serialize_message(make_imu(ns_to_stamp(5_000_000_000), "imu_link", [0.0, 0.0, 0.0], [0.0, 0.0, 9.8]))
    with ros_context() as ctx:
        rec = RecorderNode(
            context=ctx,
            parameter_overrides=[Parameter("output", value=str(out)), Parameter("topics", value="imu/data_raw")],
        )
        try:
            rec._on_msg("/imu/data_raw", data, {"source_timestamp": 0}, 7_000_000_000)  # none from the middleware
            rec._on_msg("/imu/data_raw", data, {"source_timestamp": 7_900_000_000}, 8_000_000_000)
            assert rec.publish_time_fallbacks == 1
            kv = {v.key: v.value for v in rec.diag.publish().status[0].values}
            assert kv["publish_time_from_log_time"] == "1" and kv["publish_time"] == "middleware"
        finally:
            rec.close()
            rec.destroy_node()
    a = read_arrays(out)["imu/data_raw"]
    assert a["log_t_ns"].tolist() == [7_000_000_000, 8_000_000_000]
    assert a["pub_t_ns"].tolist() == [7_000_000_000, 7_900_000_000]
