"""`suite` (wheel-only introspection CLI) against real running nodes: the fusion node and the redundancy monitor,
fed by a test publisher in a background thread.  Every wait is bounded (--timeout / --duration)."""

import math
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

from imu_driver.tools import suite_cli  # noqa: E402
from imu_driver.common.msg_conv import make_imu, ns_to_stamp  # noqa: E402
from imu_driver.common.ros_testing import ros_context  # noqa: E402
from nmni_fusion.node import FusionNode  # noqa: E402
from redundancy_monitor.node import MonitorNode  # noqa: E402

ROLL = 0.2  # rad, the static tilt fed to the fusion node
FEED_HZ = 100.0


@pytest.fixture(scope="module")
def graph():
    """FusionNode 'nmni_madgwick' + MonitorNode 'monitor' + a feeder, spun in a thread until the module ends."""
    with ros_context() as ctx:
        fusion = FusionNode(
            "nmni_madgwick",
            context=ctx,
            parameter_overrides=[Parameter("algorithm", value="madgwick"), Parameter("nmni", value=True)],
        )
        monitor = MonitorNode("monitor", context=ctx)
        feeder = rclpy.create_node("feeder", context=ctx)
        pub = feeder.create_publisher(Imu, "imu/data_raw", qos_profile_sensor_data)
        pa = feeder.create_publisher(Vector3Stamped, "channel_a/inclination", 10)
        pb = feeder.create_publisher(Vector3Stamped, "channel_b/inclination", 10)
        g = 9.81
        acc = [0.0, g * math.sin(ROLL), g * math.cos(ROLL)]  # static, rolled by ROLL (REP-103 sensor frame)
        state = {"i": 0}
        t0 = time.time_ns()

        def tick():
            i = state["i"]
            state["i"] += 1
            stamp = ns_to_stamp(t0 + int(i * 1e9 / FEED_HZ))
            pub.publish(make_imu(stamp, "imu_link", [0.0, 0.0, 0.0], acc))
            if i % 2 == 0:
                for p_ in (pa, pb):
                    m = Vector3Stamped()
                    m.header.stamp = stamp
                    m.vector.x, m.vector.y = 0.1, -0.05
                    p_.publish(m)

        feeder.create_timer(1.0 / FEED_HZ, tick)
        ex = SingleThreadedExecutor(context=ctx)
        for n in (fusion, monitor, feeder):
            ex.add_node(n)
        stop = threading.Event()

        def spin():
            while not stop.is_set():
                ex.spin_once(timeout_sec=0.02)

        th = threading.Thread(target=spin, daemon=True)
        th.start()
        end = time.monotonic() + 15.0
        while fusion.counts["published"] < 20 and time.monotonic() < end:
            time.sleep(0.05)
        assert fusion.counts["published"] >= 20, "the fusion node produced no output"
        try:
            yield SimpleNamespace(fusion=fusion, monitor=monitor)
        finally:
            stop.set()
            th.join(timeout=5)
            ex.shutdown(timeout_sec=1.0)
            for n in (fusion, monitor, feeder):
                n.destroy_node()


def run(capsys, *args):
    rc = suite_cli.main(["--timeout", "4", *args])
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.mark.slow
def test_topics_lists_types_publishers_subscribers(graph, capsys):
    rc, out, _ = run(capsys, "topics")
    assert rc == 0
    blocks = {b.split(" [")[0]: b for b in re.split(r"\n(?=/)", out.strip())}
    assert "/imu/data" in blocks, out
    assert "sensor_msgs/msg/Imu" in blocks["/imu/data"]
    assert re.search(r"publishers \(1\): /nmni_madgwick", blocks["/imu/data"])
    assert re.search(r"subscribers \(\d\): .*/nmni_madgwick", blocks["/imu/data_raw"])
    assert "publishers (1): /feeder" in blocks["/imu/data_raw"]
    assert "geometry_msgs/msg/Vector3Stamped" in blocks["/inclination/voted"]
    assert "diagnostic_msgs/msg/DiagnosticStatus" in blocks["/monitor/counters"]


@pytest.mark.slow
def test_echo_once_yaml_and_field(graph, capsys):
    rc, out, err = run(capsys, "echo", "/imu/rpy", "--once")
    assert rc == 0, err
    doc = yaml.safe_load(out.split("\n---")[0])
    assert set(doc) == {"header", "vector"}
    assert math.isfinite(doc["vector"]["x"])
    assert abs(doc["vector"]["x"] - ROLL) < 0.05  # the fused roll of the static tilt
    rc, out, _ = run(capsys, "echo", "/imu/data", "--field", "header.frame_id", "--count", "2")
    assert rc == 0 and out.count("---") == 2 and "imu_link" in out
    rc, out, _ = run(capsys, "echo", "/imu/data", "--field", "orientation_covariance", "--once")
    assert rc == 0 and len(yaml.safe_load(out.split("\n---")[0])) == 9
    rc, _, err = run(capsys, "echo", "/imu/data", "--field", "no_such", "--once")
    assert rc == 1 and "has no field 'no_such'" in err


@pytest.mark.slow
def test_hz_reports_the_rate(graph, capsys):
    rc, out, _ = run(capsys, "hz", "/imu/data", "--duration", "2.2")
    assert rc == 0
    rates = [float(x) for x in re.findall(r"average rate: ([0-9.]+)", out)]
    assert rates, out
    # 100 Hz feed; a loaded 2-core CI box delays timers, so only a loose band is asserted
    assert 40.0 < rates[-1] < 130.0
    m = re.findall(r"min: ([0-9.]+)s max: ([0-9.]+)s std dev: ([0-9.]+)s window: (\d+)", out)[-1]
    assert float(m[0]) <= 1.0 / rates[-1] <= float(m[1]) and int(m[3]) > 10


@pytest.mark.slow
def test_param_list_get_set_and_refusals(graph, capsys):
    rc, out, _ = run(capsys, "param", "list", "/nmni_madgwick")
    assert rc == 0 and "  beta" in out.splitlines() and "  algorithm" in out.splitlines()
    rc, out, _ = run(capsys, "param", "set", "/nmni_madgwick", "beta", "0.05")
    assert rc == 0 and "successful" in out
    rc, out, _ = run(capsys, "param", "get", "/nmni_madgwick", "beta")
    assert rc == 0 and out.strip() == "Double value is: 0.05"
    assert graph.fusion.params.values["MadgwickParams"].beta == pytest.approx(0.05)
    # refused: out of range, wrong type (the ros2 param typing rules: '1' is an integer), read-only, string
    for value, why in (("99.0", "beta"), ("1", "type"), ("abc", "type")):
        rc, _, err = run(capsys, "param", "set", "/nmni_madgwick", "beta", value)
        assert rc == 1 and "failed" in err and why in err.lower(), (value, err)
    assert graph.fusion.params.values["MadgwickParams"].beta == pytest.approx(0.05)  # unchanged
    rc, _, err = run(capsys, "param", "set", "/nmni_madgwick", "algorithm", "mahony")
    assert rc == 1 and "read-only" in err
    rc, out, _ = run(capsys, "param", "get", "/nmni_madgwick", "nmni")
    assert rc == 0 and out.strip() == "Boolean value is: True"


@pytest.mark.slow
def test_unknown_node_topic_service_are_clear_errors(graph, capsys):
    t0 = time.monotonic()
    rc, _, err = suite_cli.main(["--timeout", "3", "param", "list", "/no_such_node"]), *capsys.readouterr()
    assert rc == 1 and err.startswith("suite: error: node '/no_such_node' not found") and "Traceback" not in err
    assert "/nmni_madgwick" in err  # the running nodes are named
    rc, _, err = suite_cli.main(["--timeout", "1", "echo", "/no/such/topic", "--once"]), *capsys.readouterr()
    assert rc == 1 and "topic '/no/such/topic' not found" in err
    rc, _, err = suite_cli.main(["--timeout", "1", "call", "/no_such/service"]), *capsys.readouterr()
    assert rc == 1 and "service '/no_such/service' not found" in err
    assert time.monotonic() - t0 < 30


@pytest.mark.slow
def test_call_trigger_and_refuse_other_types(graph, capsys):
    rc, out, _ = run(capsys, "call", "/monitor/reset")  # the monitor answers success=false unless latched ERROR
    assert rc == 1 and "success: false" in out and "nothing to reset: state is " in out
    rc, out, _ = run(capsys, "call", "/nmni_madgwick/restart_bias_calibration")
    assert rc == 0 and "success: true" in out
    rc, _, err = run(capsys, "call", "/nmni_madgwick/list_parameters")
    assert rc == 1 and "not std_srvs/srv/Trigger" in err


@pytest.mark.slow
def test_diag_table_has_every_node(graph, capsys):
    rc, out, _ = run(capsys, "diag", "--once", "--duration", "4", "--no-color", "--values")
    assert rc == 0
    assert "nmni_madgwick" in out and "monitor" in out
    assert "received:" in out  # the fusion node's counters, with --values
    assert re.search(r"(OK|WARN|ERROR|STALE)", out)
    rc, out, _ = run(capsys, "diag", "--duration", "4", "--no-color")  # the live (rich.Live) path, bounded
    assert rc == 0 and "nmni_madgwick" in out


@pytest.mark.slow
def test_console_script_with_domain_flag(graph):
    """The installed `suite` script, run with a wrong ROS_DOMAIN_ID but --domain set: it sees the graph."""
    exe = Path(sys.executable).with_name("suite")
    if not exe.exists():
        pytest.skip("console script not installed (run scripts/setup.sh)")
    dom = int(os.environ["ROS_DOMAIN_ID"])
    env = dict(os.environ, ROS_DOMAIN_ID=str((dom + 37) % 100 + 100))
    r = subprocess.run(
        [str(exe), "--domain", str(dom), "--timeout", "4", "topics"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    assert "/inclination/voted" in r.stdout
    r = subprocess.run(
        [str(exe), "param", "get", "/nmni_madgwick", "beta", "--timeout", "1"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and "not found" in r.stderr  # other domain: not seen


def test_pure_helpers():
    st = suite_cli.HzStats(window=100)
    for i in range(51):
        st.add(i * 0.02)
    r, mn, mx, sd, n = st.stats()
    assert r == pytest.approx(50.0) and mn == pytest.approx(0.02) and mx == pytest.approx(0.02) and n == 50
    assert sd == pytest.approx(0.0, abs=1e-9)
    kinds = {"true": 1, "2": 2, "2.0": 3, "abc": 4, "[1, 2]": 7, "[1.0, 2.5]": 8, "['a', 'b']": 9}
    for text, typ in kinds.items():
        assert suite_cli.parse_value(text).type == typ, text
    assert suite_cli.main(["--timeout", "-1", "topics"]) == 2
    assert suite_cli.main(["topics", "--timeout", "-1"]) == 2  # global options also after the subcommand
