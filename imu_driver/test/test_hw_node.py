"""In-process rclpy test of the driver nodes with ``bus:=emulated`` beside the simulated bench: they publish
what the simulated sensor nodes publish (topics, types, units, covariances, frames, the same samples), and
every injected fault gives the right diagnostics level and recovers."""

import errno

import numpy as np
import pytest
from rclpy.experimental import EventsExecutor
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, MagneticField, Temperature
from std_srvs.srv import Trigger

from imu_driver.common.msg_conv import ns_to_stamp, stamp_to_ns
from imu_driver.common.ros_node import ERROR, OK, STALE, WARN, _level_int
from imu_driver.common.ros_testing import ros_context, spin_until
from imu_driver.hw import lsm9ds1_regs as R
from imu_driver.hw.calibration import Calibration
from imu_driver.hw.node import Lis2dw12Node, Lsm9ds1Node
from imu_driver.sim.node import Lis2dw12SimNode, Lsm9ds1SimNode
from ptu_reference.bench.node import BenchNode

ROOT = ["--ros-args", "-r", "ptu/truth:=/ptu/truth", "-r", "bench/temperature:=/bench/temperature"]
TOPICS = {
    "/imu/data_raw": Imu,
    "/imu/mag": MagneticField,
    "/imu/temperature": Temperature,
    "/hw/imu/data_raw": Imu,
    "/hw/imu/mag": MagneticField,
    "/hw/imu/temperature": Temperature,
    "/a/imu/data_raw": Imu,
    "/hw_a/imu/data_raw": Imu,
    "/hw_a/imu/temperature": Temperature,
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    cal = tmp_path_factory.mktemp("cal") / "bad.yaml"
    cal.write_text("gyro_bias: [1, 2]\n")
    with ros_context() as ctx:
        st = [Parameter("use_sim_time", value=True)]
        up = [Parameter("autostart", value=True)]  # managed nodes taken to active (as the launch files do)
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
        sim = Lsm9ds1SimNode(context=ctx, parameter_overrides=st + [Parameter("seed", value=5)])
        hw = Lsm9ds1Node(
            context=ctx,
            namespace="hw",
            cli_args=ROOT,
            parameter_overrides=st + up + [Parameter("bus", value="emulated"), Parameter("seed", value=5)],
        )
        sim_a = Lis2dw12SimNode(
            context=ctx,
            namespace="a",
            cli_args=ROOT,
            parameter_overrides=st + [Parameter("seed", value=11), Parameter("frame_id", value="chan_a")],
        )
        hw_a = Lis2dw12Node(
            context=ctx,
            namespace="hw_a",
            cli_args=ROOT,
            parameter_overrides=st
            + up
            + [
                Parameter("bus", value="emulated"),
                Parameter("seed", value=11),
                Parameter("frame_id", value="chan_a"),
                Parameter("calibration_file", value=str(cal)),
            ],
        )
        probe = Node("probe", context=ctx)
        got = {t: [] for t in TOPICS}
        qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        for t, typ in TOPICS.items():
            probe.create_subscription(typ, t, lambda m, t=t: got[t].append(m), qos)
        ex = EventsExecutor(context=ctx)
        nodes = (bench, sim, hw, sim_a, hw_a, probe)
        for n in nodes:
            ex.add_node(n)
        assert spin_until(ex, lambda: bench.finished, 300.0)  # ~15 s on an idle 2-core machine
        spin_until(
            ex,
            lambda: (
                len(got["/hw/imu/data_raw"]) >= hw.counts["imu"]
                and len(got["/imu/data_raw"]) >= sim.counts["imu"]
                and len(got["/hw_a/imu/data_raw"]) >= hw_a.counts["imu"]
            ),
            5.0,
        )
        names = dict(probe.get_topic_names_and_types())
        yield dict(ctx=ctx, ex=ex, got=got, hw=hw, hw_a=hw_a, sim=sim, names=names, probe=probe, cal=cal)
        for n in nodes:
            n.destroy_node()


def _arr(msgs, field):
    return np.array([[getattr(getattr(m, field), a) for a in "xyz"] for m in msgs])


@pytest.mark.slow
def test_same_topics_types_and_message_layout_as_the_simulated_nodes(run):
    names = run["names"]
    for t, typ in TOPICS.items():
        assert names.get(t) == ["sensor_msgs/msg/" + typ.__name__], t
    assert "/hw_a/imu/mag" not in names
    got = run["got"]
    for a, b in (("/imu/data_raw", "/hw/imu/data_raw"), ("/a/imu/data_raw", "/hw_a/imu/data_raw")):
        ma, mb = got[a][10], got[b][10]
        assert ma.header.frame_id == mb.header.frame_id
        assert list(ma.orientation_covariance) == list(mb.orientation_covariance)
        np.testing.assert_allclose(ma.angular_velocity_covariance, mb.angular_velocity_covariance, rtol=1e-12)
        np.testing.assert_allclose(ma.linear_acceleration_covariance, mb.linear_acceleration_covariance, rtol=1e-12)
    np.testing.assert_allclose(
        got["/imu/mag"][3].magnetic_field_covariance, got["/hw/imu/mag"][3].magnetic_field_covariance, rtol=1e-12
    )
    assert got["/hw_a/imu/data_raw"][0].angular_velocity_covariance[0] == -1.0


@pytest.mark.slow
def test_driver_reproduces_the_simulated_samples_at_the_chip_odr(run):
    got, hw = run["got"], run["hw"]
    for a, b, odr in (("/imu/data_raw", "/hw/imu/data_raw", 119.0), ("/a/imu/data_raw", "/hw_a/imu/data_raw", 50.0)):
        ts = np.array([stamp_to_ns(m.header.stamp) for m in got[a]])
        th = np.array([stamp_to_ns(m.header.stamp) for m in got[b]])
        assert len(th) == len(ts) > 5 * odr  # none lost
        np.testing.assert_allclose(th, ts, atol=2000)  # stamps within 2 us of the ODR grid
        np.testing.assert_allclose(
            _arr(got[b], "linear_acceleration"), _arr(got[a], "linear_acceleration"), rtol=1e-9, atol=1e-12
        )  # the same counts, decoded
        np.testing.assert_allclose(
            _arr(got[b], "angular_velocity"), _arr(got[a], "angular_velocity"), rtol=1e-9, atol=1e-12
        )
    mh, ms = got["/hw/imu/mag"], got["/imu/mag"]
    assert len(mh) == len(ms)
    np.testing.assert_allclose(_arr(mh, "magnetic_field"), _arr(ms, "magnetic_field"), rtol=1e-9, atol=1e-15)
    th = [m.temperature for m in got["/hw/imu/temperature"]]
    ts = [m.temperature for m in got["/imu/temperature"]]
    assert len(th) == len(ts) and np.allclose(th, ts, atol=1e-9)
    assert hw.counts["read_errors"] == 0 and hw.counts["lost"] == 0
    lv = _level_int(hw._status()[0][1])
    assert lv in (_level_int(OK), _level_int(STALE))  # the bench has stopped: no new data is STALE


@pytest.mark.slow
def test_bad_calibration_file_warns_and_runs_uncalibrated(run):
    st = run["hw_a"]._status()[0]
    assert "invalid" in st[3]["calibration"] and "gyro_bias" in st[3]["calibration"]
    assert run["hw_a"].counts["imu"] > 100  # it kept running


class _Feed:
    """Drive one emulated driver node directly with truth messages (static pose) after the bench run."""

    def __init__(self, node):
        self.node = node
        self.t = node.prev_truth_ns + 2_100_840

    def __call__(self, seconds: float, q=(1.0, 0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0), poll=True):
        end = self.t + int(seconds * 1e9)
        while self.t < end:
            if not poll:  # the chip runs, the host does not read (a stalled host)
                self.node.source.push(self.t, q, omega, 25.0)
                self.node.emulator.advance(self.t)
                self.node.prev_truth_ns = self.t
                self.t += 2_100_840
                continue
            m = Imu()
            m.header.stamp = ns_to_stamp(self.t)
            m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z = q
            m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = omega
            self.node._on_truth(m)
            self.t += 2_100_840  # 476 Hz


def _level(node):
    return _level_int(node._status()[0][1])


@pytest.mark.slow
def test_faults_give_the_right_level_and_recover(run):
    hw = run["hw"]
    feed = _Feed(hw)
    emu = hw.emulator
    feed(0.5)
    assert _level(hw) == _level_int(OK) and hw.connected
    n0 = hw.counts["imu"]
    # NACK (EREMOTEIO) for 0.3 s: ERROR, reconnect with backoff, then OK
    emu.faults.nack_errno = errno.EREMOTEIO
    feed(0.3)
    assert not hw.connected and _level(hw) == _level_int(ERROR)
    assert hw.counts["read_errors"] >= 2 and "Remote I/O" in hw.last_error
    emu.faults.nack_errno = 0
    feed(1.0)
    assert hw.connected and _level(hw) in (_level_int(OK), _level_int(WARN))
    assert hw.counts["reconnects"] >= 1
    feed(0.5)
    assert _level(hw) == _level_int(OK)
    # ETIMEDOUT once: one error, recovers
    emu.faults.nack_count_errno, emu.faults.nack_count = errno.ETIMEDOUT, 1
    feed(1.0)
    emu.faults.nack_errno = 0
    assert hw.connected
    # WHO_AM_I mismatch while reconnecting: stays ERROR and retries
    emu.faults.who_am_i = 0x00
    emu.faults.nack_count = 1
    feed(0.5)
    assert not hw.connected and "WHO_AM_I" in hw.last_error and _level(hw) == _level_int(ERROR)
    emu.faults.who_am_i = None
    feed(1.5)
    assert hw.connected
    # disconnected bus (all 0xFF)
    emu.faults.stuck_byte = 0xFF
    feed(0.2)
    assert not hw.connected and _level(hw) == _level_int(ERROR)
    emu.faults.stuck_byte = None
    feed(1.5)
    assert hw.connected
    # data-ready never comes: STALE, then reconnect (ERROR), then recovery
    emu.faults.drdy_never = True
    rc = hw.counts["reconnects"]
    feed(0.3)
    assert _level(hw) == _level_int(STALE)
    feed(0.4)
    assert "no data" in hw.last_error and (not hw.connected or hw.counts["reconnects"] > rc)
    feed(1.0)
    assert _level(hw) in (_level_int(STALE), _level_int(ERROR)) and hw.counts["reconnects"] > rc
    emu.faults.drdy_never = False
    feed(2.0)
    assert hw.connected and _level(hw) in (_level_int(OK), _level_int(WARN))
    # data-ready stuck (frozen data): detected, reconnect
    emu.faults.drdy_stuck = True
    feed(0.5)
    assert "frozen" in hw.last_error
    emu.faults.drdy_stuck = False
    feed(2.0)
    assert hw.connected
    # bit flip in a data register: the sample is rejected, WARN, then OK
    r0 = hw.counts["rejected"]
    emu.faults.bitflip_reg, emu.faults.bitflip_mask, emu.faults.bitflip_count = R.OUT_X_L_XL + 1, 0x80, 1
    emu.faults.bitflip_chip = "ag"
    feed(0.1)
    assert hw.counts["rejected"] == r0 + 1 and _level(hw) == _level_int(WARN)
    feed(0.1)
    assert _level(hw) == _level_int(OK)
    # device resets itself: the read-back notices, configuration re-applied
    d0 = hw.counts["device_resets"]
    emu.power_cycle()
    feed(1.5)
    assert hw.counts["device_resets"] == d0 + 1 and hw.connected
    assert emu.ag.odr() == 119.0
    # FIFO overrun: with the FIFO, a slow host still loses nothing within 32 levels; skip 0.5 s of polls
    l0 = hw.counts["lost"]
    feed(0.45, poll=False)
    feed(0.2)
    assert hw.counts["overruns"] >= 1 and hw.counts["lost"] - l0 >= 20
    assert _level(hw) == _level_int(WARN)
    feed(1.0)
    assert _level(hw) == _level_int(OK)
    assert hw.counts["imu"] > n0 + 500
    kv = hw._status()[0][3]
    assert kv["hardware_id"] if "hardware_id" in kv else hw.hardware_id == "emulated-i2c:0x6b+0x1e"
    assert {"read_errors", "reconnects", "clock_offset_s", "rate_hz", "odr_error_ppm"} <= set(kv)


def test_calibrate_gyro_service_and_applied_calibration(run, tmp_path):
    ctx = run["ctx"]
    out = tmp_path / "cal.yaml"
    node = Lsm9ds1Node(
        node_name="cal_hw",
        context=ctx,
        parameter_overrides=[
            Parameter("autostart", value=True),
            Parameter("bus", value="emulated"),
            Parameter("gyro_bias", value=[0.01, -0.02, 0.005]),
            Parameter("calibration_file", value=str(out)),
        ],
    )
    try:
        feed = _Feed.__new__(_Feed)
        feed.node, feed.t = node, 5_000_000_000
        feed(1.5)
        client = run["probe"].create_client(Trigger, "/cal_hw/calibrate_gyro")
        ex = EventsExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(run["probe"])
        assert client.wait_for_service(timeout_sec=5.0)
        fut = client.call_async(Trigger.Request())
        assert spin_until(ex, fut.done, 10.0)
        r = fut.result()
        assert r.success, r.message
        cal = Calibration.load(out)
        np.testing.assert_allclose(cal.gyro_bias, [0.01, -0.02, 0.005], atol=4 * 0.0018 / 10 + 1.6e-4)
        # applied from now on: the published rate is ~0
        got = []
        sub = run["probe"].create_subscription(Imu, "/imu/data_raw", got.append, 1000)
        feed(0.5)
        spin_until(ex, lambda: len(got) > 40, 5.0)
        own = [m for m in got if m.header.frame_id == "imu_link"][-40:]
        assert np.abs(_arr(own, "angular_velocity").mean(axis=0)).max() < 2e-3
        # motion: refused
        for sign in (1, -1, 1, -1):  # a swinging sensor
            feed(0.25, omega=(0.5 * sign, 0.0, 0.0))
        fut = client.call_async(Trigger.Request())
        assert spin_until(ex, fut.done, 10.0)
        feed(0.0)
        r2 = fut.result()
        assert not r2.success and "motion" in r2.message
        run["probe"].destroy_subscription(sub)
    finally:
        node.destroy_node()


def test_parameter_change_reconfigures_the_chip(run):
    hw = run["hw_a"]
    feed = _Feed(hw)
    feed(0.3)
    r = hw.set_parameters([Parameter("acc_full_scale_g", value=8)])[0]
    assert r.successful
    feed(0.5)
    assert hw.connected and hw.emulator.chip.regs[0x25] == 0b10 << 4  # CTRL6 FS = +-8 g
    n = hw.counts["imu"]
    feed(0.5)
    assert hw.counts["imu"] >= n + 24
    r = hw.set_parameters([Parameter("odr_hz", value=33.0)])[0]
    assert not r.successful and "odr_hz" in r.reason


def test_bad_parameters(run):
    ctx = run["ctx"]
    with pytest.raises(ValueError, match="bus"):
        Lis2dw12Node(node_name="bad_bus", context=ctx, parameter_overrides=[Parameter("bus", value="i2c")])
    with pytest.raises(ValueError, match="ag_address"):
        Lsm9ds1Node(node_name="bad_addr", context=ctx, parameter_overrides=[Parameter("ag_address", value=0x20)])
    # no hardware on this machine: managed, configure fails (the node stays unconfigured and reports ERROR) and
    # can be retried; plain start (managed:=false), the node runs, retries and reports ERROR
    n = Lsm9ds1Node(node_name="nohw", context=ctx, parameter_overrides=[Parameter("i2c_bus", value=250)])
    try:
        for _ in range(2):
            assert n.trigger_configure() == TransitionCallbackReturn.FAILURE and n.lc_state == "unconfigured"
            assert _level(n) == _level_int(ERROR) and "i2c-250" in n._status()[0][2]
    finally:
        n.destroy_node()
    n = Lsm9ds1Node(
        node_name="nohw_plain",
        context=ctx,
        parameter_overrides=[Parameter("i2c_bus", value=250), Parameter("managed", value=False)],
    )
    try:
        assert n.lc_state == "active"
        n._step(10)
        assert not n.connected and _level(n) == _level_int(ERROR) and "i2c-250" in n.last_error
    finally:
        n.destroy_node()


@pytest.mark.slow
def test_accel_and_mag_calibration_services(run, tmp_path):
    """~/calibrate_accel_position (six calls, one per position) and ~/calibrate_mag (start, rotate, stop)
    recover the emulated chip's injected offset, gain and hard iron; motion and too little rotation are refused."""
    from imu_driver.sim.sensor import GRAVITY

    out = tmp_path / "cal.yaml"
    off, gerr, hard = (0.12, -0.09, 0.2), (0.015, -0.01, 0.02), (9.0, -4.0, 15.0)
    node = Lsm9ds1Node(
        node_name="cal_srv",
        context=run["ctx"],
        parameter_overrides=[
            Parameter("autostart", value=True),
            Parameter("bus", value="emulated"),
            Parameter("acc_offset", value=list(off)),
            Parameter("acc_gain_error", value=list(gerr)),
            Parameter("mag_hard_iron", value=list(hard)),
            Parameter("calibration_file", value=str(out)),
        ],
    )
    try:
        feed = _Feed.__new__(_Feed)
        feed.node, feed.t = node, 5_000_000_000
        s2 = np.sqrt(0.5)
        poses = {
            "+z": (1, 0, 0, 0),
            "-z": (0, 1, 0, 0),
            "+x": (s2, 0, -s2, 0),
            "-x": (s2, 0, s2, 0),
            "+y": (s2, s2, 0, 0),
            "-y": (s2, -s2, 0, 0),
        }
        feed(1.2)
        for sign in (1, -1, 1, -1):  # swinging: refused
            feed(0.2, omega=(0.8 * sign, 0, 0), q=(np.cos(0.1 * sign), np.sin(0.1 * sign), 0, 0))
        r = node._calibrate_accel_position(None, Trigger.Response())
        assert not r.success and ("motion" in r.message or "tilted" in r.message)
        for i, (name, q) in enumerate(poses.items()):
            feed(1.0, q=q)
            r = node._calibrate_accel_position(None, Trigger.Response())
            assert r.success, r.message
            assert (f"position {name} captured" in r.message) if i < 5 else "applied" in r.message
        cal = Calibration.load(out)
        tol = 4 * 0.012 / 10 + 0.061e-3 * GRAVITY
        np.testing.assert_allclose(cal.acc_offset, off, atol=tol)
        np.testing.assert_allclose(cal.acc_gain, 1 + np.array(gerr), atol=tol / GRAVITY)
        # magnetometer: too little rotation (about z only) is refused, a full tumble is not
        assert node._calibrate_mag(None, Trigger.Response()).success
        for a in np.linspace(0, 2 * np.pi, 60):
            feed(0.02, q=(np.cos(a / 2), 0, 0, np.sin(a / 2)))
        r = node._calibrate_mag(None, Trigger.Response())
        assert not r.success and "too little rotation" in r.message  # field radius or coverage
        assert node._calibrate_mag(None, Trigger.Response()).success
        rng = np.random.default_rng(1)
        for _ in range(600):
            q = rng.standard_normal(4)
            feed(0.0125, q=tuple(q / np.linalg.norm(q)))
        r = node._calibrate_mag(None, Trigger.Response())
        assert r.success, r.message
        cal = Calibration.load(out)  # merged with the accelerometer calibration
        np.testing.assert_allclose(np.array(cal.mag_hard_iron) * 1e6, hard, atol=1.0)
        np.testing.assert_allclose(cal.acc_offset, off, atol=tol)
    finally:
        node.destroy_node()
