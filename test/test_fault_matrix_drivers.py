"""Fault-injection matrix, drivers and calibrations: each row against the REAL nodes and CLIs.

Rows (the README's Reliability table points here):
  * truth orientation (w = 1e300, x = 1e300) into the emulated and simulated drivers: rejected, counted,
    WARN naming it within 2 s, output continues, OK again, no exception;
  * truth stamps jumping back (bench or bag restart): detected, sampling restarted at the new time (output
    stamps follow the new truth), WARN within 2 s, OK again;
  * gyro calibration at a constant 0.8 rad/s, with a gyro stuck at full scale, and ``~/calibrate_gyro`` while
    turning at 1 rad/s: refused with one line, nothing applied, nothing written;
  * magnetometer calibration of a sensor that never moved (``bags/static`` and 1 s at rest via the service):
    refused; a real tumble still passes;
  * ``imu-calibrate --topic`` of the wrong message type: one line, exit 1.

Truth is handed to the node's subscription callback (the function the executor calls) at a real-time pace,
so the wall-clock diagnostics run as on the robot; outputs and /diagnostics go through DDS.
"""

from __future__ import annotations

import contextlib
import io
import math
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from imu_driver.common.msg_conv import ns_to_stamp, stamp_to_ns  # noqa: E402
from imu_driver.common.ros_node import level_name  # noqa: E402
from imu_driver.common.ros_testing import ros_context, spin_for, spin_until  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DIAG_DEADLINE_S = 2.0
TRUTH_HZ = 476.0
DT_NS = int(round(1e9 / TRUTH_HZ))


class Harness:
    """One driver node + a probe collecting its imu/data_raw and its /diagnostics."""

    def __init__(self, ctx, node):
        self.ctx, self.node = ctx, node
        self.probe = rclpy.create_node("driver_fault_probe", context=ctx)
        self.imu: list = []
        self.probe.create_subscription(Imu, "imu/data_raw", self.imu.append, 5000)
        self.diags: list = []
        self.probe.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 100)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(node)
        self.ex.add_node(self.probe)
        assert spin_until(self.ex, lambda: self.probe.count_publishers("imu/data_raw") > 0, 5.0)
        self.t_ns = 10_000_000_000

    def _on_diag(self, arr):
        for s in arr.status:
            if s.name == self.node.get_fully_qualified_name() + ": " + self.node.diag.task:
                self.diags.append((time.monotonic(), s))

    def truth(self, t_ns, q=(1.0, 0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0)) -> Imu:
        m = Imu()
        m.header.stamp = ns_to_stamp(int(t_ns))
        m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z = (float(v) for v in q)
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (float(v) for v in omega)
        return m

    def feed(self, seconds: float, **kw) -> None:
        """``seconds`` of truth at 476 Hz from ``self.t_ns`` on, at the real-time pace, spinning in between."""
        n = int(round(seconds * TRUTH_HZ))
        t0 = time.monotonic()
        for i in range(n):
            self.node._on_truth(self.truth(self.t_ns, **kw))
            self.t_ns += DT_NS
            if i % 12 == 11:
                while True:
                    self.ex.spin_once(timeout_sec=0.0)
                    if time.monotonic() >= t0 + (i + 1) / TRUTH_HZ:
                        break
                    time.sleep(0.002)

    def wait_level(
        self, level: str, text: str | None = None, since: float | None = None, timeout: float = DIAG_DEADLINE_S
    ):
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

    def close(self):
        self.ex.shutdown()
        self.probe.destroy_node()
        self.node.destroy_node()


def kv(status) -> dict:
    return {v.key: v.value for v in status.values}


def _node(ctx, which: str, **params):
    from imu_driver.hw.node import Lis2dw12Node, Lsm9ds1Node
    from imu_driver.sim.node import Lsm9ds1SimNode

    over = [Parameter(k, value=v) for k, v in params.items()]
    if which == "sim":
        return Lsm9ds1SimNode(node_name="sim_under_test", context=ctx, parameter_overrides=over)
    cls = Lsm9ds1Node if which == "lsm9ds1" else Lis2dw12Node
    return cls(
        node_name=f"{which}_under_test",
        context=ctx,  # managed node taken to active at once
        parameter_overrides=[Parameter("bus", value="emulated"), Parameter("autostart", value=True)] + over,
    )


def _bad_key(which):
    return "rejected" if which == "sim" else "bad_truth"


# ---- truth that is finite but not an orientation --------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("which", ["lsm9ds1", "lis2dw12", "sim"])
def test_absurd_truth_orientation_is_rejected_not_fatal(which):
    """Item 11: one finite truth orientation w = x = 1e300 (before: ValueError 'cannot normalise', the node
    died).  Rejected and counted, WARN naming it within 2 s, sampling goes on, OK again after the hold."""
    with ros_context() as ctx:
        h = Harness(ctx, _node(ctx, which))
        try:
            h.feed(0.6)
            n_before = len(h.imu)
            assert n_before > 0, "no output before the fault"
            t_fault = time.monotonic()
            h.node._on_truth(h.truth(h.t_ns, q=(1e300, 1e300, 0.0, 0.0)))
            h.t_ns += DT_NS
            s = h.wait_level("WARN", "truth sample rejected: orientation norm", since=t_fault)
            assert kv(s)[_bad_key(which)] == "1"
            h.feed(0.5)
            spin_for(h.ex, 0.2)
            assert len(h.imu) > n_before + 10, "output stopped after the bad truth sample"
            acc = np.array([[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z] for m in h.imu])
            assert np.all(np.isfinite(acc)) and np.all(np.abs(np.linalg.norm(acc, axis=1) - 9.80665) < 0.5)
            t_rec = time.monotonic()
            h.feed(2.6)
            s = h.wait_level("OK", since=t_rec, timeout=3.5)
            assert kv(s)[_bad_key(which)] == "1"
        finally:
            h.close()


# ---- truth stamps jumping back -----------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("which", ["lsm9ds1", "lis2dw12", "sim"])
def test_truth_jump_back_restarts_sampling(which):
    """Item 12: the truth restarts 8 s earlier (bench or bag restart).  Before: nothing published until the
    truth passed the old maximum, only a WARN.  Now: detected, counted, WARN within 2 s, output stamps follow
    the new truth at once, OK again."""
    with ros_context() as ctx:
        h = Harness(ctx, _node(ctx, which))
        try:
            h.feed(0.6)
            assert h.imu
            old_max = h.t_ns - DT_NS  # the last truth stamp before the jump
            h.t_ns -= 8_000_000_000
            t_new = h.t_ns
            t_fault = time.monotonic()
            h.feed(0.5)
            s = h.wait_level("WARN", "truth stamps jumped back by", since=t_fault)
            assert kv(s)["jumps_back"] == "1"
            assert abs(float(s.message.split("jumped back by ")[1].split()[0]) - 8.0) < 0.01
            odr = 119.0 if which != "lis2dw12" else 50.0
            spin_until(
                h.ex,
                lambda: sum(stamp_to_ns(m.header.stamp) < t_new + 1_000_000_000 for m in h.imu) >= 0.5 * odr * 0.5,
                5.0,
            )
            stamps = [stamp_to_ns(m.header.stamp) for m in h.imu]
            after = [t for t in stamps if t < t_new + 1_000_000_000]  # the old run ended 8 s later
            assert len(after) >= 0.5 * odr * 0.5, f"only {len(after)} samples after the restart"
            assert all(t_new - 1e9 / odr <= t <= h.t_ns for t in after), (t_new, h.t_ns, after[:3], after[-3:])
            assert stamps[: len(stamps) - len(after)] == [t for t in stamps if t > t_new + 1_000_000_000]
            assert np.all(np.diff(after) > 0) and max(stamps) <= old_max
            t_rec = time.monotonic()
            h.feed(2.6)
            s = h.wait_level("OK", since=t_rec, timeout=3.5)
            assert kv(s)["jumps_back"] == "1"
            # a late sample (a few ms back) is only dropped, not a restart
            h.node._on_truth(h.truth(h.t_ns - 3 * DT_NS))
            assert h.node.counts["jumps_back"] == 1
        finally:
            h.close()


# ---- gyro calibration ----------------------------------------------------------------------------------------------
def _sim_bag(path, seconds=3.0, rate_z=0.0, stuck=None):
    """A bag of the simulated LSM9DS1 turning at ``rate_z`` rad/s about the vertical (z up), or with a gyro
    stuck at the value ``stuck``."""
    from imu_driver.bags.bagio import BagWriter
    from imu_driver.sim.node import imu_message, mag_message
    from imu_driver.sim.sensor import ErrorParams, ImuSample, MagSample, simulate

    class Traj:
        pass

    tr = Traj()
    tr.t = np.arange(0.0, seconds, 1.0 / TRUTH_HZ)
    ang = rate_z * tr.t
    tr.q = np.c_[np.cos(ang / 2), np.zeros(len(ang)), np.zeros(len(ang)), np.sin(ang / 2)]
    tr.omega = np.c_[np.zeros(len(ang)), np.zeros(len(ang)), np.full(len(ang), rate_z)]
    tr.temperature = np.full(len(ang), 25.0)
    e = ErrorParams(seed=9, gyro_bias=(0.01, -0.02, 0.005))
    res = simulate(tr, "lsm9ds1", errors=e)
    with BagWriter(path, flush_period_s=None) as w:
        for i in range(len(res.t_ns)):
            g = res.gyr[i] if stuck is None else np.full(3, stuck)
            s = ImuSample(int(res.t_ns[i]), g, res.acc[i], 25.0, None, None, 0)
            w.write("/imu/data_raw", int(res.t_ns[i]), imu_message(s, "imu_link", e, True))
        for i in range(len(res.t_mag_ns)):
            w.write(
                "/imu/mag",
                int(res.t_mag_ns[i]),
                mag_message(MagSample(int(res.t_mag_ns[i]), res.mag[i], None), "imu_link", e),
            )
    return path


def _calibrate(*argv):
    from imu_driver.hw.calibrate_cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(list(argv))
    return rc, out.getvalue(), err.getvalue()


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("imu-calibrate: error:"), err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(
    "case,expect",
    [
        ("turning_0.8", "zero-rate level"),  # before: exit 0, a file its own loader refused
        ("stuck_full_scale", "frozen"),  # before: a bias of 4.28 rad/s written
    ],
)
def test_gyro_calibration_refuses_what_is_not_a_bias(tmp_path, case, expect):
    """Item 13 (CLI): refused with one line and exit 1; the output file is not written.  At rest the same
    sensor's bias is recovered (the check does not refuse good data)."""
    from imu_driver.hw.calibration import Calibration

    if case == "turning_0.8":
        bag = _sim_bag(tmp_path / "bag", rate_z=0.8)
    else:
        bag = _sim_bag(tmp_path / "bag", stuck=math.radians(245.0))
    out = tmp_path / "cal.yaml"
    rc, so, se = _calibrate("gyro", "--bag", str(bag), "--out", str(out))
    assert rc == 1
    assert expect in _one_error_line(se)
    assert not out.exists()
    rest = _sim_bag(tmp_path / "rest")
    rc, so, se = _calibrate("gyro", "--bag", str(rest), "--out", str(out))
    assert rc == 0, se
    np.testing.assert_allclose(Calibration.load(out).gyro_bias, (0.01, -0.02, 0.005), atol=1e-3)


def _call(h, srv: str):
    client = h.probe.create_client(Trigger, f"{h.node.get_fully_qualified_name()}/{srv}")
    assert client.wait_for_service(timeout_sec=5.0)
    fut = client.call_async(Trigger.Request())
    assert spin_until(h.ex, fut.done, 10.0)
    return fut.result()


@pytest.mark.slow
def test_calibrate_gyro_service_refuses_a_turning_sensor(tmp_path):
    """Item 13 (service): ``~/calibrate_gyro`` while turning at 1 rad/s about the vertical (before: a
    1.0 rad/s bias applied live and written).  Refused, nothing applied (the published rate stays 1 rad/s),
    nothing written; at rest it succeeds."""
    out = tmp_path / "cal.yaml"
    with ros_context() as ctx:
        h = Harness(ctx, _node(ctx, "lsm9ds1", calibration_file=str(out)))
        try:
            w = 1.0
            t0 = h.t_ns

            def q_at(t):
                a = w * (t - t0) * 1e-9
                return (math.cos(a / 2), 0.0, 0.0, math.sin(a / 2))

            n = int(1.5 * TRUTH_HZ)
            for _i in range(n):
                h.node._on_truth(h.truth(h.t_ns, q=q_at(h.t_ns), omega=(0.0, 0.0, w)))
                h.t_ns += DT_NS
            r = _call(h, "calibrate_gyro")
            assert not r.success and "zero-rate level" in r.message and "\n" not in r.message
            assert h.node.calib.gyro_bias == (0.0, 0.0, 0.0)
            assert not out.exists()
            k = len(h.imu)
            for _i in range(60):
                h.node._on_truth(h.truth(h.t_ns, q=q_at(h.t_ns), omega=(0.0, 0.0, w)))
                h.t_ns += DT_NS
            spin_until(h.ex, lambda: len(h.imu) > k + 10, 3.0)
            assert abs(np.mean([m.angular_velocity.z for m in h.imu[k:]]) - w) < 0.01
            h.feed(1.2)  # now at rest: accepted
            r = _call(h, "calibrate_gyro")
            assert r.success, r.message
            assert out.exists()
        finally:
            h.close()


# ---- magnetometer calibration ------------------------------------------------------------------------------------
def test_mag_calibration_of_a_sensor_that_never_moved_is_refused(tmp_path):
    """Item 14: ``imu-calibrate mag --bag bags/static`` (before: coverage 100 %, the Earth's field written as
    hard iron, exit 0): refused with one line, nothing written."""
    out = tmp_path / "cal.yaml"
    rc, so, se = _calibrate("mag", "--bag", str(ROOT / "bags" / "static"), "--out", str(out))
    assert rc == 1
    assert "too little rotation" in _one_error_line(se)
    assert not out.exists()


@pytest.mark.slow
def test_calibrate_mag_service_at_rest_is_refused_and_a_tumble_passes(tmp_path):
    """Item 14 (service): start, 1 s at rest, stop (before: 'coverage 93% applied').  Refused, nothing applied;
    a rotation about one axis only is refused too; a tumble through all orientations is accepted."""
    out = tmp_path / "cal.yaml"
    with ros_context() as ctx:
        h = Harness(ctx, _node(ctx, "lsm9ds1", calibration_file=str(out), mag_hard_iron=[9.0, -4.0, 15.0]))
        try:
            h.feed(0.3)
            assert _call(h, "calibrate_mag").success
            h.feed(1.0)
            r = _call(h, "calibrate_mag")
            assert not r.success and "too little rotation" in r.message
            assert h.node.calib.mag_hard_iron == (0.0, 0.0, 0.0) and not out.exists()
            assert _call(h, "calibrate_mag").success  # about z only: a circle, not the sphere
            for a in np.linspace(0, 2 * np.pi, 120):
                for _ in range(6):
                    h.node._on_truth(h.truth(h.t_ns, q=(math.cos(a / 2), 0.0, 0.0, math.sin(a / 2))))
                    h.t_ns += DT_NS
            r = _call(h, "calibrate_mag")
            assert not r.success and "too little rotation" in r.message
            assert h.node.calib.mag_hard_iron == (0.0, 0.0, 0.0) and not out.exists()
            assert _call(h, "calibrate_mag").success
            rng = np.random.default_rng(1)
            for _ in range(600):
                q = rng.standard_normal(4)
                q /= np.linalg.norm(q)
                for _ in range(6):
                    h.node._on_truth(h.truth(h.t_ns, q=q))
                    h.t_ns += DT_NS
            r = _call(h, "calibrate_mag")
            assert r.success, r.message
            np.testing.assert_allclose(np.array(h.node.calib.mag_hard_iron) * 1e6, (9.0, -4.0, 15.0), atol=1.0)
        finally:
            h.close()


# ---- wrong topic type ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kind,topic,typ",
    [
        ("mag", "imu/data_raw", "sensor_msgs/msg/Imu"),
        ("gyro", "imu/mag", "sensor_msgs/msg/MagneticField"),
        ("accel", "imu/temperature", "sensor_msgs/msg/Temperature"),
    ],
)
def test_calibrate_topic_of_the_wrong_type_is_one_line(tmp_path, kind, topic, typ):
    """Item 15: ``--topic`` of another message type (before: KeyError 'mag' traceback): one line naming
    the topic's type, exit 1."""
    out = tmp_path / "cal.yaml"
    rc, so, se = _calibrate(kind, "--bag", str(ROOT / "bags" / "static"), "--out", str(out), "--topic", topic)
    assert rc == 1
    line = _one_error_line(se)
    assert topic in line and typ in line
    assert not out.exists()


# ---- duplicate node names ----------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("which", ["nmni_fusion", "lsm9ds1_sim"])
def test_duplicate_node_name_is_reported(which):
    """Item 17: two nodes with the same fully qualified name side by side (two contexts = two processes;
    before: no warning, identical status names).  Each reports WARN 'duplicate node name /<name>' on its
    'node name' status within 2 s, and OK again once the other is gone."""
    from nmni_fusion.node import FusionNode
    from imu_driver.sim.node import Lsm9ds1SimNode

    cls = FusionNode if which == "nmni_fusion" else Lsm9ds1SimNode
    with ros_context() as ctx1, ros_context() as ctx2:
        a = cls(context=ctx1)
        probe = rclpy.create_node("name_probe", context=ctx1)
        got: list = []
        want = f"/{which}: node name"
        probe.create_subscription(
            DiagnosticArray,
            "/diagnostics",
            lambda arr: got.extend((time.monotonic(), s) for s in arr.status if s.name == want),
            100,
        )
        ex = SingleThreadedExecutor(context=ctx1)
        ex.add_node(a)
        ex.add_node(probe)
        try:
            spin_for(ex, 1.5)
            assert not got, "a unique name is reported as duplicate"
            b = cls(context=ctx2)
            ex2 = SingleThreadedExecutor(context=ctx2)
            ex2.add_node(b)
            t0 = time.monotonic()

            def level_of(node):
                last = node.diag.last
                sts = [] if last is None else [st for st in last.status if st.name == want]
                return (level_name(sts[0].level), sts[0].message) if sts else None

            # each node's own heartbeat (the names are identical, so /diagnostics cannot tell them apart);
            # bound: DDS discovery of the other participant (~1-2 s on a loaded 2-core machine) + one period
            end = t0 + DIAG_DEADLINE_S + 2.0
            while time.monotonic() < end and not (level_of(a) and level_of(b)):
                ex.spin_once(timeout_sec=0.01)
                ex2.spin_once(timeout_sec=0.0)
            for n in (a, b):
                assert level_of(n) == ("WARN", f"duplicate node name /{which}: 2 nodes in the graph have it"), level_of(
                    n
                )
            assert any(level_name(st.level) == "WARN" and "duplicate node name" in st.message for _, st in got)
            ex2.shutdown()
            b.destroy_node()
            # recovery, read from the node's own last heartbeat (its next periodic publish)

            def cleared():
                last = a.diag.last
                return last is not None and any(st.name == want and level_name(st.level) == "OK" for st in last.status)

            assert spin_until(ex, cleared, 6.0), [(st.name, st.message) for st in a.diag.last.status]
        finally:
            ex.shutdown()
            probe.destroy_node()
            a.destroy_node()


# ---- PTU bench: a reference that is not one --------------------------------------------------------------------
FAULTS = dict(drop_rate=0.01, garbage_rate=0.05, mute_rate=0.02, seed=2)  # the documented fault rates


class _faulty_emulator:
    """``ptu-emulator --pty`` (its own process, as in the reproduction) with the documented fault rates."""

    def __enter__(self):
        import subprocess
        import sys

        args = [f"--{k.replace('_', '-')}={v}" for k, v in FAULTS.items()]
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "ptu_reference.ptu.emulator", "--pty", "--quiet"] + args,
            stdout=subprocess.PIPE,
            text=True,
        )
        self.path = self.proc.stdout.readline().strip()
        assert self.path.startswith("/dev/"), self.path
        return self

    def __exit__(self, *exc):
        self.proc.terminate()
        self.proc.wait(timeout=10)


@pytest.mark.slow
def test_ptu_dynamic_reference_is_checked_and_polls_recover_quickly(tmp_path):
    """Item 16: ``ptu-bench dynamic`` (pan, 30 deg at 45 deg/s, 2 cycles) against the emulator with the
    documented fault rates.  Before: 92 polls instead of ~640, reference off by up to 27 deg against its own
    bound, results table written, exit 0.  Cause of the few polls: every lost reply cost the 0.5 s command
    timeout (a hole in the polled reference).  Now: position polls time out after 0.05 s, so the run keeps
    well over a third of the nominal poll rate and a trusted reference; with the old 0.5 s the run is flagged
    (poll count, interpolated reference vs its bound) and the CLI fails with one line, no results table."""
    from ptu_reference.ptu.procedures import dynamic_test
    from ptu_reference.ptu.sources import SerialPtu

    kw = dict(axis="pan", amplitude_deg=30.0, speed_deg_s=45.0, cycles=2, algorithms=())
    with _faulty_emulator() as srv:
        ptu = SerialPtu(srv.path, 9600, poll_timeout=0.5).open()  # the old behaviour: 0.5 s per lost reply
        try:
            old = dynamic_test(ptu, **kw)
        finally:
            ptu.close()
    c = old["reference_check"]
    assert not c["trusted"] and c["problems"], c
    assert c["poll_fraction"] < 1 / 3 or c["interp_rms_dev_deg"] > 2 * c["expected_bound_deg"], c
    with _faulty_emulator() as srv:
        ptu = SerialPtu(srv.path, 9600).open()  # default poll timeout 0.05 s
        try:
            new = dynamic_test(ptu, **kw)
        finally:
            ptu.close()
    c = new["reference_check"]
    assert new["ptu_stats"]["timeouts"] > 0  # the faults did happen
    assert c["trusted"], c["problems"]
    assert c["poll_fraction"] >= 1 / 3 and new["polls"] > 1.3 * old["polls"], (new["polls"], old["polls"])
    assert c["interp_rms_dev_deg"] <= 2 * c["expected_bound_deg"]


@pytest.mark.slow
def test_ptu_bench_dynamic_with_an_untrusted_reference_fails_with_one_line(tmp_path):
    """Item 16 (CLI): an untrusted reference -> one error line naming the failed checks, exit 1, the
    diagnosis JSON but no results table."""
    import json
    from ptu_reference.evaluation.cli import main

    out = tmp_path / "dyn"
    with _faulty_emulator() as srv:
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc = main(
                [
                    "dynamic",
                    "--source",
                    "serial",
                    "--port",
                    srv.path,
                    "--axis",
                    "pan",
                    "--amplitude",
                    "30",
                    "--speed",
                    "45",
                    "--cycles",
                    "2",
                    "--poll-timeout",
                    "0.5",
                    "--out",
                    str(out),
                    "--no-progress",
                ]
            )
    lines = err.getvalue().strip().splitlines()
    assert rc == 1, err.getvalue()
    assert len(lines) == 1 and lines[0].startswith(
        "ptu-bench: error: dynamic: the polled reference is not trustworthy"
    ), lines
    assert not (out / "dynamic.md").exists()
    j = json.loads((out / "dynamic.json").read_text())
    assert j["reference_check"]["trusted"] is False and j["reference_check"]["problems"]


# ---- start-up errors: exactly one line -----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "args,expect",
    [
        (["--ros-args", "--params-file", "/nonexistent/x.yaml"], "Couldn't parse params file"),
        (["--ros-args", "--params-file", "CORRUPT"], "Couldn't parse params file"),
        (["--ros-args", "-r", "__node:=bad-name"], "Couldn't parse remap rule"),
    ],
)
def test_node_start_up_error_is_exactly_one_line(tmp_path, args, expect):
    """Minor: a missing or corrupt --params-file printed rcl's own log line ('[rcl]: Failed to parse global
    arguments') and ours: now only ours, exit 2."""
    import os
    import subprocess
    import sys

    args = list(args)
    if "CORRUPT" in args:
        bad = tmp_path / "bad.yaml"
        bad.write_text("a: [1, 2\n")
        args[args.index("CORRUPT")] = str(bad)
    exe = str(Path(sys.executable).with_name("imu-lsm9ds1-sim"))
    r = subprocess.run([exe] + args, capture_output=True, text=True, timeout=60, cwd=tmp_path, env=dict(os.environ))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("imu-lsm9ds1-sim: error:") and expect in lines[0], r.stderr


def test_ptu_wrong_but_plausible_reading_does_not_lock_the_position_check():
    """Item 16 (found while reproducing it): after a timeout gap a reading with a lost digit (130 -> '13')
    passed the plausibility check; every true reading after it (99, 92, ... moving toward 0) was then
    'implausible' (outside [13, 0]) and never 'agreed' (the axis moves between readings), so the run died
    with 'position readings are implausible and do not agree'.  Readings in a row that agree with each other
    at the axis speed now replace the wrong one."""
    from ptu_reference.ptu.driver import PtuDriver

    drv = PtuDriver.__new__(PtuDriver)
    PtuDriver.__init__(drv, transport=None, timeout=0.5, retries=3)
    drv.axis["P"].speed = 875  # 45 deg/s in positions/s
    t = {"now": 100.0}
    seq = iter([99, 92, 85, 80, 75])

    def q1(cmd, timeout=None):
        t["now"] += 0.008
        drv.last_rx_end = t["now"]
        return float(next(seq))

    drv._query1 = q1
    drv._targets["P"] = 0
    drv._last_pos["P"] = (100.0, 13)  # the wrong reading that was accepted
    drv._since["P"] = [0]
    p = drv.axis_position("P", False)
    assert p == 85 and drv.stats.inconsistent == 2  # the third consistent reading is taken
    seq2 = iter([78])
    drv._query1 = lambda cmd, timeout=None: float(next(seq2))
    assert drv.axis_position("P", False) == 78  # and the check works from there
