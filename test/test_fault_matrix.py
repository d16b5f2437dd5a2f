"""Fault-injection matrix: each fault class against the REAL nodes, in-process with rclpy.

Every case asserts
  * no non-finite or out-of-range value on any output (collected from the node's topics over DDS);
  * the expected diagnostics level within 2 s (wall), naming the cause (read from /diagnostics over DDS);
  * recovery after the fault ends (output back on the truth, level back to OK);
  * the counters in the diagnostics values.

Samples are handed to the node's subscription callback (the same function the executor calls) at a real-time
pace, so wall-clock based logic (Δt fallback, WARN hold, stale detection) runs as on the robot; outputs and
/diagnostics go through DDS.  The README's Reliability table points at these tests.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from imu_driver.common.msg_conv import make_imu, make_temperature, make_vector3_stamped  # noqa: E402
from imu_driver.common.msg_conv import ns_to_stamp  # noqa: E402
from imu_driver.common.ros_node import level_name  # noqa: E402
from imu_driver.common.ros_testing import ros_context, spin_for, spin_until  # noqa: E402

G = 9.80665
DIAG_DEADLINE_S = 2.0


class Harness:
    """One node under test + a probe node collecting its outputs and its /diagnostics."""

    def __init__(self, ctx, node, out_topics):
        self.ctx, self.node = ctx, node
        self.probe = rclpy.create_node("fault_probe", context=ctx)
        self.out = {t: [] for t in out_topics}
        for t in out_topics:
            self.probe.create_subscription(Vector3Stamped, t, self.out[t].append, 1000)
        self.diags: list[tuple[float, object]] = []
        self.probe.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 100)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(node)
        self.ex.add_node(self.probe)
        assert spin_until(self.ex, lambda: all(self.probe.count_publishers(t) > 0 for t in out_topics), 5.0)

    def _on_diag(self, arr):
        for s in arr.status:
            # diagnostic_updater names "<fully qualified node>: <task>"; the FrequencyStatus rate checks
            # ("<fqn>: <topic> rate") are checked by their own tests
            if s.name.startswith(self.node.get_fully_qualified_name() + ":") and not s.name.endswith(" rate"):
                self.diags.append((time.monotonic(), s))

    def feed(self, cb, msgs, rate: float) -> None:
        """Call ``cb(msg)`` for each message at ``rate`` Hz (wall clock), spinning in between."""
        t0 = time.monotonic()
        for i, m in enumerate(msgs):
            cb(m)
            while True:
                self.ex.spin_once(timeout_sec=0.0)
                if time.monotonic() >= t0 + (i + 1) / rate:
                    break
                time.sleep(min(0.002, max(0.0, t0 + (i + 1) / rate - time.monotonic())))

    def settle(self, seconds=0.2):
        spin_for(self.ex, seconds)

    def wait_level(
        self, level: str, text: str | None = None, since: float | None = None, timeout: float = DIAG_DEADLINE_S
    ):
        """The first /diagnostics status of the node at ``level`` (message containing ``text``) published
        after ``since``; fails when none arrives within ``timeout`` s."""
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


def assert_outputs_sane(msgs, limit=math.pi):
    assert msgs, "no output at all"
    v = np.array([[m.vector.x, m.vector.y, m.vector.z] for m in msgs])
    assert np.all(np.isfinite(v)), "non-finite output"
    assert np.all(np.abs(v) <= limit + 1e-9), f"out-of-range output (max {np.abs(v).max():.3g})"


# ---- fusion (nmni_fusion.node.FusionNode) ------------------------------------------------------------------------
RATE = 100.0


def _imu(t_s, gyr, acc=(0.0, 0.0, G), stamp_ns=None):
    return make_imu(ns_to_stamp(int(round(t_s * 1e9)) if stamp_ns is None else stamp_ns), "imu_link", gyr, acc)


def _fusion(ctx, algorithm, **extra):
    from nmni_fusion.node import FusionNode

    over = [
        Parameter("algorithm", value=algorithm),
        Parameter("nmni", value=True),
        Parameter("nmni_bias_samples", value=20),
        Parameter("nmni_window", value=10),
        Parameter("implausible_hold", value=0.5),
    ]
    over += [Parameter(k, value=v) for k, v in extra.items()]
    return FusionNode("fusion_under_test", context=ctx, parameter_overrides=over)


def _rest(t0, n, rng, noise=0.002):
    return [_imu(t0 + i / RATE, rng.normal(0, noise, 3)) for i in range(n)]


@pytest.mark.slow
@pytest.mark.parametrize("algorithm,value", [("madgwick", 1e30), ("mahony", 1e30), ("kalman", 1e4)])
def test_fusion_implausible_gyro_never_enters_the_filter(algorithm, value):
    """Item 3: five gyro samples at 1e30 / 1e4 rad/s (finite) at rest: rejected, counted, WARN naming them,
    the attitude does not move; OK again after the hold."""
    rng = np.random.default_rng(1)
    with ros_context() as ctx:
        h = Harness(ctx, _fusion(ctx, algorithm), ["imu/rpy"])
        try:
            h.feed(h.node._on_imu, _rest(0.0, 60, rng), RATE)
            t_fault = time.monotonic()
            h.feed(h.node._on_imu, [_imu(0.6 + i / RATE, (value, -value, value)) for i in range(5)], RATE)
            s = h.wait_level("WARN", "implausible input rejected: gyro", since=t_fault)
            assert int(kv(s)["implausible_gyro"]) >= 1
            h.feed(h.node._on_imu, _rest(0.65, 100, rng), RATE)
            h.settle()
            assert_outputs_sane(h.out["imu/rpy"])
            last = h.out["imu/rpy"][-1].vector
            assert abs(last.x) < math.radians(1.0) and abs(last.y) < math.radians(1.0)
            # before the fix: roll 180° for 10 s (Madgwick/Mahony), Kalman swinging; now only the filters' own
            # rest chatter (Madgwick's normalised gradient step β·Δt, larger over the 60 ms hole) remains
            worst = max(max(abs(m.vector.x), abs(m.vector.y)) for m in h.out["imu/rpy"])
            assert worst < math.radians(3.0), f"attitude moved by {math.degrees(worst):.2f} deg"
            # recovery: OK again once the WARN hold (skip hold 2 s) has passed, with clean data flowing
            t_rec = time.monotonic()
            h.feed(h.node._on_imu, _rest(1.65, 250, rng), RATE)
            s = h.wait_level("OK", since=t_rec, timeout=3.5)
            assert kv(s)["implausible_gyro"] == "5" and kv(s)["skipped_implausible"] == "5"
        finally:
            h.close()


@pytest.mark.slow
def test_fusion_small_step_back_drops_one_sample_and_keeps_yaw():
    """Item 5: one stamp 5 ms out of order is dropped and counted (yaw kept at 90°); a real time jump back
    (> max_gap, a bag loop) still resets."""
    rng = np.random.default_rng(2)
    with ros_context() as ctx:
        h = Harness(ctx, _fusion(ctx, "madgwick"), ["imu/rpy"])
        try:
            msgs = _rest(0.0, 30, rng)
            w = math.radians(90.0)  # 90°/s about z for 1 s
            msgs += [_imu(0.3 + i / RATE, (0.0, 0.0, w)) for i in range(100)]
            msgs += _rest(1.3, 20, rng)
            h.feed(h.node._on_imu, msgs, RATE)
            h.settle()
            yaw0 = h.out["imu/rpy"][-1].vector.z
            assert abs(math.degrees(yaw0) - 90.0) < 3.0
            t_fault = time.monotonic()
            h.feed(h.node._on_imu, [_imu(1.49 - 0.005, (0.0, 0.0, 0.0))], RATE)  # 5 ms before the last stamp
            s = h.wait_level("WARN", "out_of_order 1", since=t_fault)
            assert kv(s)["skipped_out_of_order"] == "1" and kv(s)["resets"] == "0"
            h.feed(h.node._on_imu, _rest(1.5, 30, rng), RATE)
            h.settle()
            assert abs(math.degrees(h.out["imu/rpy"][-1].vector.z) - 90.0) < 3.0
            assert h.node.counts["resets"] == 0
            # a bag loop: back to t = 0 -> reset (counted), yaw re-initialised
            h.feed(h.node._on_imu, _rest(0.0, 5, rng), RATE)
            assert h.node.counts["resets_backwards"] == 1
            assert_outputs_sane(h.out["imu/rpy"])
        finally:
            h.close()


@pytest.mark.slow
def test_fusion_zero_stamps_fall_back_to_receive_time():
    """Item 6: a driver that never sets stamps: the gyro is still integrated (Δt from receive times), WARN
    names it, counted; stamps back -> OK."""
    with ros_context() as ctx:
        h = Harness(ctx, _fusion(ctx, "madgwick", nmni=False), ["imu/rpy"])
        try:
            w = 0.5
            t_fault = time.monotonic()
            h.feed(h.node._on_imu, [_imu(0.0, (0.0, 0.0, w), stamp_ns=0) for _ in range(150)], RATE)
            h.wait_level("WARN", "header stamps unset", since=t_fault)
            h.settle()
            assert h.node.counts["dt_from_receive_time"] > 140
            yaw = h.out["imu/rpy"][-1].vector.z
            # 147 integrated intervals of ~10 ms (the receive-time mean): 0.5 rad/s * 1.47 s
            assert abs(yaw - w * 1.47) < 0.15 * w * 1.47, yaw
            assert_outputs_sane(h.out["imu/rpy"])
            t_rec = time.monotonic()
            h.feed(h.node._on_imu, [_imu(10.0 + i / RATE, (0.0, 0.0, 0.0)) for i in range(300)], RATE)
            h.wait_level("OK", since=t_rec, timeout=3.5)
        finally:
            h.close()


def test_nmni_calibration_robust_to_an_outlier_and_to_motion():
    """Item 4 (core, no ROS): one in-range outlier (3 rad/s: plausible for the sensor) during the start-up
    calibration is screened out by median/MAD: bias and threshold stay at the noise level and a 1 s roll at
    1 rad/s gives 57.3°.  Motion during start-up restarts the calibration (counted)."""
    from nmni_fusion.core import OrientationFilter

    rng = np.random.default_rng(3)
    f = OrientationFilter(
        "madgwick", nmni=True, nmni_startup="rest_at_power_up", nmni_bias_samples=100, nmni_window=10
    )  # the thesis' start-up: its calibration screen is tested here
    acc = np.array([0.0, 0.0, G])
    bias = np.array([0.01, -0.02, 0.005])
    for i in range(110):
        g = bias + rng.normal(0, 0.003, 3)
        if i in (40, 105):  # one outlier in the bias phase, one in the threshold window
            g = g + np.array([3.0, 0.0, 0.0])
        f.update(g, acc, dt=0.01)
    assert not f.calibrating and f.calibration_outliers == 2 and f.calibration_restarts == 0
    assert np.allclose(f.bias, bias, atol=0.002)
    assert np.all(f.threshold < 0.03)
    for k in range(100):  # 1 s at 1 rad/s about x; the accelerometer follows the tilt
        phi = (k + 1) * 0.01
        f.update(bias + np.array([1.0, 0.0, 0.0]), [0.0, G * math.sin(phi), G * math.cos(phi)], dt=0.01)
    # without the screen the x-axis threshold is ~3 rad/s: the roll rate is gated away (42.7° against 57.3°)
    assert abs(math.degrees(f.rpy[0]) - 57.3) < 1.0, math.degrees(f.rpy[0])
    # motion during start-up: the calibration restarts instead of taking the motion as bias
    f2 = OrientationFilter(
        "madgwick", nmni=True, nmni_startup="rest_at_power_up", nmni_bias_samples=100, nmni_window=10
    )
    for i in range(100):
        f2.update(bias + np.array([0.0, 0.5 * math.sin(i / 10.0) + 0.5, 0.0]), acc, dt=0.01)
    assert f2.calibration_restarts >= 1 and f2.calibrating
    for _ in range(110):
        f2.update(bias + rng.normal(0, 0.003, 3), acc, dt=0.01)
    assert not f2.calibrating and np.allclose(f2.bias, bias, atol=0.002)


# ---- redundancy monitor (redundancy_monitor.node.MonitorNode) ---------------------------------------------------
MON_RATE = 50.0


def _monitor(ctx, **extra):
    from redundancy_monitor.node import MonitorNode

    return MonitorNode(
        "monitor_under_test", context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in extra.items()]
    )


def _pairs(t0, n, a=(0.1, -0.05), b=None):
    """Interleaved (channel, msg) for both channels at the same stamps."""
    b = a if b is None else b
    out = []
    for i in range(n):
        st = ns_to_stamp(int(round((t0 + i / MON_RATE) * 1e9)))
        out.append((0, make_vector3_stamped(st, "base", (a[0], a[1], 0.0))))
        out.append((1, make_vector3_stamped(st, "base", (b[0], b[1], 0.0))))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("a,b", [((1e308, 1e308), (1e308, 1e308)), ((1e30, 0.1), None)], ids=["both_1e308", "one_1e30"])
def test_monitor_implausible_channel_values_never_reach_the_vote(a, b):
    """Item 1: both channels at 1e308 (or one at 1e30): nothing absurd is voted, the delay estimator stays
    finite, WARN names the implausible input, counters per channel; clean data -> OK."""
    with ros_context() as ctx:
        h = Harness(ctx, _monitor(ctx), ["inclination/voted"])
        cb = lambda cm: h.node._on_msg(cm[0], cm[1])  # noqa: E731
        try:
            h.feed(cb, _pairs(0.0, 25), 2 * MON_RATE)
            t_fault = time.monotonic()
            bad = []
            for i in range(10):
                st = ns_to_stamp(int(round((0.5 + i / MON_RATE) * 1e9)))
                bad.append((0, make_vector3_stamped(st, "base", (a[0], a[1], 0.0))))
                bad.append((1, make_vector3_stamped(st, "base", ((b or (0.1, -0.05))[0], (b or (0.1, -0.05))[1], 0.0))))
            h.feed(cb, bad, 2 * MON_RATE)
            s = h.wait_level("WARN", "implausible input rejected: inclination", since=t_fault)
            d = h.node.core.content_delay_s
            assert d is None or math.isfinite(d)
            t_rec = time.monotonic()
            h.feed(cb, _pairs(0.7, 150), 2 * MON_RATE)
            s = h.wait_level("OK", "channels agree", since=t_rec, timeout=3.5)
            assert kv(s)["rejected_implausible_a"] == "10"
            assert kv(s)["rejected_implausible_b"] == ("10" if a[1] > 1 else "0")
            h.settle()
            assert_outputs_sane(h.out["inclination/voted"])
            last = h.out["inclination/voted"][-1].vector
            assert math.isclose(last.x, 0.1, abs_tol=1e-9) and math.isclose(last.y, -0.05, abs_tol=1e-9)
        finally:
            h.close()


@pytest.mark.slow
def test_monitor_is_stale_until_both_channels_deliver():
    """Item 2: with no channel data (miswired topics) the monitor is STALE from the start, naming the topics;
    one channel is not enough; OK once both deliver.  The same topic twice is refused at start-up."""
    with ros_context() as ctx:
        h = Harness(ctx, _monitor(ctx), ["inclination/voted"])
        cb = lambda cm: h.node._on_msg(cm[0], cm[1])  # noqa: E731
        try:
            s = h.wait_level("STALE", "no data yet on channel A (channel_a/inclination) and B")
            assert kv(s)["received_a"] == "0"
            h.feed(cb, [cm for cm in _pairs(0.0, 20) if cm[0] == 0], MON_RATE)
            h.wait_level("STALE", "no data yet on channel B (channel_b/inclination)", since=time.monotonic())
            t_rec = time.monotonic()
            h.feed(cb, _pairs(0.5, 50), 2 * MON_RATE)
            h.wait_level("OK", "channels agree", since=t_rec)
        finally:
            h.close()
        with pytest.raises(ValueError, match="channel_b_topic"):
            _monitor(ctx, channel_a_topic="x/inclination", channel_b_topic="/x/inclination")
        with pytest.raises(ValueError, match="invalid topic name"):
            _monitor(ctx, channel_a_topic="bad topic name!")


def _both(t0, n, zero=False):
    """(msg A, msg B) at the same stamps (or all zero), one tuple per 50 Hz step."""
    out = []
    for i in range(n):
        st = ns_to_stamp(0 if zero else int(round((t0 + i / MON_RATE) * 1e9)))
        out.append(
            (make_vector3_stamped(st, "base", (0.1, -0.05, 0.0)), make_vector3_stamped(st, "base", (0.1, -0.05, 0.0)))
        )
    return out


@pytest.mark.slow
def test_monitor_stamps_jumping_back_or_zero_are_followed_not_dropped():
    """After a 30 s jump back of both channels' stamps the monitor re-bases its time (WARN
    naming the jump, counted) and votes every pair, never STALE while data arrives; all-zero stamps use the
    node clock (WARN, counted) and are voted too; OK again after the hold."""
    with ros_context() as ctx:
        h = Harness(ctx, _monitor(ctx), ["inclination/voted"])
        cb = lambda ab: (h.node._on_msg(0, ab[0]), h.node._on_msg(1, ab[1]))  # noqa: E731
        try:
            t0 = time.monotonic()
            h.feed(cb, _both(100.0, 50), MON_RATE)
            h.wait_level("OK", "channels agree", since=t0)
            n0 = len(h.out["inclination/voted"])
            t_fault = time.monotonic()
            h.feed(cb, _both(70.0, 150), MON_RATE)  # 30 s back
            t_end = time.monotonic()
            s = h.wait_level("WARN", "stamps jumped back by 30.9", since=t_fault)
            assert kv(s)["time_jumps"] == "1"
            assert not any(
                level_name(x.level) == "STALE"
                for t, x in h.diags
                if t_fault <= t <= t_end and not x.name.endswith("clock")
            ), "STALE while data arrived"
            s = h.wait_level("OK", "channels agree", since=t_fault + 2.2, timeout=3.0)
            h.settle()
            assert len(h.out["inclination/voted"]) - n0 >= 145, "pairs after the jump not voted"
            assert kv(s)["rejected_out_of_order_a"] == "0" and kv(s)["rejected_out_of_order_b"] == "0"
            # stamps unset: the node clock stands in
            n0 = len(h.out["inclination/voted"])
            t_fault = time.monotonic()
            h.feed(cb, _both(0.0, 100, zero=True), MON_RATE)
            s = h.wait_level("WARN", "header stamps unset (zero): using the node clock", since=t_fault)
            h.settle()
            assert len(h.out["inclination/voted"]) - n0 >= 95, "zero-stamped pairs not voted"
            assert int(kv(h.wait_level("WARN", "header stamps unset", since=t_fault))["stamp_from_clock_a"]) >= 1
            t_rec = time.monotonic()
            h.feed(cb, _both(time.time() + 5.0, 150), MON_RATE)
            h.wait_level("OK", "channels agree", since=t_rec, timeout=4.0)
            assert_outputs_sane(h.out["inclination/voted"])
        finally:
            h.close()


@pytest.mark.slow
def test_monitor_sim_time_without_clock_reports_missing_input_on_the_wall_clock():
    """use_sim_time:=true and no /clock: 2 s after both inputs stop the monitor is STALE
    (wall-clock watchdog), not OK 'channels agree'; data again -> OK."""
    with ros_context() as ctx:
        h = Harness(ctx, _monitor(ctx, use_sim_time=True), ["inclination/voted"])
        cb = lambda ab: (h.node._on_msg(0, ab[0]), h.node._on_msg(1, ab[1]))  # noqa: E731
        try:
            t0 = time.monotonic()
            h.feed(cb, _both(10.0, 50), MON_RATE)
            h.wait_level("OK", "channels agree", since=t0)
            t_stop = time.monotonic()
            s = h.wait_level("STALE", "channel A+B stale: no data for > 0.5 s of wall clock", since=t_stop)
            assert kv(s)["wall_stale_a"] == "True" and kv(s)["wall_stale_b"] == "True"
            t_rec = time.monotonic()
            h.feed(cb, _both(11.0, 50), MON_RATE)
            h.wait_level("OK", "channels agree", since=t_rec)
        finally:
            h.close()


# ---- inclinometer (oacp_inclinometer.node.InclinometerNode) -----------------------------------------------------
INC_RATE = 50.0
INC_OUT = ["inclination", "inclination/lp", "inclination/oacp"]


def _inclinometer(ctx, **extra):
    from oacp_inclinometer.node import InclinometerNode

    return InclinometerNode(
        "inclinometer_under_test", context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in extra.items()]
    )


def _tilted(t0, n, roll=0.1, stamp_zero=False):
    acc = (0.0, G * math.sin(roll), G * math.cos(roll))  # REP-103: roll about x
    out = []
    for i in range(n):
        m = make_imu(
            ns_to_stamp(0 if stamp_zero else int(round((t0 + i / INC_RATE) * 1e9))), "imu_link", (0.0, 0.0, 0.0), acc
        )
        m.angular_velocity_covariance[0] = -1.0
        out.append(m)
    return out


def _write_cal(path, temperature):
    from oacp_inclinometer.store import Calibration, save

    save(str(path), Calibration(temperature=temperature, source="fault matrix"))


@pytest.mark.slow
def test_inclinometer_implausible_temperature_is_not_used(tmp_path):
    """Item 9: 500 °C and 1e30 °C readings are rejected (counted, WARN naming them) and never used for the
    temperature compensation: the output stays on the truth; OK after the hold."""
    from oacp_inclinometer.calibration import TemperatureModel

    cal = tmp_path / "tco.cal"
    _write_cal(cal, TemperatureModel(model="tco", t_ref=25.0, tco=[0.0005, 0.0005, 0.0]))
    with ros_context() as ctx:
        h = Harness(ctx, _inclinometer(ctx, calibration_file=str(cal), implausible_hold=0.5), INC_OUT)
        try:
            h.node._on_temp(make_temperature(ns_to_stamp(0), "imu_link", 25.0))
            h.feed(h.node._on_imu, _tilted(0.0, 25), INC_RATE)
            t_fault = time.monotonic()
            for k, bad in enumerate((500.0, 1e30)):
                h.node._on_temp(make_temperature(ns_to_stamp(int((0.5 + k * 0.1) * 1e9)), "imu_link", bad))
                h.feed(h.node._on_imu, _tilted(0.5 + k * 0.1, 5), INC_RATE)
            s = h.wait_level("WARN", "implausible input rejected: temperature", since=t_fault)
            assert int(kv(s)["bad_temperature"]) >= 1
            t_rec = time.monotonic()
            h.feed(h.node._on_imu, _tilted(0.7, 120), INC_RATE)
            s = h.wait_level("OK", "calibrated", since=t_rec, timeout=3.5)
            assert kv(s)["implausible_temperature"] == "2" and kv(s)["bad_temperature"] == "2"
            h.settle()
            for t in INC_OUT:
                assert_outputs_sane(h.out[t])
            # +4.3° of roll with 500 °C before the fix; the 25 °C reading is still the one used
            assert abs(h.out["inclination/lp"][-1].vector.x - 0.1) < math.radians(0.2)
        finally:
            h.close()


@pytest.mark.slow
def test_inclinometer_skipping_raises_the_level_and_zero_stamps_fall_back(tmp_path):
    """Item 7: a calibrated node that skips every sample (stamps jumped back, then implausible acc) is WARN
    naming why; item 6: all-zero stamps use the node clock (WARN) and every sample is published."""
    from oacp_inclinometer.calibration import TemperatureModel

    cal = tmp_path / "none.cal"
    _write_cal(cal, TemperatureModel())
    with ros_context() as ctx:
        h = Harness(ctx, _inclinometer(ctx, calibration_file=str(cal), implausible_hold=0.5), INC_OUT)
        try:
            h.feed(h.node._on_imu, _tilted(10.0, 30), INC_RATE)
            h.wait_level("OK", "calibrated", since=time.monotonic(), timeout=2.5)
            t_fault = time.monotonic()
            h.feed(h.node._on_imu, _tilted(10.0, 25), INC_RATE)  # 0.6 s back (< max_gap): skipped
            s = h.wait_level("WARN", "skipping input samples (non_monotonic", since=t_fault)
            assert int(kv(s)["skipped_non_monotonic"]) >= 1
            h.feed(h.node._on_imu, _tilted(2.0, 10), INC_RATE)  # 8 s back: a time jump, reset (counted)
            assert h.node.counts["resets_backwards"] == 1
            t_fault = time.monotonic()
            bad = _tilted(3.0, 5)
            for m in bad:
                m.linear_acceleration.z = 1e30
            h.feed(h.node._on_imu, bad, INC_RATE)
            h.wait_level("WARN", "implausible input rejected: specific force", since=t_fault)
            # zero stamps: published at the input rate, not 1 in 150
            n0 = len(h.out["inclination"])
            t_fault = time.monotonic()
            h.feed(h.node._on_imu, _tilted(0.0, 60, stamp_zero=True), INC_RATE)
            h.wait_level("WARN", "header stamps unset", since=t_fault)
            h.settle()
            assert len(h.out["inclination"]) - n0 >= 55
            t_rec = time.monotonic()
            h.feed(h.node._on_imu, _tilted(20.0, 150), INC_RATE)
            s = h.wait_level("OK", "calibrated", since=t_rec, timeout=3.5)
            assert kv(s)["skipped_implausible"] == "5" and int(kv(s)["stamp_from_clock"]) >= 58
            for t in INC_OUT:
                assert_outputs_sane(h.out[t])
        finally:
            h.close()


@pytest.mark.parametrize(
    "case", ["nan_temperature_table", "lut_1e300", "lut_keys_descending", "meta_list", "deep_json"]
)
def test_calibration_content_is_checked_not_just_the_crc(tmp_path, case):
    """Item 8: files with a VALID CRC but absurd content are refused by oacp-check-cal (one line naming the
    file, exit 1) and by the node (ERROR, nothing published)."""
    import json
    import zlib
    from oacp_inclinometer.cli import check_cal_main

    body = {"version": 1, "created_utc": "", "source": "", "meta": {}, "lut": None, "temperature": {"model": "none"}}
    lut = {
        "key": "acc",
        "roll": {"keys": [-1.0, 0.0, 1.0], "angles_deg": [-90.0, 0.0, 90.0]},
        "pitch": {"keys": [-1.0, 0.0, 1.0], "angles_deg": [-90.0, 0.0, 90.0]},
    }
    if case == "nan_temperature_table":
        body["temperature"] = {
            "model": "table",
            "t_ref": 25.0,
            "tco_g_per_degC": [0, 0, 0],
            "temps_degC": [-20.0, 25.0, 70.0],
            "B_g_per_degC": [[0, 0, 0], [math.nan, 0, 0]],
        }
        raw = json.dumps(body).encode()
    elif case == "lut_1e300":
        lut["roll"]["angles_deg"] = [-1e300, 0.0, 1e300]
        body["lut"] = lut
        raw = json.dumps(body).encode()
    elif case == "lut_keys_descending":
        lut["pitch"]["keys"] = [1.0, 0.0, -1.0]
        body["lut"] = lut
        raw = json.dumps(body).encode()
    elif case == "meta_list":
        body["meta"] = [1, 2, 3]
        raw = json.dumps(body).encode()
    else:
        raw = (json.dumps(body)[:-1] + ', "x": ' + "[" * 100000 + "]" * 100000 + "}").encode()
    f = tmp_path / f"{case}.cal"
    f.write_bytes(f"OACP-CAL 1 {len(raw)} {zlib.crc32(raw) & 0xFFFFFFFF:08x}\n".encode() + raw)
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = check_cal_main([str(f)])
    lines = err.getvalue().strip().splitlines()
    assert rc == 1 and len(lines) == 1 and str(f) in lines[0] and "invalid content" in lines[0], lines
    with ros_context() as ctx:
        node = _inclinometer(ctx, calibration_file=str(f))
        try:
            level, msg, _ = node._status()[0][1:]
            assert level == 2 and "calibration file refused" in msg and str(f) in msg
        finally:
            node.destroy_node()


# ---- visibility: use_sim_time without /clock (item 10) ----------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("which", ["fusion", "inclinometer", "monitor"])
def test_sim_time_without_clock_still_reports_and_warns(which):
    """Item 10: with use_sim_time:=true and no /clock every node still publishes /diagnostics on a wall-clock
    heartbeat, WARNs 'no /clock', and reports that input is missing."""
    with ros_context() as ctx:
        make = {
            "fusion": lambda: _fusion(ctx, "madgwick", use_sim_time=True),
            "inclinometer": lambda: _inclinometer(ctx, use_sim_time=True),
            "monitor": lambda: _monitor(ctx, use_sim_time=True),
        }[which]
        h = Harness(ctx, make(), [])
        try:
            s = h.wait_level("WARN", "no /clock received", timeout=2.5)
            assert s.name.endswith("clock")
            seen = [x for _, x in h.diags if not x.name.endswith("clock")]
            assert seen, "no main status published"
            assert any(m in seen[-1].message for m in ("no input", "no data yet", "stale"))
        finally:
            h.close()


@pytest.mark.slow
def test_inclinometer_sim_time_without_clock_reports_stopped_input_on_the_wall_clock(tmp_path):
    """use_sim_time:=true, no /clock: when the input stops the inclinometer WARNs 'input
    stale' within 2 s of wall time (its node clock stands still); input again -> the WARN ends."""
    from oacp_inclinometer.calibration import TemperatureModel

    cal = tmp_path / "none.cal"
    _write_cal(cal, TemperatureModel())
    with ros_context() as ctx:
        h = Harness(ctx, _inclinometer(ctx, calibration_file=str(cal), use_sim_time=True), INC_OUT)
        try:
            t0 = time.monotonic()
            h.feed(h.node._on_imu, _tilted(10.0, 30), INC_RATE)
            h.wait_level("OK", "calibrated", since=t0)
            t_stop = time.monotonic()
            s = h.wait_level("WARN", "input stale: nothing for > 1 s of wall clock", since=t_stop)
            assert not s.name.endswith("clock")
            t_rec = time.monotonic()
            h.feed(h.node._on_imu, _tilted(10.6, 30), INC_RATE)
            h.wait_level("OK", "calibrated", since=t_rec)
        finally:
            h.close()


# ---- cold start (item 12) ---------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("which", ["fusion", "inclinometer"])
def test_cold_start_loses_no_sample(tmp_path, which):
    """Item 12: with an EMPTY numba cache the node serves from the kernels' pure-Python form while the compiled
    form is built in the background (imu_driver.common.jit_fallback), so every one of the
    samples sent right after the subscription matched is processed (before: 800 of 800 lost for fusion,
    33 for the inclinometer)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba_cache"))
    n = 400 if which == "fusion" else 200
    r = subprocess.run(
        [sys.executable, str(Path(__file__).with_name("cold_start_probe.py")), which, str(n)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout[-500:] + r.stderr[-2000:]
    received, published = map(int, r.stdout.split()[-2:])
    assert received == n and published == n, (received, published)


# ---- bags: corruption vs truncation vs not finalised, CRCs, SIGKILL loss ----------------------------------------
def _bag(tmp_path, n=16000):
    from imu_driver.bags.bagio import BagWriter, encode_fixed

    t = 1_000_000_000 + np.arange(n, dtype=np.int64) * 5_000_000
    datas = encode_fixed(
        "sensor_msgs/msg/Imu",
        {"linear_acceleration": np.tile([0.0, 0.0, 9.81], (n, 1)), "angular_velocity": np.zeros((n, 3))},
        t_ns=t,
        frame_id="imu",
    )
    path = tmp_path / "bag"
    with BagWriter(path, flush_period_s=None) as w:
        w.add_topic("imu/data_raw", "sensor_msgs/msg/Imu")
        for ti, d in zip(t.tolist(), datas):
            w.write("imu/data_raw", ti, d)
    return path, path / "bag_0.mcap", n


def _replay_offline(path, *extra):
    import contextlib
    import io
    from imu_driver.bags.replay import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(path), "--offline", *extra])
    return rc, out.getvalue(), err.getvalue()


def test_bag_chunk_crcs_written_and_verified(tmp_path):
    """Chunks carry CRC-32s (mcap's own validating reader checks them); 8 corrupted bytes are reported as
    corruption (not truncation), imu-replay --offline exits 3 (0 with --allow-corrupt), the intact chunks are
    still read."""
    from mcap.reader import make_reader
    from imu_driver.bags.bagio import bag_info

    path, mcap_file, n = _bag(tmp_path)
    with open(mcap_file, "rb") as f:
        chunks = list(make_reader(f, validate_crcs=True).iter_messages())
    assert len(chunks) == n
    info = bag_info(path)
    assert info.messages == n and not info.corrupt and info.finalised and info.problems() == []
    rc, out, err = _replay_offline(path)
    assert rc == 0 and "note:" not in out
    data = bytearray(mcap_file.read_bytes())
    mid = len(data) // 2
    data[mid : mid + 8] = bytes(b ^ 0x5A for b in data[mid : mid + 8])  # 8 corrupted bytes
    mcap_file.write_bytes(bytes(data))
    with pytest.raises(Exception):
        with open(mcap_file, "rb") as f:
            list(make_reader(f, validate_crcs=True).iter_messages())
    info = bag_info(path)
    assert info.corrupt and "CRC32" in info.corrupt[0] and not info.truncated and info.finalised
    assert 0 < info.messages < n
    rc, out, err = _replay_offline(path)
    assert rc == 3 and "corrupt" in err and len(err.strip().splitlines()) == 1
    assert "CORRUPT" in out
    rc, out, err = _replay_offline(path, "--allow-corrupt")
    assert rc == 0


def test_bag_folder_offline_reports_corruption_like_one_bag(tmp_path):
    """imu-replay FOLDER --offline (one task per bag, local or Dask): a corrupt bag among good ones exits 3
    naming it (0 with --allow-corrupt), as for a single bag."""
    import shutil

    good, _, _ = _bag(tmp_path / "src")
    folder = tmp_path / "fleet"
    folder.mkdir()
    for name in ("a_good", "b_bad"):
        shutil.copytree(good, folder / name)
    rc, out, err = _replay_offline(folder)
    assert rc == 0, err
    mcap_file = next((folder / "b_bad").glob("*.mcap"))
    data = bytearray(mcap_file.read_bytes())
    mid = len(data) // 2
    data[mid : mid + 8] = bytes(b ^ 0x5A for b in data[mid : mid + 8])
    mcap_file.write_bytes(bytes(data))
    rc, out, err = _replay_offline(folder)
    assert rc == 3 and "corrupt" in err and "b_bad" in err and len(err.strip().splitlines()) == 1
    assert "2 bag(s)" in out
    rc, out, err = _replay_offline(folder, "--allow-corrupt")
    assert rc == 0


def test_bag_zeroed_block_is_corruption_and_truncation_is_not(tmp_path):
    """64 KiB zeroed in the middle: 'corrupt', exit 3 (was: 'truncated', exit 0, 6077 of 16105 read).
    A cut-off file: 'truncated' + 'not finalised', no corruption, exit 0."""
    import shutil
    from imu_driver.bags.bagio import bag_info

    path, mcap_file, n = _bag(tmp_path)
    good = mcap_file.read_bytes()
    cut = tmp_path / "cut"
    shutil.copytree(path, cut)
    (cut / "metadata.yaml").unlink()
    (cut / mcap_file.name).write_bytes(good[: int(len(good) * 0.6)])
    info = bag_info(cut)
    assert info.truncated and not info.corrupt and not info.finalised and 0 < info.messages < n
    notes = info.problems()
    assert any(p.startswith("truncated") for p in notes) and any(p.startswith("not finalised") for p in notes)
    rc, out, err = _replay_offline(cut)
    assert rc == 0 and "truncated" in out and "not finalised" in out and "CORRUPT" not in out
    data = bytearray(good)
    mid = len(data) // 2
    data[mid : mid + 65536] = bytes(65536)
    mcap_file.write_bytes(bytes(data))
    info = bag_info(path)
    assert info.corrupt and not info.truncated, (info.corrupt, info.truncated)
    assert 0.5 * n < info.messages < n  # one 1 MiB chunk lost, the rest read
    rc, out, err = _replay_offline(path)
    assert rc == 3 and "corrupt" in err
    # the zeros over a top-level chunk header: the reader resumes at the next chunk of the summary's index
    import struct

    data = bytearray(good)
    pos, starts = 8, []
    while pos + 9 <= len(data):
        op, ln = struct.unpack_from("<BQ", data, pos)
        if op == 0x06:
            starts.append(pos)
        if op == 0x02:
            break
        pos += 9 + ln
    assert len(starts) >= 4
    data[starts[1] : starts[1] + 65536] = bytes(65536)
    mcap_file.write_bytes(bytes(data))
    info = bag_info(path)
    assert info.corrupt and "resumed at the next indexed chunk" in info.corrupt[0] and not info.truncated
    assert 0.5 * n < info.messages < n


@pytest.mark.slow
def test_sigkill_loss_within_flush_period(tmp_path):
    """A SIGKILLed writer (no summary, no metadata.yaml): the bag reads as 'not finalised' (not corrupt, not
    truncated: whole chunks are flushed) and loses at most one flush period (+ one message interval and the
    scheduling slack of a loaded machine)."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path
    from imu_driver.bags.bagio import bag_info, read_raw

    flush, rate = 0.5, 200.0
    path = tmp_path / "killed"
    p = subprocess.Popen(
        [sys.executable, str(Path(__file__).with_name("sigkill_writer.py")), str(path), str(flush), str(rate)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert p.stdout.readline().strip() == "ready"
        time.sleep(2.3)
        t_kill = time.time_ns()
        os.kill(p.pid, signal.SIGKILL)
    finally:
        p.wait(timeout=10)
    info = bag_info(path)
    assert not info.finalised and not info.corrupt and not info.truncated and info.metadata is False
    assert any(n.startswith("not finalised") for n in info.problems())
    last = max(t for _, t, _, _ in read_raw(path))
    loss = (t_kill - last) * 1e-9
    assert loss <= flush + 1.0 / rate + 0.25, f"lost {loss:.3f} s at a {flush} s flush period"
    rc, out, err = _replay_offline(path)
    assert rc == 0 and "not finalised" in out


# ---- clear errors instead of tracebacks ---------------------------------------------------------------------------
def _bringup(args):
    import contextlib
    import io
    from ptu_reference.bringup.run import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(args)
    return rc, err.getvalue()


@pytest.mark.parametrize(
    "case,expect",
    [
        ("binary", "not a text (UTF-8) parameter file"),
        ("disable_5", "option 'disable' must be a list"),
        ("duration_abc", "option 'duration' must be sim seconds > 0"),
        ("record_string", "option 'record' must be true"),
        ("node_param", "parameter 'temperature_rate_hz': expected a number"),
        ("only_bogus", "unknown node 'bogus_node'"),
        ("output_proc", "cannot create /proc/x"),
        ("unknown_node", "no node of the suite matches '/bogus_sim'"),
    ],
)
def test_bringup_validates_the_whole_config_before_starting(tmp_path, case, expect):
    """suite-bringup: each bad config is one line, exit 2, and NO node is started (validation comes first)."""
    import rclpy as _rclpy

    f = tmp_path / "c.yaml"
    args = ["--config", str(f)]
    body = {
        "disable_5": "suite_bringup:\n  ros__parameters:\n    disable: 5\n",
        "duration_abc": "suite_bringup:\n  ros__parameters:\n    duration: \"abc\"\n",
        "record_string": "suite_bringup:\n  ros__parameters:\n    record: \"false\"\n",
        "node_param": "lsm9ds1_sim:\n  ros__parameters:\n    temperature_rate_hz: \"fast\"\n",
        "unknown_node": "/bogus_sim:\n  ros__parameters:\n    seed: 1\n",
    }.get(case, "{}\n")
    f.write_text(body)
    if case == "binary":
        f.write_bytes(bytes(range(256)) * 4)
    elif case == "only_bogus":
        args += ["--only", "bogus_node"]
    elif case == "output_proc":
        args += ["--output", "/proc/x/y"]
    rc, err = _bringup(args)
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("suite-bringup: error:") and expect in lines[0], err
    assert not _rclpy.ok(), "rclpy was initialised: something started before the config was validated"


@pytest.mark.parametrize(
    "argv,expect",
    [
        (["imu-record", "-o", "/proc/nope/bag"], "cannot create bag"),
        (["imu-record", "-o", "/dev/null/bag"], "cannot create bag"),
        (["imu-record", "--topics", "bad topic!"], "invalid topic name"),
        (["nmni-fusion", "--ros-args", "--params-file", "/nonexistent/x.yaml"], "Couldn't parse params file"),
        (["oacp-inclinometer", "--ros-args", "--params-file", "CORRUPT"], "Couldn't parse params file"),
        (["nmni-fusion", "--ros-args", "-r", "__node:=bad-name"], "Couldn't parse remap rule"),
        (["redundancy-monitor", "--ros-args", "-p", "channel_a_topic:=bad topic name!"], "invalid topic name"),
    ],
)
@pytest.mark.slow
def test_cli_errors_are_one_line(tmp_path, argv, expect):
    """Each of these printed a traceback: now one line naming the problem, non-zero exit."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    argv = list(argv)
    if "CORRUPT" in argv:
        bad = tmp_path / "bad.yaml"
        bad.write_bytes(b"\x00\x01: [\n")
        argv[argv.index("CORRUPT")] = str(bad)
    exe = str(Path(sys.executable).with_name(argv[0]))
    r = subprocess.run([exe] + argv[1:], capture_output=True, text=True, timeout=60, cwd=tmp_path, env=dict(os.environ))
    assert r.returncode != 0
    assert "Traceback" not in r.stderr, r.stderr[-1500:]
    ours = [ln for ln in r.stderr.splitlines() if ln.startswith(f"{argv[0]}: error:")]
    assert len(ours) == 1 and expect in ours[0], r.stderr[-1500:]
