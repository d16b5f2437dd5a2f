"""`suite` behaves like ros2cli where an integrator notices: QoS adapted to the publisher (a latched /tf_static
reaches `echo`), rates from the first received message in sim time, a clear '/clock is missing', a plain topic
list, plain (unclipped) `diag` output into a pipe, and node waits that follow discovery rather than a fixed 3 s.
Every wait is bounded; the CLI runs in a subprocess (its own DDS participant) on this test's domain."""

import os
import subprocess
import sys
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")
tf2_msgs = pytest.importorskip("tf2_msgs.msg")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import TransformStamped, Vector3Stamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from imu_driver.common.ros_testing import ros_context  # noqa: E402
from imu_driver.tools.suite_cli import HzStats  # noqa: E402

CLI = [sys.executable, "-c", "from imu_driver.tools.suite_cli import console_main; console_main()"]
LONG_NAME = "very_long_namespace_for_the_pipe_test/and_a_long_node_name_that_rich_would_clip: sensor status"


def suite(*args, timeout=60):
    return subprocess.run(CLI + list(args), capture_output=True, text=True, timeout=timeout, env=dict(os.environ))


class Graph:
    """/tf_static (published once, latched), /rate_topic at 20 Hz, /diagnostics with a long name, optional /clock
    running 1:1 from sim time 1000 s."""

    def __init__(self, ctx):
        self.node = rclpy.create_node("ux_graph", context=ctx)
        latched = QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
        )
        self.tf = self.node.create_publisher(tf2_msgs.TFMessage, "/tf_static", latched)
        t = TransformStamped()
        t.header.frame_id, t.child_frame_id = "base_link", "imu_link"
        t.transform.translation.x = 0.25
        t.transform.rotation.w = 1.0
        self.tf.publish(tf2_msgs.TFMessage(transforms=[t]))
        self.rate = self.node.create_publisher(Vector3Stamped, "/rate_topic", 10)
        self.diag = self.node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.clock = self.node.create_publisher(Clock, "/clock", 10)
        self.clock_on = threading.Event()
        self.t0 = time.monotonic()
        self.node.create_timer(0.05, self.tick)
        self.node.create_timer(0.01, self.tick_clock)
        self.node.create_timer(0.5, self.tick_diag)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.stop = threading.Event()
        self.th = threading.Thread(target=self.spin, daemon=True)
        self.th.start()

    def tick(self):
        self.rate.publish(Vector3Stamped())

    def tick_clock(self):
        if self.clock_on.is_set():
            ns = int((1000.0 + time.monotonic() - self.t0) * 1e9)
            m = Clock()
            m.clock.sec, m.clock.nanosec = divmod(ns, 1_000_000_000)
            self.clock.publish(m)

    def tick_diag(self):
        s = DiagnosticStatus(
            level=DiagnosticStatus.WARN,
            name=LONG_NAME,
            message="a message long enough that an 80-column table would cut it somewhere in here",
            hardware_id="hw-with-a-long-identifier",
            values=[KeyValue(key="samples_received_total", value="12345")],
        )
        self.diag.publish(DiagnosticArray(status=[s]))

    def spin(self):
        while not self.stop.is_set():
            self.ex.spin_once(timeout_sec=0.02)

    def close(self):
        self.stop.set()
        self.th.join(timeout=5)
        self.node.destroy_node()


@pytest.fixture(scope="module")
def graph():
    with ros_context() as ctx:
        g = Graph(ctx)
        try:
            time.sleep(1.0)
            yield g
        finally:
            g.close()


@pytest.mark.slow
def test_echo_latched_tf_static(graph):
    time.sleep(1.0)  # the only /tf_static message was published before the CLI existed
    r = suite("echo", "/tf_static", "--once", "--timeout", "10")
    assert r.returncode == 0, r.stderr
    assert "child_frame_id: imu_link" in r.stdout and "x: 0.25" in r.stdout


@pytest.mark.slow
def test_hz_sim_time_from_first_message_and_missing_clock(graph):
    graph.clock_on.clear()
    r = suite("--use-sim-time", "hz", "/rate_topic", "--duration", "4", "--timeout", "3")
    assert r.returncode == 1
    assert "/clock" in r.stderr and "no messages" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    graph.clock_on.set()
    try:
        r = suite("--use-sim-time", "hz", "/rate_topic", "--duration", "4", "--timeout", "5")
    finally:
        graph.clock_on.clear()
    assert r.returncode == 0, r.stderr
    rates = [float(ln.split(":")[1]) for ln in r.stdout.splitlines() if ln.startswith("average rate:")]
    assert rates, r.stdout
    assert abs(rates[0] - 20.0) < 3.0 and abs(rates[-1] - 20.0) < 3.0, rates  # not ~1 Hz from clock 0


@pytest.mark.slow
def test_topics_plain_list(graph):
    r = suite("topics", "--list", "--timeout", "3")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert "/tf_static" in lines and "/rate_topic" in lines
    assert all(ln.startswith("/") and " " not in ln for ln in lines)
    r = suite("topics", "-l", "-t", "--timeout", "3")
    assert "/rate_topic [geometry_msgs/msg/Vector3Stamped]" in r.stdout.splitlines()


@pytest.mark.slow
def test_diag_into_a_pipe_is_plain_and_unclipped(graph):
    r = suite("diag", "--once", "--duration", "2", "-v", "--timeout", "5")
    assert r.returncode == 0, r.stderr
    line = next(ln for ln in r.stdout.splitlines() if LONG_NAME in ln)
    assert line.startswith("WARN ")
    assert "an 80-column table would cut it somewhere in here" in line and "[hw-with-a-long-identifier]" in line
    assert "    samples_received_total: 12345" in r.stdout
    assert not any(c in r.stdout for c in "┃│━─")  # no table drawing
    r = suite("diag", "--duration", "5", "--timeout", "5")  # live mode into a pipe: one line per status
    assert r.returncode == 0 and sum(LONG_NAME in ln for ln in r.stdout.splitlines()) == 1, r.stdout


@pytest.mark.slow
def test_param_get_waits_for_a_node_that_appears_late():
    """The node appears 4.5 s after the CLI started (longer than the 3 s --timeout): found, because the wait
    lasts while discovery has not settled (bounded by 5 x --timeout)."""
    with ros_context() as ctx:
        p = subprocess.Popen(
            CLI + ["param", "get", "/late_node", "answer", "--timeout", "3"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        # another node exists from the start (so 'discovery settled' needs the graph to stay unchanged 3 s),
        # the wanted one joins later, and the graph keeps changing meanwhile (as a starting system does)
        early = rclpy.create_node("early_node", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(early)
        stop = threading.Event()
        th = threading.Thread(
            target=lambda: [ex.spin_once(timeout_sec=0.02) for _ in iter(stop.is_set, True)], daemon=True
        )
        th.start()
        try:
            time.sleep(2.0)
            pub = early.create_publisher(Vector3Stamped, "/starting_up", 10)
            time.sleep(2.5)
            from rclpy.parameter import Parameter

            late = rclpy.create_node(
                "late_node",
                context=ctx,
                parameter_overrides=[Parameter("answer", value=42)],
                automatically_declare_parameters_from_overrides=True,
            )
            ex.add_node(late)
            out, err = p.communicate(timeout=60)
        finally:
            stop.set()
            th.join(timeout=5)
            if p.poll() is None:
                p.kill()
        assert p.returncode == 0, err
        assert "Integer value is: 42" in out
        early.destroy_publisher(pub)
        late.destroy_node()
        early.destroy_node()
    # and a node that never appears is reported within the bound, in one line
    t = time.monotonic()
    r = suite("param", "get", "/no_such_node", "x", "--timeout", "1")
    assert r.returncode == 1 and "node '/no_such_node' not found" in r.stderr
    assert time.monotonic() - t < 5 * 1.0 + 15.0


def test_hz_stats_restart_on_clock_jump():
    h = HzStats()
    for t in (10.0, 10.1, 10.2):
        h.add(t)
    h.add(0.5)  # sim time restarted
    h.add(0.6)
    r = h.stats()
    assert r is not None and abs(r[0] - 10.0) < 1e-6 and r[4] == 1
