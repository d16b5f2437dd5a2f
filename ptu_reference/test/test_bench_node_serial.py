"""BenchNode with ``source: serial`` driving the PTU-C46 emulator over a real pty: the profile is played through
the unit, ptu/orientation + ptu/rpy come from the polled positions, no /clock, unit errors in /diagnostics."""

import math
import os

import numpy as np
import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import QuaternionStamped, Vector3Stamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock as ClockMsg  # noqa: E402

from imu_driver.common.msg_conv import msg_to_quat  # noqa: E402
from imu_driver.common.quaternion import quat_to_rpy  # noqa: E402
from imu_driver.common.ros_node import ERROR, OK  # noqa: E402
from imu_driver.common.ros_testing import ros_context, spin_until  # noqa: E402
from ptu_reference.bench.node import BenchNode  # noqa: E402
from ptu_reference.ptu.emulator import EmulatorServer, Faults, PtuModel  # noqa: E402

RES = 185.1428 / 3600.0


def _node(ctx, port, **extra):
    over = [
        Parameter("source", value="serial"),
        Parameter("port", value=port),
        Parameter("profile", value="back_and_forth"),
        Parameter("axis", value="pitch"),
        Parameter("amplitude_deg", value=20.0),
        Parameter("cycles", value=1),
        Parameter("speed_deg_s", value=40.0),
        Parameter("rest_s", value=0.3),
        Parameter("dwell_s", value=0.3),
        Parameter("start_delay_s", value=0.0),
        Parameter("timeout_s", value=0.3),
        Parameter("managed", value=False),
    ]  # the plain start (tests/test_lifecycle.py: managed)
    over += [Parameter(k, value=v) for k, v in extra.items()]
    return BenchNode("ptu_bench", context=ctx, parameter_overrides=over)


@pytest.mark.slow
def test_serial_source_plays_profile_through_emulator():
    with EmulatorServer(PtuModel(), mode="pty", baud=9600) as srv, ros_context() as ctx:
        node = _node(ctx, srv.path)
        sub = rclpy.create_node("sub", context=ctx)
        qs, rpys, clocks, diags = [], [], [], []
        sub.create_subscription(QuaternionStamped, "ptu/orientation", qs.append, 1000)
        sub.create_subscription(Vector3Stamped, "ptu/rpy", rpys.append, 1000)
        sub.create_subscription(ClockMsg, "/clock", clocks.append, 10)
        sub.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 50)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(sub)
        assert spin_until(ex, lambda: node.finished, 30.0), node.serial.state
        assert spin_until(ex, lambda: len(rpys) >= node.published and diags, 5.0)
        assert node.serial.error == "" and node.serial.moves == 2
        pitch = np.degrees([m.vector.y for m in rpys])
        assert abs(pitch.max() - round(20.0 / RES) * RES) < 1e-6  # reaches the commanded position
        assert abs(pitch[-1]) < 1e-9 and pitch.min() > -1e-9
        assert np.all(np.abs(np.round(pitch / RES) * RES - pitch) < 1e-6)  # whole positions: polled, not model
        assert len(rpys) > 50 and clocks == []  # no /clock in serial mode
        q = msg_to_quat(qs[len(qs) // 2].quaternion)
        assert abs(math.degrees(quat_to_rpy(q)[1]) - pitch[len(qs) // 2]) < 1e-6
        stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in rpys])
        assert np.all(np.diff(stamps) > 0) and abs(stamps[-1] - __import__("time").time()) < 30.0  # wall clock
        st = diags[-1].status[0]
        kv = {k.key: k.value for k in st.values}
        assert st.level == b"\x00" and kv["source"] == "serial" and 0 < int(kv["polls"]) <= node.serial.polls
        level, msg, kv = node._status()[0][1:]
        assert level == OK and kv["polls"] == node.serial.polls and kv["timeouts"] == 0 and kv["state"] == "finished"
        node.destroy_node()
        sub.destroy_node()


def test_serial_unit_error_goes_to_diagnostics():
    with EmulatorServer(PtuModel(faults=Faults(limit_hit_next_move="T")), mode="pty") as srv, ros_context() as ctx:
        node = _node(ctx, srv.path)
        sub = rclpy.create_node("sub", context=ctx)
        diags = []
        sub.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 50)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(sub)
        assert spin_until(ex, lambda: any(s.level == b"\x02" for d in diags for s in d.status), 30.0)
        st = [s for d in diags for s in d.status if s.level == b"\x02"][0]
        assert "limit hit" in st.message and "tilt" in st.message
        kv = {k.key: k.value for k in st.values}
        assert int(kv["limit_hits"]) == 1 and kv["state"] == "error"
        node.destroy_node()
        sub.destroy_node()


def test_serial_bad_port_is_reported_not_raised():
    with ros_context() as ctx:
        node = _node(ctx, "/dev/does-not-exist")
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        assert spin_until(ex, lambda: node.serial.error != "", 10.0)
        assert "cannot open /dev/does-not-exist" in node.serial.error
        level, msg, kv = node._status()[0][1:]
        assert level == ERROR and msg.startswith("PTU error")
        node.destroy_node()
