"""Managed (lifecycle) device nodes against the emulated devices: the LSM9DS1 / LIS2DW12 drivers on their
register-level emulators, the CiA 410 reader against a canopen device on a virtual CAN bus, the PTU bench (sim
and serial).  Checked: the full transition sequence with the topics publishing only while active, a device that
fails configure (wrong WHO_AM_I, absent CAN node, no PTU on the port) ends in unconfigured with the reason and
can be retried, an error while active goes through ErrorProcessing back to unconfigured, ``managed:=false``
starts active, and ``suite lifecycle`` drives the transitions through the lifecycle_msgs services.
Every wait is bounded."""

import errno
import threading
import uuid

import numpy as np
import pytest
from geometry_msgs.msg import Vector3Stamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import TransitionCallbackReturn as R
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu
from std_msgs.msg import Header

from imu_driver.common.msg_conv import ns_to_stamp
from imu_driver.common.ros_node import ERROR, WARN, _level_int
from imu_driver.common.ros_testing import ros_context, spin_until
from imu_driver.hw.node import Lis2dw12Node, Lsm9ds1Node
from ptu_reference.bench.node import BenchNode

OK_, FAIL_, ERR_ = R.SUCCESS, R.FAILURE, R.ERROR


def _truth(t_ns: int) -> Imu:
    m = Imu(header=Header(stamp=ns_to_stamp(t_ns), frame_id="s"))
    m.orientation.w = 1.0
    return m


class _Truth:
    """Feeds an emulated driver node static truth at 400 Hz (sim time), as the bench would."""

    def __init__(self, node, t0=2_000_000_000):
        self.node, self.t = node, t0

    def __call__(self, seconds):
        end = self.t + int(seconds * 1e9)
        while self.t < end:
            self.t += 2_500_000
            self.node._on_truth(_truth(self.t))


def _level(node):
    return _level_int(node._status()[0][1])


@pytest.mark.parametrize("cls", [Lsm9ds1Node, Lis2dw12Node])
def test_driver_transitions_publish_only_while_active(cls):
    with ros_context() as ctx:
        node = cls(node_name="drv", context=ctx, parameter_overrides=[Parameter("bus", value="emulated")])
        probe = Node("probe", context=ctx)
        got = []
        probe.create_subscription(Imu, "/imu/data_raw", got.append, 1000)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(probe)
        feed = _Truth(node)
        try:
            assert node.lc_state == "unconfigured" and _level(node) == _level_int(WARN)
            feed(0.3)  # unconfigured: nothing read, nothing sent
            assert node.counts["imu"] == 0 and node.transport is None
            assert node.trigger_configure() == OK_ and node.lc_state == "inactive" and node.connected
            feed(0.3)  # inactive: the chip samples, nothing published
            assert node.counts["imu"] == 0 and _level(node) == _level_int(WARN)
            assert node.trigger_activate() == OK_ and node.lc_state == "active"
            assert spin_until(ex, lambda: probe.count_publishers("/imu/data_raw") == 1, 5.0)
            feed(0.5)
            n_active = node.counts["imu"]
            odr = node.chip_params.odr_hz
            assert 0.4 * odr <= n_active <= 0.5 * odr + 40  # 0.5 s of samples (+ the FIFO of inactive)
            assert spin_until(ex, lambda: len(got) >= n_active, 5.0)
            assert abs(np.mean([m.linear_acceleration.z for m in got]) - 9.80665) < 0.05  # at rest, z up
            assert node.trigger_deactivate() == OK_ and node.lc_state == "inactive"
            feed(0.3)
            assert node.counts["imu"] == n_active  # deactivated: silent
            spin_until(ex, lambda: False, 0.3)
            assert len(got) == n_active
            assert node.trigger_activate() == OK_
            feed(0.3)
            assert node.counts["imu"] > n_active  # resumed
            assert node.trigger_deactivate() == OK_ and node.trigger_cleanup() == OK_
            assert node.lc_state == "unconfigured" and node.transport is None  # bus closed
            assert node.trigger_configure() == OK_ and node.trigger_shutdown() == OK_
            assert node.lc_state == "finalized" and node.transport is None
        finally:
            node.destroy_node()
            probe.destroy_node()


def test_wrong_who_am_i_fails_configure_clearly_and_can_be_retried():
    with ros_context() as ctx:
        node = Lsm9ds1Node(node_name="who", context=ctx, parameter_overrides=[Parameter("bus", value="emulated")])
        try:
            node.emulator.faults.who_am_i = 0x00
            for _ in range(2):
                assert node.trigger_configure() == FAIL_ and node.lc_state == "unconfigured"
                level, msg = node._status()[0][1:3]
                assert _level_int(level) == _level_int(ERROR)
                assert "configure failed" in msg and "WHO_AM_I 0x00, expected 0x68" in msg
                assert node.transport is None  # nothing left open
            node.emulator.faults.who_am_i = None  # the right chip answers: configure works
            assert node.trigger_configure() == OK_ and node.trigger_activate() == OK_
            feed = _Truth(node)
            feed(0.3)
            assert node.counts["imu"] > 20 and node.lc_error == ""
            assert node.lc_counts["configure_failures"] == 2
        finally:
            node.destroy_node()


def test_bus_error_while_active_goes_to_error_processing_and_recovers_after_configure():
    with ros_context() as ctx:
        node = Lis2dw12Node(
            node_name="err",
            context=ctx,
            parameter_overrides=[
                Parameter("bus", value="emulated"),
                Parameter("autostart", value=True),
                Parameter("error_timeout_s", value=0.5),
            ],
        )
        try:
            assert node.lc_state == "active"  # autostart
            feed = _Truth(node)
            feed(0.3)
            assert node.counts["imu"] > 5
            node.emulator.faults.nack_errno = errno.EREMOTEIO  # the chip stops answering
            feed(0.3)
            assert node.lc_state == "active" and not node.connected  # still recovering in place
            feed(0.5)  # > error_timeout_s without data
            assert node.lc_counts["lifecycle_errors"] == 1  # on_error ran (ErrorProcessing)
            assert node.lc_state == "unconfigured" and node.transport is None
            level, msg = node._status()[0][1:3]
            assert _level_int(level) == _level_int(ERROR) and "Remote I/O" in msg and "error while active" in msg
            n = node.counts["imu"]
            feed(0.2)
            assert node.counts["imu"] == n  # nothing published in unconfigured
            assert node.trigger_configure() == FAIL_  # still broken: configure says so
            node.emulator.faults.nack_errno = 0
            assert node.bring_up()  # repaired: configure + activate
            feed(0.3)
            assert node.counts["imu"] > n + 5 and node.lc_state == "active" and node.lc_error == ""
        finally:
            node.destroy_node()


def test_short_fault_recovers_in_place_without_leaving_active():
    with ros_context() as ctx:
        node = Lsm9ds1Node(
            node_name="short",
            context=ctx,
            parameter_overrides=[Parameter("bus", value="emulated"), Parameter("autostart", value=True)],
        )
        try:
            feed = _Truth(node)
            feed(0.3)
            node.emulator.faults.nack_errno = errno.ETIMEDOUT
            feed(0.3)  # < error_timeout_s (5 s)
            node.emulator.faults.nack_errno = 0
            n = node.counts["imu"]
            feed(1.0)
            assert node.lc_state == "active" and node.connected and node.counts["imu"] > n + 50
            assert node.counts["reconnects"] >= 1 and node.lc_counts["lifecycle_errors"] == 0
        finally:
            node.destroy_node()


def test_unmanaged_start_is_active_at_once():
    with ros_context() as ctx:
        node = Lsm9ds1Node(
            node_name="plain",
            context=ctx,
            parameter_overrides=[Parameter("bus", value="emulated"), Parameter("managed", value=False)],
        )
        try:
            assert node.lc_state == "active" and not node.connected  # connects at the first poll, as before
            _Truth(node)(0.3)
            assert node.connected and node.counts["imu"] > 20 and node.counts["reconnects"] == 0
        finally:
            node.destroy_node()


def test_bench_pauses_while_inactive_and_resumes():
    with ros_context() as ctx:
        node = BenchNode(
            "bench_lc",
            context=ctx,
            parameter_overrides=[
                Parameter("profile", value="static"),
                Parameter("start_delay_s", value=0.0),
                Parameter("real_time_factor", value=1.0),
            ],
        )
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        try:
            spin_until(ex, lambda: False, 0.3)
            assert node.published == 0 and node.lc_state == "unconfigured"
            assert node.bring_up()
            assert spin_until(ex, lambda: node.published > 20, 5.0)
            assert node.trigger_deactivate() == OK_
            n, t = node.published, node.sim_time_s
            spin_until(ex, lambda: False, 0.4)
            assert node.published == n and node.sim_time_s == t  # paused: sim time stands still
            assert node.trigger_activate() == OK_
            assert spin_until(ex, lambda: node.published > n + 20, 5.0)
            assert node.sim_time_s < t + 1.0  # resumed where it stopped, no jump
            assert node.trigger_deactivate() == OK_ and node.trigger_cleanup() == OK_
            assert node.trigger_configure() == OK_ and node.core.next_index == 0  # cleanup: the profile restarts
        finally:
            node.destroy_node()


def test_bench_serial_without_a_unit_fails_configure():
    with ros_context() as ctx:
        node = BenchNode(
            "bench_ser",
            context=ctx,
            parameter_overrides=[
                Parameter("source", value="serial"),
                Parameter("port", value="/dev/does-not-exist"),
                Parameter("timeout_s", value=0.2),
            ],
        )
        try:
            assert node.trigger_configure() == FAIL_ and node.lc_state == "unconfigured"
            level, msg = node._status()[0][1:3]
            assert _level_int(level) == _level_int(ERROR) and "/dev/does-not-exist" in msg, msg
            assert node.serial is None and node.ptu is None
        finally:
            node.destroy_node()


def test_bench_serial_configure_checks_the_unit_and_plays_when_active():
    from ptu_reference.ptu.emulator import EmulatorServer, PtuModel

    with EmulatorServer(PtuModel(), mode="pty", baud=9600) as srv, ros_context() as ctx:
        node = BenchNode(
            "bench_ser2",
            context=ctx,
            parameter_overrides=[
                Parameter("source", value="serial"),
                Parameter("port", value=srv.path),
                Parameter("profile", value="back_and_forth"),
                Parameter("amplitude_deg", value=5.0),
                Parameter("cycles", value=1),
                Parameter("speed_deg_s", value=40.0),
                Parameter("rest_s", value=0.1),
                Parameter("dwell_s", value=0.1),
                Parameter("start_delay_s", value=0.0),
                Parameter("timeout_s", value=0.3),
            ],
        )
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        try:
            assert node.trigger_configure() == OK_ and node.ptu is not None and node.serial is None
            spin_until(ex, lambda: False, 0.2)
            assert node.published == 0  # configured: the unit does not move
            assert node.trigger_activate() == OK_ and node.serial is not None
            assert spin_until(ex, lambda: node.published > 5, 20.0), node.serial.state
            assert node.trigger_deactivate() == OK_ and node.serial is None
            assert node.trigger_cleanup() == OK_ and node.ptu is None
        finally:
            node.destroy_node()


# ---- CiA 410 reader -----------------------------------------------------------------------------------------
canopen = pytest.importorskip("canopen")


def _can_device(ch, node_id=5):
    from oacp_inclinometer.canopen_device import Cia410Device

    net = canopen.Network()
    net.connect(interface="virtual", channel=ch, receive_own_messages=False)
    dev = Cia410Device(node_id)
    dev.attach(net)
    dev.update(3.5, -1.25)
    dev.boot()
    return net, dev


def _reader(ctx, ch, node_id=5, **extra):
    from imu_driver.canbus.reader_node import CanopenInclinometerNode

    over = [
        Parameter("interface", value="virtual"),
        Parameter("channel", value=ch),
        Parameter("node_id", value=node_id),
        Parameter("resolution", value=10),
        Parameter("event_timer_ms", value=20),
        Parameter("sdo_timeout", value=0.2),
    ]
    over += [Parameter(k, value=v) for k, v in extra.items()]
    return CanopenInclinometerNode(context=ctx, parameter_overrides=over)


@pytest.mark.slow
def test_canopen_reader_absent_node_fails_configure_then_works_once_it_is_there():
    ch = "lc-" + uuid.uuid4().hex[:8]
    with ros_context() as ctx:
        node = _reader(ctx, ch)
        probe = Node("probe", context=ctx)
        got = []
        probe.create_subscription(Vector3Stamped, "/inclination", got.append, 100)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(probe)
        net = dev = None
        try:
            assert node.trigger_configure() == FAIL_ and node.lc_state == "unconfigured"  # nobody on the bus
            level, msg = node._status()[0][1:3]
            assert _level_int(level) == _level_int(ERROR) and "no SDO response from node 5" in msg, msg
            net, dev = _can_device(ch)  # the device appears: retry
            assert node.trigger_configure() == OK_ and node.lc_state == "inactive"
            spin_until(ex, lambda: False, 0.3)
            assert got == [] and node.published == 0  # inactive: TPDOs arrive, nothing published
            assert node.trigger_activate() == OK_
            assert spin_until(ex, lambda: len(got) >= 5, 5.0)
            assert got[-1].vector.x == pytest.approx(np.radians(3.5), abs=1e-9)
            assert node.trigger_deactivate() == OK_
            spin_until(ex, lambda: False, 0.2)
            n = len(got)
            spin_until(ex, lambda: False, 0.3)
            assert len(got) == n  # deactivated: silent
            assert node.trigger_cleanup() == OK_ and not node.core.connected
        finally:
            node.destroy_node()
            probe.destroy_node()
            if dev is not None:
                dev.detach()
                net.disconnect()


@pytest.mark.slow
def test_canopen_link_lost_while_active_goes_to_error_processing():
    ch = "lc-" + uuid.uuid4().hex[:8]
    net, dev = _can_device(ch, node_id=6)
    detached = [False]
    try:
        with ros_context() as ctx:
            node = _reader(ctx, ch, node_id=6, autostart=True, error_timeout_s=0.3, heartbeat_ms=50)
            ex = SingleThreadedExecutor(context=ctx)
            ex.add_node(node)
            try:
                assert node.lc_state == "active"
                assert spin_until(ex, lambda: node.published >= 3, 5.0)
                dev.detach()  # the device goes silent (no heartbeat, no TPDO)
                detached[0] = True
                assert spin_until(ex, lambda: node.lc_state == "unconfigured", 5.0)
                level, msg = node._status()[0][1:3]
                assert (
                    _level_int(level) == _level_int(ERROR) and "heartbeat lost" in msg and "error while active" in msg
                ), msg
                assert not node.core.connected  # cleaned up: the bus is closed
                assert node.lc_counts["lifecycle_errors"] == 1
            finally:
                node.destroy_node()
    finally:
        if not detached[0]:
            dev.detach()
        net.disconnect()


# ---- suite lifecycle (the lifecycle_msgs services, as ros2 lifecycle) -------------------------------------
@pytest.mark.slow
def test_suite_lifecycle_command_drives_a_driver_node(capsys):
    from imu_driver.tools.suite_cli import main as suite
    import os

    with ros_context() as ctx:
        node = Lsm9ds1Node(node_name="cli_drv", context=ctx, parameter_overrides=[Parameter("bus", value="emulated")])
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        stop = threading.Event()
        th = threading.Thread(
            target=lambda: [ex.spin_once(timeout_sec=0.02) for _ in iter(stop.is_set, True)], daemon=True
        )
        th.start()
        dom = int(os.environ.get("ROS_DOMAIN_ID", "0"))
        args = ["--domain", str(dom), "--timeout", "10", "lifecycle", "/cli_drv"]
        try:
            assert suite(args + ["get"]) == 0
            assert capsys.readouterr().out.strip() == "unconfigured [1]"
            assert suite(args + ["activate"]) == 1  # not possible from unconfigured
            assert "cannot activate" in capsys.readouterr().err
            node.emulator.faults.who_am_i = 0x12
            assert suite(args + ["configure"]) == 1
            err = capsys.readouterr().err
            assert err.count("\n") == 1 and "unconfigured" in err and "WHO_AM_I 0x12" in err, err
            node.emulator.faults.who_am_i = None
            for action, state in (
                ("configure", "inactive"),
                ("activate", "active"),
                ("deactivate", "inactive"),
                ("cleanup", "unconfigured"),
                ("shutdown", "finalized"),
            ):
                assert suite(args + [action]) == 0, capsys.readouterr().err
                assert f"is {state} [" in capsys.readouterr().out
                assert node.lc_state == state
            assert suite(["--domain", str(dom), "--timeout", "1", "lifecycle", "/nobody", "get"]) == 1
            assert "not found" in capsys.readouterr().err
        finally:
            stop.set()
            th.join(timeout=5.0)
            node.destroy_node()


# ---- suite-bringup takes the managed nodes to active ------------------------------------------------------
def test_bringup_activates_the_managed_nodes_and_refuses_one_that_fails_configure():
    from ptu_reference.bringup import run as B

    opts = dict(sensors="emulated", only=["lsm9ds1", "lis2dw12"], record=False, profile="static")
    with ros_context() as ctx:
        b = B.Bringup(context=ctx, options=opts, log=lambda m: None)
        try:
            b.create()
            managed = {k: n for k, n in b.nodes.items() if hasattr(n, "lc_state")}
            assert set(managed) == {"/ptu_bench", "/lsm9ds1", "/channel_a/lis2dw12", "/channel_b/lis2dw12"}
            assert all(n.lc_state == "active" for n in managed.values())
        finally:
            b.destroy()
        bad = [{"/lsm9ds1": {"bus": "i2c", "i2c_bus": 250}}]  # no such bus here: configure fails
        b = B.Bringup(context=ctx, files=bad, options=opts, log=lambda m: None)
        try:
            with pytest.raises(B.ConfigError) as ei:
                b.create()
            msg = str(ei.value)
            assert "\n" not in msg and msg.startswith("/lsm9ds1: not activated (unconfigured): configure failed")
            assert "i2c-250" in msg
        finally:
            b.destroy()
