"""ReplayNode in-process: publishes every message with /clock, honours the rate factor and loops."""
import time

from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from imu_driver.bagio import BagWriter
from imu_driver.common.msg_conv import make_imu, ns_to_stamp, stamp_to_ns
from imu_driver.common.ros_testing import ros_context, spin_until
from imu_driver.replay import ReplayNode


def test_replay_node_rate_clock_loop(tmp_path):
    with BagWriter(tmp_path / "b") as w:
        for k in range(50):  # 0.5 s of 100 Hz data
            t = 5_000_000_000 + k * 10_000_000
            w.write("/imu/data_raw", t, make_imu(ns_to_stamp(t), "imu", [k, 0, 0], [0, 0, 9.8]))
    with ros_context() as ctx:
        got, clock = [], []
        probe = Node("probe", context=ctx)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        probe.create_subscription(Imu, "/imu/data_raw", got.append, qos)
        probe.create_subscription(Clock, "/clock", lambda m: clock.append(stamp_to_ns(m.clock)), 100)
        node = ReplayNode(context=ctx, bag=tmp_path / "b", rate=2.0, loop=True, delay=0.2, wait_for_subscribers=10)
        ex = EventsExecutor(context=ctx)
        ex.add_node(probe)
        ex.add_node(node)
        t0 = time.monotonic()
        assert spin_until(ex, lambda: len(got) >= 50, 20.0)
        first_pass = time.monotonic() - t0
        assert spin_until(ex, lambda: node.loops >= 1 and len(got) >= 60, 20.0)
        assert [m.angular_velocity.x for m in got[:50]] == [float(k) for k in range(50)]
        assert got[50].angular_velocity.x == 0.0  # the loop starts over
        assert clock and clock[0] >= 5_000_000_000 and max(clock) <= 5_490_000_000
        assert first_pass >= 0.2  # 0.49 s of data at x2 (plus the start delay) is not instantaneous
        node.destroy_node()
        probe.destroy_node()
