"""CiA 410 over CANopen with ROS: the reader node's output, a device in another process, the bringup route.

Cross-process tests use the suite's ``unixhub`` python-can interface (a Unix-domain socket hub: vcan needs a
kernel module this machine lacks, udp_multicast is not loopback traffic).  Every wait is bounded.
"""

import math
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import canopen
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from imu_driver.canbus.reader_node import CanopenInclinometerNode
from imu_driver.common.ros_testing import ros_context, spin_until
from oacp_inclinometer.canopen_device import Cia410Device

BIN = Path(sys.executable).parent


def _levels(arr_list, name):
    out = []
    for arr in arr_list:
        for s in arr.status:
            # diagnostic_updater names "<fully qualified node>: <task>" (the FrequencyStatus checks excluded)
            if s.name.split(": ")[0].rsplit("/", 1)[-1] == name and not s.name.endswith(" rate"):
                out.append(int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level))
    return out


@pytest.mark.slow
def test_reader_node_publishes_the_inclinometer_message_and_diagnostics():
    ch = "n-" + uuid.uuid4().hex[:8]
    net = canopen.Network()
    net.connect(interface="virtual", channel=ch, receive_own_messages=False)
    dev = Cia410Device(4)
    dev.attach(net)
    dev.update(12.5, -7.25)
    dev.boot()
    try:
        with ros_context() as ctx:
            node = CanopenInclinometerNode(
                context=ctx,
                namespace="channel_a",
                parameter_overrides=[
                    Parameter("autostart", value=True),
                    Parameter("interface", value="virtual"),
                    Parameter("channel", value=ch),
                    Parameter("node_id", value=4),
                    Parameter("resolution", value=1),
                    Parameter("frame_id", value="channel_a_link"),
                    Parameter("event_timer_ms", value=20),
                ],
            )
            probe = Node("probe", context=ctx)
            got, diags = [], []
            probe.create_subscription(Vector3Stamped, "/channel_a/inclination", got.append, 10)
            probe.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
            ex = SingleThreadedExecutor(context=ctx)
            ex.add_node(node)
            ex.add_node(probe)
            assert spin_until(ex, lambda: len(got) >= 5 and _levels(diags, "canopen_inclinometer"), 10.0)
            m = got[-1]
            assert m.header.frame_id == "channel_a_link" and m.vector.z == 0.0
            assert m.vector.x == pytest.approx(math.radians(12.5), abs=1e-9)
            assert m.vector.y == pytest.approx(math.radians(-7.25), abs=1e-9)
            now = node.get_clock().now().nanoseconds * 1e-9
            assert abs(now - (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)) < 2.0  # receive-time stamp
            assert spin_until(ex, lambda: _levels(diags, "canopen_inclinometer")[-1] == 0, 5.0)
            dev.set_fault(0x5000, "test")
            assert spin_until(ex, lambda: _levels(diags, "canopen_inclinometer")[-1] == 2, 5.0)
            st = [s for a in diags for s in a.status if s.name == "/channel_a/canopen_inclinometer: CiA 410 reader"][-1]
            assert "EMCY 0x5000" in st.message
            node.destroy_node()
    finally:
        dev.detach()
        net.disconnect()


def _device_proc(ch, node_id=3, rate=50.0):
    exe = BIN / "oacp-canopen-device"
    return subprocess.Popen(
        [
            str(exe),
            "--interface",
            "unixhub",
            "--channel",
            ch,
            "--node-id",
            str(node_id),
            "--source",
            "sim",
            "--rate",
            str(rate),
            "--amplitude",
            "10",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _stop(p):
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
    try:
        out, err = p.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
    return out, err


@pytest.mark.slow
def test_cross_process_device_restart_and_recovery():
    from imu_driver.canbus import unixhub as can_unixhub  # noqa: F401 - registers the interface
    from imu_driver.canbus.reader import ERROR, OK, CanopenReaderParams, Cia410Reader

    ch = "x-" + uuid.uuid4().hex[:8]
    samples = []
    rd = Cia410Reader(
        CanopenReaderParams.from_dict(
            dict(
                interface="unixhub",
                channel=ch,
                node_id=3,
                resolution=10,
                event_timer_ms=0,
                heartbeat_ms=50,
                heartbeat_timeout=0.3,
                error_after=0.6,
                reconnect_period=0.2,
                sdo_timeout=0.5,
            )
        ),
        lambda r, p, t: samples.append((r, p)),
    )
    rd.start()  # this process owns the hub
    p = _device_proc(ch)
    try:
        assert _wait(lambda: rd.configured and len(samples) >= 20, 15.0), rd.status()
        assert all(abs(r) <= 10.0 + 0.005 and abs(q) <= 5.0 + 0.005 for r, q in samples)
        # one-step resolution: every sample is a multiple of 0.01 deg
        assert all(abs(r * 100 - round(r * 100)) < 1e-6 for r, _ in samples)
        out, err = _stop(p)  # device process ends
        assert "tpdo_sent" in out and "Traceback" not in err
        assert _wait(lambda: rd.status()[0] == ERROR, 3.0) and "heartbeat lost" in rd.status()[1]
        n = len(samples)
        p = _device_proc(ch)  # restart: boot-up -> configured and started again
        assert _wait(lambda: rd.status()[0] == OK and len(samples) > n + 10, 15.0), rd.status()
        assert rd.counts["configured"] >= 2
    finally:
        _stop(p)
        rd.close()


def _wait(pred, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.02)
    return bool(pred())


def test_device_cli_bad_input_one_line():
    exe = BIN / "oacp-canopen-device"
    r = subprocess.run(
        [str(exe), "--interface", "virtual", "--channel", "c", "--node-id", "200", "--source", "sim"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "node-id" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run(
        [str(exe), "--interface", "socketcan", "--channel", "nocan9", "--node-id", "3", "--source", "sim"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert r.returncode == 2 and "cannot open socketcan nocan9" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run(
        [
            str(exe),
            "--interface",
            "virtual",
            "--channel",
            "c",
            "--node-id",
            "3",
            "--source",
            "sim",
            "--eds",
            "/nonexistent.eds",
        ],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert r.returncode == 2 and "cannot read EDS" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_bringup_routes_channel_a_through_canopen():
    from ptu_reference.bringup import run as B

    overlay = B.load_param_file(B.DEFAULT_CONFIG.parent / "bringup_canopen.yaml")
    assert overlay["/suite_bringup"]["canopen_channel"] == "channel_a"
    files = [B.load_param_file(B.DEFAULT_CONFIG)]
    with ros_context() as ctx:
        b = B.Bringup(
            context=ctx,
            files=files,
            log=lambda m: None,
            options=dict(
                record=False,
                profile="static",
                rate_factor=2.0,
                **overlay["/suite_bringup"],
                only=["lis2dw12_sim", "inclinometer", "canopen_device", "canopen_inclinometer", "monitor"],
            ),
        )
        b.create()
        names = set(b.nodes)
        assert {
            "/channel_a/canopen_device",
            "/channel_a/canopen_inclinometer",
            "/channel_a/inclinometer",
            "/channel_b/inclinometer",
            "/monitor",
        } <= names, names
        local, crossed = [], []
        probe = Node("probe", context=ctx)
        probe.create_subscription(Vector3Stamped, "/channel_a/inclination_local", lambda m: local.append(m), 1000)
        probe.create_subscription(Vector3Stamped, "/channel_a/inclination", lambda m: crossed.append(m), 1000)
        ex = SingleThreadedExecutor(context=ctx)
        for n in list(b.nodes.values()) + [probe]:
            ex.add_node(n)
        try:
            assert spin_until(ex, lambda: b.bench.sim_time_s >= 8.0, 60.0)
            dev = b.nodes["/channel_a/canopen_device"].device
            rd = b.nodes["/channel_a/canopen_inclinometer"]
            mon = b.nodes["/monitor"]
            info = (
                dev.counts,
                rd.published,
                len(local),
                mon.rx,
                mon.voted_count,
                b.bench.sim_time_s,
                mon.core.state_name,
                mon.core.counters(),
            )
            assert rd.core.configured and dev.counts["tpdo_sent"] >= len(local) - 5 > 60, info
            assert rd.published >= dev.counts["tpdo_sent"] - 5, info
            assert mon.rx[0] > 60 and mon.rx[1] > 60, info  # the monitor compared CAN data with channel B
            # the sample time crossed the bus (0x1013): the channels pair by the times the samples were taken
            assert mon.voted_count >= 0.8 * min(mon.rx), info
            from redundancy_monitor.core import ERROR as MON_ERROR, FAULT

            assert mon.core.state not in (FAULT, MON_ERROR)
            # what crossed the bus is the local output quantised to 0.01 deg, in order (find the alignment)
            lr = [(m.vector.x, m.vector.y) for m in local]
            cr = [(m.vector.x, m.vector.y) for m in crossed]
            step = math.radians(0.01)
            best = None
            for d in range(0, 20):
                seg = cr[5:65]
                ok = all(
                    abs(a[0] - b_[0]) <= step / 2 + 1e-9 and abs(a[1] - b_[1]) <= step / 2 + 1e-9
                    for a, b_ in zip(seg, lr[5 + d : 65 + d])
                )
                if ok and len(seg) == 60 and len(lr) >= 65 + d:
                    best = d
                    break
            assert best is not None, "CAN output is not the local output quantised to 0.01 deg"
            # every crossed sample carries the stamp of a local sample (0x1013 is in µs)
            us = lambda m: (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) // 1000  # noqa: E731
            local_us = {us(m) for m in local}
            off = [us(c) for c in crossed[5:] if us(c) not in local_us]
            assert not off, f"{len(off)} of {len(crossed) - 5} crossed stamps are no local sample time"
        finally:
            b.destroy()
            probe.destroy_node()


def test_bringup_rejects_unknown_canopen_channel():
    from ptu_reference.bringup import run as B

    with pytest.raises(ValueError, match="canopen_channel"):
        B.Bringup(options=dict(canopen_channel="channel_c")).create()


def test_device_node_monitor_error_sensor_fault_and_bad_input():
    from diagnostic_msgs.msg import DiagnosticStatus

    from oacp_inclinometer.canopen_device_node import CanopenDeviceNode

    ch = "d-" + uuid.uuid4().hex[:8]
    with ros_context() as ctx:
        node = CanopenDeviceNode(
            context=ctx,
            namespace="channel_a",
            parameter_overrides=[
                Parameter("interface", value="virtual"),
                Parameter("channel", value=ch),
                Parameter("node_id", value=8),
                Parameter("input_timeout", value=0.3),
            ],
        )
        pub_node = Node("src", context=ctx)
        pub = pub_node.create_publisher(Vector3Stamped, "/channel_a/inclination", 10)
        dpub = pub_node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(pub_node)
        dev = node.device
        try:
            assert node.network is not None and dev.state == "PRE-OPERATIONAL"
            m = Vector3Stamped()
            m.vector.x, m.vector.y = math.radians(3.0), math.radians(-2.0)
            assert spin_until(ex, lambda: (pub.publish(m), dev.counts["samples"] > 0)[1], 5.0)
            assert dev.physical["long"] == pytest.approx(3.0) and 0x5000 not in dev.faults
            m.vector.x = float("nan")
            n = node.counts["rejected"]
            assert spin_until(ex, lambda: (pub.publish(m), node.counts["rejected"] > n)[1], 5.0)
            assert dev.physical["long"] == pytest.approx(3.0)  # the NaN never entered the device
            assert spin_until(ex, lambda: 0x5000 in dev.faults, 3.0)  # input stale -> sensor fault EMCY
            arr = DiagnosticArray()
            st = DiagnosticStatus(name="monitor", level=DiagnosticStatus.ERROR, message="ERROR latched")
            arr.status.append(st)
            assert spin_until(ex, lambda: (dpub.publish(arr), 0xFF10 in dev.faults)[1], 5.0)
            assert dev.error_register() == 0x81
            st.level = DiagnosticStatus.OK
            assert spin_until(ex, lambda: (dpub.publish(arr), 0xFF10 not in dev.faults)[1], 5.0)
        finally:
            node.destroy_node()
            pub_node.destroy_node()


def test_shipped_canopen_yaml_files_equal_the_specs():
    from imu_driver.canbus.reader_node import config_yaml as reader_yaml
    from oacp_inclinometer.canopen_device_node import config_yaml as device_yaml

    root = Path(__file__).resolve().parents[1]
    assert (root / "imu_driver" / "config" / "canopen_inclinometer.yaml").read_text() == reader_yaml()
    assert (root / "oacp_inclinometer" / "config" / "canopen_device.yaml").read_text() == device_yaml()
