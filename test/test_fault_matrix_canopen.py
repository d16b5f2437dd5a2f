"""Fault matrix, CANopen CiA 410 rows: the REAL reader node against the suite's emulated device, in-process.

Same contract as ``test/test_fault_matrix.py``: each row reproduces the fault, asserts the expected /diagnostics
level and message within 2 s (wall; read over DDS), that no implausible value reaches ``inclination``, the
recovery, the counters in the diagnostics values, and that nothing printed a traceback.

The device (``oacp_inclinometer.canopen_device.Cia410Device``, node id 10) and the reader node
(``CanopenInclinometerNode``) share a python-can ``virtual`` bus; "another master" is a second
``canopen.Network`` or a raw python-can bus on it (its frames are seen by the reader as on a real segment).
Row 9 runs ``oacp-canopen-device`` as a process on the suite's ``unixhub`` bus and takes the hub away.
"""

from __future__ import annotations

import math
import select
import signal
import struct
import subprocess
import sys
import time
import uuid

import can
import canopen
import pytest

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from imu_driver.canbus.canopen410 import profile_od  # noqa: E402
from imu_driver.canbus.reader_node import CanopenInclinometerNode  # noqa: E402
from imu_driver.common.ros_node import level_name  # noqa: E402
from imu_driver.common.ros_testing import ros_context, spin_for, spin_until  # noqa: E402
from oacp_inclinometer.canopen_device import Cia410Device  # noqa: E402

NODE_ID = 10
DIAG_DEADLINE_S = 2.0
TRUTH = (12.34, -5.67)  # deg, what the device measures
STATUS = "/channel_a/canopen_inclinometer: CiA 410 reader"


class CanRig:
    """Device + reader node on one virtual bus; collects the node's output and its /diagnostics."""

    def __init__(self, ctx, **params):
        self.channel = "fm-" + uuid.uuid4().hex[:10]
        self.dev_net = canopen.Network()
        self.dev_net.connect(interface="virtual", channel=self.channel, receive_own_messages=False)
        self.dev = Cia410Device(NODE_ID)
        self.dev.attach(self.dev_net)
        self.dev.update(*TRUTH)
        self.dev.boot()
        # a managed node taken to active; these rows check the reader's own recovery in place, so a long fault
        # does not end the activation (error_timeout_s 0; test/test_lifecycle.py checks the ErrorProcessing path)
        over = dict(
            interface="virtual",
            channel=self.channel,
            node_id=NODE_ID,
            event_timer_ms=20,
            heartbeat_ms=50,
            autostart=True,
            error_timeout_s=0.0,
        )
        over.update(params)
        self.node = CanopenInclinometerNode(
            context=ctx, namespace="channel_a", parameter_overrides=[Parameter(k, value=v) for k, v in over.items()]
        )
        self.probe = rclpy.create_node("canopen_fault_probe", context=ctx)
        self.out: list[tuple[float, Vector3Stamped]] = []
        self.diags: list[tuple[float, object]] = []
        self.probe.create_subscription(
            Vector3Stamped, "/channel_a/inclination", lambda m: self.out.append((time.monotonic(), m)), 1000
        )
        self.probe.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 100)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.ex.add_node(self.probe)
        self.others: list = []

    def _on_diag(self, arr):
        for s in arr.status:
            if s.name == STATUS:
                self.diags.append((time.monotonic(), s))

    def up(self):
        """Configured, receiving, OK."""
        self.wait_level("OK", f"receiving from node {NODE_ID}", timeout=15.0)
        assert spin_until(self.ex, lambda: len(self.out) >= 5, 5.0)

    def wait_level(self, level, text=None, since=None, timeout=DIAG_DEADLINE_S):
        since = time.monotonic() if since is None else since

        def find():
            for t, s in self.diags:
                if t >= since and level_name(s.level) == level and (text is None or text in s.message):
                    return s
            return None

        spin_until(self.ex, lambda: find() is not None, max(0.0, since + timeout - time.monotonic()))
        s = find()
        seen = [(level_name(x.level), x.message) for t, x in self.diags if t >= since][-5:]
        assert s is not None, f"no {level} '{text}' within {timeout} s; seen {seen}"
        return s

    def other_master(self):
        net = canopen.Network()
        net.connect(interface="virtual", channel=self.channel, receive_own_messages=False)
        n = net.add_node(NODE_ID, profile_od(NODE_ID))
        n.sdo.RESPONSE_TIMEOUT = 0.5
        self.others.append(net)
        return n

    def raw_bus(self):
        b = can.Bus(interface="virtual", channel=self.channel, receive_own_messages=False)
        self.others.append(b)
        return b

    def outputs_deg(self, since=0.0):
        return [(math.degrees(m.vector.x), math.degrees(m.vector.y)) for t, m in self.out if t >= since]

    def close(self):
        for o in self.others:
            (o.disconnect if isinstance(o, canopen.Network) else o.shutdown)()
        self.ex.shutdown()
        self.probe.destroy_node()
        self.node.destroy_node()
        self.dev.detach()
        self.dev_net.disconnect()


def kv(status) -> dict:
    return {v.key: v.value for v in status.values}


def near_truth(samples, tol):
    return all(abs(a - TRUTH[0]) <= tol and abs(b - TRUTH[1]) <= tol for a, b in samples)


@pytest.fixture
def rig(capfd):
    made = []

    def make(**params):
        r = CanRig(ctx_holder[0], **params)
        made.append(r)
        return r

    with ros_context() as ctx:
        ctx_holder = [ctx]
        yield make
        for r in made:
            r.close()
    err = capfd.readouterr().err
    assert "Traceback" not in err, err


@pytest.mark.slow
def test_canopen_saturated_tpdo_is_dropped_not_published(rig):
    """Item 5: a TPDO1 with raw +32767/-32768 (327.67 deg at 0.01 deg): dropped, counted, WARN naming it;
    nothing beyond +-180 deg on the output; OK again after the hold."""
    r = rig()
    r.up()
    t_fault = time.monotonic()
    r.raw_bus().send(
        can.Message(arbitration_id=0x180 + NODE_ID, data=struct.pack("<hh", 32767, -32768), is_extended_id=False)
    )
    s = r.wait_level("WARN", "TPDO1 samples out of range dropped", since=t_fault)
    assert "saturated" in s.message and int(kv(s)["saturated"]) == 1
    assert all(abs(a) <= 180.0 and abs(b) <= 180.0 for a, b in r.outputs_deg())
    assert near_truth(r.outputs_deg(), 0.005 + 1e-9)
    r.wait_level("OK", f"receiving from node {NODE_ID}", since=time.monotonic(), timeout=3.0)


@pytest.mark.slow
@pytest.mark.parametrize("how", ["disabled", "sync_without_producer"])
def test_canopen_tpdo_silent_while_heartbeat_alive(rig, how):
    """Item 6: TPDO1 disabled (0x1800:01 bit 31) or switched to SYNC transmission with no SYNC producer, the
    heartbeat alive: ERROR naming the cause within 2 s; OK again when another master undoes it."""
    r = rig()
    r.up()
    other = r.other_master()
    t_fault = time.monotonic()
    if how == "disabled":
        other.sdo[0x1800][1].raw = 0x80000000 | (0x180 + NODE_ID)
        s = r.wait_level("ERROR", "TPDO1 disabled on the device", since=t_fault)
    else:
        other.sdo[0x1800][2].raw = 1
        s = r.wait_level("ERROR", "no SYNC on the bus", since=t_fault)
    assert float(kv(s)["heartbeat_age_s"]) < 0.5  # the heartbeat is alive all along
    n = len(r.out)
    t_fix = time.monotonic()
    if how == "disabled":
        other.sdo[0x1800][1].raw = 0x180 + NODE_ID
    else:
        other.sdo[0x1800][2].raw = 254
    r.wait_level("OK", f"receiving from node {NODE_ID}", since=t_fix)
    assert spin_until(r.ex, lambda: len(r.out) > n + 5, 3.0)


@pytest.mark.slow
def test_canopen_tpdo_silent_unseen_change_caught_by_the_rate_watch(rig):
    """Item 6, a change the reader cannot see on the bus (the device's own configuration): no TPDO1 for 10
    event-timer periods (at least 0.5 s) -> WARN, twice that -> ERROR; OK when TPDO1 resumes."""
    r = rig()
    r.up()
    t_fault = time.monotonic()
    r.dev.node.set_data(0x1800, 1, struct.pack("<I", 0x80000000 | (0x180 + NODE_ID)))
    r.wait_level("WARN", f"no TPDO1 from node {NODE_ID} for", since=t_fault)
    s = r.wait_level("ERROR", f"no TPDO1 from node {NODE_ID} for", since=t_fault)
    assert "expected every 20 ms" in s.message and int(kv(s)["pdo_timeouts"]) >= 1
    t_fix = time.monotonic()
    r.dev.node.set_data(0x1800, 1, struct.pack("<I", 0x180 + NODE_ID))
    r.wait_level("OK", f"receiving from node {NODE_ID}", since=t_fix)


@pytest.mark.slow
def test_canopen_foreign_nmt_stop_is_undone_by_default(rig):
    """Item 7: a third-party NMT STOP (0x000 [02 0A]): WARN (not an SDO ERROR) at once, NMT start after the
    default 2 s, OK and data again."""
    r = rig()
    r.up()
    t_fault = time.monotonic()
    r.raw_bus().send(can.Message(arbitration_id=0x000, data=[0x02, NODE_ID], is_extended_id=False))
    s = r.wait_level("WARN", f"node {NODE_ID} STOPPED by another NMT master; NMT start in", since=t_fault)
    assert r.dev.state == "STOPPED"
    s = r.wait_level("OK", f"receiving from node {NODE_ID}", since=t_fault, timeout=2.0 + DIAG_DEADLINE_S)
    assert time.monotonic() - t_fault >= 1.9  # the default delay was waited
    assert r.dev.state == "OPERATIONAL" and int(kv(s)["nmt_restarts"]) >= 1
    n = len(r.out)
    assert spin_until(r.ex, lambda: len(r.out) > n + 5, 3.0)
    assert not any("no SDO response" in x.message for t, x in r.diags if t >= t_fault)


@pytest.mark.slow
def test_canopen_foreign_nmt_stop_respected_on_request(rig):
    """Item 7, ``respect_nmt_stop``: the stop is reported plainly (WARN) and left alone; OK when its master
    starts the node again."""
    r = rig(respect_nmt_stop=True)
    r.up()
    bus = r.raw_bus()
    t_fault = time.monotonic()
    bus.send(can.Message(arbitration_id=0x000, data=[0x02, NODE_ID], is_extended_id=False))
    r.wait_level("WARN", f"node {NODE_ID} STOPPED by another NMT master (left so: respect_nmt_stop)", since=t_fault)
    spin_for(r.ex, 2.5)
    assert r.dev.state == "STOPPED"
    assert {level_name(x.level) for t, x in r.diags if t >= t_fault + 0.5} == {"WARN"}
    t_fix = time.monotonic()
    bus.send(can.Message(arbitration_id=0x000, data=[0x01, NODE_ID], is_extended_id=False))
    r.wait_level("OK", f"receiving from node {NODE_ID}", since=t_fix)


@pytest.mark.slow
def test_canopen_foreign_resolution_write_never_scales_wrong(rig):
    """Item 8: another master writes 0x6000 = 1000: WARN naming the mismatch within 2 s; the output follows the
    device's resolution (1 deg steps), never 100x too small; OK when 0x6000 is back at the configured 10."""
    r = rig()
    r.up()
    other = r.other_master()
    t_fault = time.monotonic()
    other.sdo[0x6000].raw = 1000
    s = r.wait_level("WARN", "resolution changed on the device: 0x6000 = 1000", since=t_fault)
    assert "configured 10" in s.message and int(kv(s)["resolution_mdeg"]) == 1000
    n = len(r.out)
    assert spin_until(r.ex, lambda: len(r.out) > n + 5, 3.0)
    assert near_truth(r.outputs_deg(), 0.5 + 1e-9)  # every output, before, during and after
    assert r.outputs_deg()[-1] == pytest.approx((12.0, -6.0))
    t_fix = time.monotonic()
    other.sdo[0x6000].raw = 10
    r.wait_level("OK", f"receiving from node {NODE_ID}", since=t_fix)
    assert spin_until(r.ex, lambda: r.outputs_deg()[-1] == pytest.approx(TRUTH), 3.0)


@pytest.mark.slow
def test_canopen_emcy_flood_does_not_stall_reception(rig):
    """Minor: 3 000 EMCY frames back to back: all counted, ERROR with the code, TPDO1 output goes on (no gap of
    the 1.3 s kind); the error-reset EMCY clears it."""
    r = rig()
    r.up()
    bus = r.raw_bus()
    t0 = time.monotonic()
    for _ in range(3000):
        bus.send(
            can.Message(arbitration_id=0x80 + NODE_ID, data=[0x10, 0x81, 0x11, 0, 0, 0, 0, 0], is_extended_id=False)
        )
    r.wait_level("ERROR", "EMCY 0x8110", since=t0)
    assert spin_until(r.ex, lambda: r.node.core.counts["emcy"] == 3000, 5.0), r.node.core.counts["emcy"]
    spin_for(r.ex, 0.3)
    t1 = time.monotonic()
    # decode times: the node stamps each sample with its clock in the receive thread (the probe here is only
    # spun after the send loop, so its own receive times would show the loop, not the reader)
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in r.out]
    stamps = [x for x in stamps if x >= stamps[-1] - (t1 - t0)]
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    assert len(stamps) > 5 and max(gaps) < 0.5, (len(stamps), max(gaps, default=None))
    t_fix = time.monotonic()
    bus.send(can.Message(arbitration_id=0x80 + NODE_ID, data=[0, 0, 0, 0, 0, 0, 0, 0], is_extended_id=False))
    r.wait_level("OK", f"receiving from node {NODE_ID}", since=t_fix)


def test_canopen_device_cli_bus_gone_is_one_line():
    """Item 9: ``oacp-canopen-device --source sim`` when the bus goes away (the unixhub hub's process ends):
    one line on stderr, exit 3, no traceback."""
    ch = "cli-" + uuid.uuid4().hex[:8]
    hub = subprocess.Popen(
        [sys.executable, "-m", "imu_driver.canbus.unixhub", ch],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    dev = None
    try:
        # the hub must be this process's one, not one the reader below would start in the test process
        ready, _, _ = select.select([hub.stderr], [], [], 20.0)
        assert ready and "running" in hub.stderr.readline()
        from imu_driver.canbus.reader import CanopenReaderParams, Cia410Reader

        got = []
        # a reader configures the device (heartbeat producer running: its sends fail too when the bus goes)
        rd = Cia410Reader(
            CanopenReaderParams.from_dict(
                dict(interface="unixhub", channel=ch, node_id=3, heartbeat_ms=20, reconnect_period=0.2)
            ),
            lambda a, b, t: got.append(a),
        )
        rd.start()
        dev = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "oacp_inclinometer.canopen_cli",
                "--interface",
                "unixhub",
                "--channel",
                ch,
                "--node-id",
                "3",
                "--source",
                "sim",
                "--rate",
                "20",
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        end = time.monotonic() + 20.0
        while time.monotonic() < end and len(got) < 5:
            time.sleep(0.05)
        assert len(got) >= 5, rd.status()
        hub.send_signal(signal.SIGTERM)  # the bus goes away
        hub.communicate(timeout=10)
        out, err = dev.communicate(timeout=15)
        rd.close()
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert dev.returncode == 3, (dev.returncode, err)
        assert "Traceback" not in err and "Exception in thread" not in err, err
        assert len(lines) == 2 and "sim source at 20 Hz" in lines[0], err  # the start line, then one line
        assert lines[1].startswith("oacp-canopen-device: error: bus failed: unixhub"), err
        assert "done: samples" in out
    finally:
        for p in (dev, hub):
            if p is not None and p.poll() is None:
                p.kill()
                p.communicate()
