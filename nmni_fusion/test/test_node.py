"""In-process FusionNode test: simulated LSM9DS1 data_raw in, imu/data + imu/rpy out; bad inputs are each
skipped and counted (never a NaN); resets on backwards stamps and gaps; parameters; Trigger; diagnostics."""

import math
import time
from types import SimpleNamespace

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from imu_driver.common.msg_conv import make_imu, msg_to_quat, ns_to_stamp  # noqa: E402
from imu_driver.common.quaternion import quat_angle, quat_conj, quat_from_rpy, quat_mul  # noqa: E402
from imu_driver.common.ros_testing import ros_context, spin_until  # noqa: E402
from imu_driver.sim.sensor import ErrorParams, simulate  # noqa: E402
from nmni_fusion.node import FusionNode  # noqa: E402
from nmni_fusion.params import ImprovedParams  # noqa: E402
from nmni_fusion.tilt_check import TiltCheckParams  # noqa: E402

TILT_MAX = TiltCheckParams().tilt_check_max

RATE = 119.0


def _sim(n=200):
    t = np.arange(n) / RATE
    q = np.tile(quat_from_rpy(0.2, -0.1, 0.0), (n, 1))
    traj = SimpleNamespace(t=t, q=q, omega=np.zeros((n, 3)), temperature=np.full(n, 25.0))
    return simulate(traj, "lsm9ds1", errors=ErrorParams(seed=4, gyro_bias=[0.01, -0.02, 0.03])), q[0]


@pytest.mark.slow
def test_fusion_node_end_to_end():
    res, q_true = _sim()
    with ros_context() as ctx:
        node = FusionNode(
            "nmni_madgwick",
            context=ctx,
            parameter_overrides=[
                Parameter("algorithm", value="madgwick"),
                Parameter("nmni", value=True),
                Parameter("stale_timeout", value=0.3),
                # the thesis' filter and start-up (rest at power-up, N = 100, n = 10): its bias rule is checked below
                Parameter("variant", value="thesis"),
                Parameter("beta", value=0.40),
                Parameter("nmni_startup", value="rest_at_power_up"),
                Parameter("nmni_bias_samples", value=100),
                Parameter("nmni_window", value=10),
            ],
        )
        feeder = rclpy.create_node("feeder", context=ctx)
        pub = feeder.create_publisher(Imu, "imu/data_raw", qos_profile_sensor_data)
        got, rpys, diags = [], [], []
        feeder.create_subscription(Imu, "imu/data", got.append, 50)
        feeder.create_subscription(Vector3Stamped, "imu/rpy", rpys.append, 50)
        feeder.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(feeder)
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0 and feeder.count_publishers("imu/data") > 0, 5.0)

        def send(i, gyr=None, acc=None, stamp_ns=None, expect_out=True):
            before_rx, before_out = node.counts["received"], len(got)
            msg = make_imu(
                ns_to_stamp(int(res.t_ns[i]) if stamp_ns is None else stamp_ns),
                "imu_link",
                res.gyr[i] if gyr is None else gyr,
                res.acc[i] if acc is None else acc,
            )
            # the subscription is best effort: resend until the node has it
            for _ in range(20):
                pub.publish(msg)
                if spin_until(ex, lambda: node.counts["received"] > before_rx, 0.5):
                    break
            assert node.counts["received"] == before_rx + 1
            if expect_out:
                assert spin_until(ex, lambda: len(got) > before_out, 2.0)

        for i in range(150):
            send(i)
        assert node.counts["published"] == 150 and node.counts["skipped"] == 0
        assert not node.filter.calibrating
        q = msg_to_quat(got[-1].orientation)
        assert math.degrees(quat_angle(quat_mul(q, quat_conj(q_true)))) < 1.0
        assert np.allclose(got[-1].orientation_covariance[0], 0.01**2)
        assert abs(rpys[-1].vector.x - 0.2) < 0.02 and abs(rpys[-1].vector.y + 0.1) < 0.02
        # the NMNI bias is the mean of the first N samples
        assert np.allclose(node.filter.bias, res.gyr[:100].mean(axis=0))

        # bad inputs: each skipped and counted, nothing published for them
        pub_before = node.counts["published"]
        send(150, gyr=[math.nan, 0.0, 0.0], expect_out=False)
        send(151, acc=[0.0, math.inf, 9.8], expect_out=False)
        send(152, acc=[0.0, 0.0, 0.0], expect_out=False)
        assert spin_until(ex, lambda: False, 0.1) is False
        assert node.counts["skipped_nonfinite"] == 2 and node.counts["skipped_zero_norm"] == 1
        assert node.counts["published"] == pub_before
        # backwards stamp -> reset, counted, output still valid
        send(153, stamp_ns=int(res.t_ns[10]))
        assert node.counts["resets_backwards"] == 1
        # a large gap -> reset
        base = int(res.t_ns[10]) + int(5e9)
        send(154, stamp_ns=base)
        assert node.counts["resets_gap"] == 1 and node.counts["resets"] == 2
        for i in range(155, 170):
            send(i, stamp_ns=base + int((i - 154) * 1e9 / RATE))
        assert node.counts["resets"] == 2
        assert all(np.all(np.isfinite(msg_to_quat(m.orientation))) for m in got)
        assert all(np.isfinite([m.vector.x, m.vector.y, m.vector.z]).all() for m in rpys)
        q = msg_to_quat(got[-1].orientation)
        assert math.degrees(quat_angle(quat_mul(q, quat_conj(q_true)))) < 1.0

        # WARN while samples are being skipped, with the per-axis NMNI state in the values
        level, text, kv = node._status()[0][1:]
        assert level == 1 and "skipping" in text
        assert kv["skipped"] == 3 and kv["resets"] == 2 and kv["z_state"] in ("stationary", "moving")
        assert math.isclose(kv["z_omega_bias_rad_s"], float(node.filter.bias[2]))
        assert spin_until(ex, lambda: any(s.name.startswith("/nmni_madgwick: ") for d in diags for s in d.status), 2.5)
        keys = {v.key for d in diags for s in d.status for v in s.values}
        assert {"input_rate_hz", "x_omega_th_rad_s", "y_omega_bias_rad_s", "skipped", "resets"} <= keys

        # parameters: gains at run time via the post-set callback, ranges and read-only enforced
        assert node.set_parameters([Parameter("beta", value=0.1)])[0].successful
        assert node.filter.config.record.beta == 0.1
        r = node.set_parameters([Parameter("beta", value=-1.0)])[0]
        assert not r.successful and "beta" in r.reason
        assert not node.set_parameters([Parameter("algorithm", value="mahony")])[0].successful
        assert node.set_parameters([Parameter("nmni_ars", value=0.0175)])[0].successful
        assert math.isclose(node.filter.config.record.nmni_ars_rad, math.radians(0.0175))

        # Trigger restarts the bias calibration
        cli = feeder.create_client(Trigger, "/nmni_madgwick/restart_bias_calibration")
        assert spin_until(ex, cli.service_is_ready, 5.0)
        fut = cli.call_async(Trigger.Request())
        assert spin_until(ex, fut.done, 5.0) and fut.result().success
        assert node.filter.calibrating

        # stale input -> ERROR
        time.sleep(0.35)
        assert node._status()[0][1] == 2
        ex.shutdown()
        node.destroy_node()
        feeder.destroy_node()


def test_bad_start_parameter_is_rejected_with_its_name():
    with ros_context() as ctx:
        with pytest.raises(ValueError, match="world_frame"):
            FusionNode("bad", context=ctx, parameter_overrides=[Parameter("world_frame", value="XYZ")])


def test_fusion_node_9d_latest_mag_and_reverse_tf():
    from sensor_msgs.msg import MagneticField
    from imu_driver.common.msg_conv import make_mag

    n = 150
    t = np.arange(n) / RATE
    q_true = quat_from_rpy(0.1, 0.15, 0.8)
    traj = SimpleNamespace(t=t, q=np.tile(q_true, (n, 1)), omega=np.zeros((n, 3)), temperature=np.full(n, 25.0))
    # zero declination so that magnetic north = ENU north (the filter aligns to magnetic north)
    res = simulate(traj, "lsm9ds1", errors=ErrorParams(seed=5, earth_field=[0.0, 18.3, -46.4]))
    with ros_context() as ctx:
        node = FusionNode(
            "nmni_mahony9",
            context=ctx,
            parameter_overrides=[
                Parameter("algorithm", value="mahony"),
                Parameter("use_mag", value=True),
                Parameter("reverse_tf", value=True),
                Parameter("world_frame_id", value="enu"),
            ],
        )
        feeder = rclpy.create_node("feeder9", context=ctx)
        pub = feeder.create_publisher(Imu, "imu/data_raw", qos_profile_sensor_data)
        pub_m = feeder.create_publisher(MagneticField, "imu/mag", qos_profile_sensor_data)
        got = []
        feeder.create_subscription(Imu, "imu/data", got.append, 50)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(feeder)
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0 and pub_m.get_subscription_count() > 0, 5.0)
        km = 0
        for i in range(n):
            # the mag runs slower (80 Hz): send it only when a new mag sample exists
            while km < len(res.t_mag_ns) and res.t_mag_ns[km] <= res.t_ns[i]:
                before = node.counts["mag_received"]
                m = make_mag(ns_to_stamp(int(res.t_mag_ns[km])), "imu_link", res.mag[km])
                for _ in range(20):
                    pub_m.publish(m)
                    if spin_until(ex, lambda: node.counts["mag_received"] > before, 0.5):
                        break
                km += 1
            before = node.counts["received"]
            msg = make_imu(ns_to_stamp(int(res.t_ns[i])), "imu_link", res.gyr[i], res.acc[i])
            for _ in range(20):
                pub.publish(msg)
                if spin_until(ex, lambda: node.counts["received"] > before, 0.5):
                    break
        assert spin_until(ex, lambda: len(got) >= n - 5, 3.0)
        assert node.counts["mag_received"] > 0.5 * n * 80.0 / RATE
        q = msg_to_quat(got[-1].orientation)
        assert math.degrees(quat_angle(quat_mul(q, quat_conj(q_true)))) < 2.0  # heading from the magnetometer
        ts = node.transform(got[-1].header.stamp, "imu_link", q)
        assert ts.header.frame_id == "imu_link" and ts.child_frame_id == "enu"
        r = msg_to_quat(ts.transform.rotation)
        assert np.allclose(quat_mul(r, q), [1.0, 0.0, 0.0, 0.0], atol=1e-12)
        ex.shutdown()
        node.destroy_node()
        feeder.destroy_node()


def test_fusion_node_reports_the_hard_iron_tracker():
    """9D improved: a magnet appearing on the resting sensor makes the tracker reject the field (WARN naming the
    disturbance, counters in the values); the node path is the filter core, so the samples go through it
    directly (the DDS path is covered above)."""
    with ros_context() as ctx:
        node = FusionNode(
            "nmni_hi",
            context=ctx,
            parameter_overrides=[
                Parameter("algorithm", value="mahony"),
                Parameter("use_mag", value=True),
                Parameter("variant", value="improved"),
                Parameter("improved_bias_samples", value=200),
                Parameter("improved_window", value=100),
                Parameter("stale_timeout", value=600.0),  # samples go to the core directly: no input topic
            ],
        )
        g = np.zeros(3)
        a = np.array([0.0, 0.0, 9.81])
        field = np.array([0.0, 20e-6, -40e-6])  # T, sensor = world at rest
        rng = np.random.default_rng(2)
        for k in range(800):
            m = field + rng.normal(0, 2e-7, 3) + (np.array([0.0, 0.0, 15e-6]) if k >= 600 else 0.0)
            node.filter.update(g + rng.normal(0, 1e-3, 3), a, m, 0.01)
            if k == 599:  # a clean field: the clean-field heading time constant (mag_tau_clean)
                assert abs(node._status()[0][3]["mag_heading_tau_s"] - ImprovedParams().mag_tau_clean) < 1e-9
            if k == 150:  # the tilt still being aligned (the start-up average): no field reference yet
                assert node._status()[0][3]["mag_reference"] == "none"
            if k == 250:  # the bias adopted at the rest (2 s) ends that wait: the first field, not yet confirmed
                assert node._status()[0][3]["mag_reference"] == "provisional"
            if k == 599:  # switched on at rest: confirmed after mag_rest_first_time (1 s)
                assert node._status()[0][3]["mag_reference"] == "confirmed"
        level, text, kv = node._status()[0][1:]
        assert abs(kv["mag_heading_tau_s"] - ImprovedParams().mag_tau) < 1e-9  # disturbed: mag_tau
        assert kv["mag_hard_iron_state"] == "rejecting" and kv["mag_disturbances"] == 1
        assert kv["mag_samples_rejected"] > 150 and kv["mag_samples_compensated"] == 0
        assert level == 1 and text.startswith("magnetic disturbance: heading on the gyro"), text
        node.destroy_node()


def _roll_stream(seconds=60.0, rate=100.0, deg_per_s=False):
    """A sensor rolling from level to 40° and back about x at 0.05 Hz (at most 6.3 °/s: in deg/s still a plausible
    value in rad/s for the LSM9DS1's range): (t, gyro, acc) rows as a driver publishes them
    (a tilt error that averages out over the check's low-pass, such as an oscillation about the truth, is not
    what the check can see: the roll here is one-sided)."""
    t = np.arange(int(seconds * rate)) / rate
    w = 2 * np.pi * 0.05
    roll = math.radians(20.0) * (1.0 - np.cos(w * t))
    rate_x = math.radians(20.0) * w * np.sin(w * t)
    acc = np.c_[np.zeros_like(t), 9.81 * np.sin(roll), 9.81 * np.cos(roll)]
    gyr = np.c_[np.degrees(rate_x) if deg_per_s else rate_x, np.zeros_like(t), np.zeros_like(t)]
    return t, gyr, acc


def test_fusion_node_warns_when_the_tilt_disagrees_with_gravity():
    """The output check in the node: a driver publishing the gyro in deg/s makes the estimate's tilt disagree with
    the low-passed specific force, the status goes to WARN naming the check and the counters say so; a right
    stream after a reset stays OK.  Samples go to the node's sample path directly (the DDS path is covered above)."""
    with ros_context() as ctx:
        node = FusionNode("nmni_tilt", context=ctx, parameter_overrides=[Parameter("stale_timeout", value=600.0)])
        try:
            t, gyr, acc = _roll_stream(deg_per_s=True)
            warned = None
            for k in range(t.size):
                now = node.get_clock().now().nanoseconds * 1e-9
                assert node._step(now, float(t[k]), *gyr[k].tolist(), *acc[k].tolist()) is not None
                if warned is None and node.tilt.warning:
                    warned = node._status()[0][1:]  # the status while the check warns
            assert warned is not None, node.tilt.max_angle
            level, text, kv = warned
            assert level == 1 and text.startswith("tilt disagrees with gravity"), text
            assert kv["tilt_warnings"] == 1 and kv["tilt_disagreement_deg"] > TILT_MAX, kv
            node._reset("test", "resets_gap")  # a reset starts the check again
            t, gyr, acc = _roll_stream()
            for k in range(t.size):
                now = node.get_clock().now().nanoseconds * 1e-9
                node._step(now, 100.0 + float(t[k]), *gyr[k].tolist(), *acc[k].tolist())
            level, text, kv = node._status()[0][1:]
            assert "tilt disagrees" not in text and kv["tilt_disagreement_max_deg"] < TILT_MAX / 4, (text, kv)
        finally:
            node.destroy_node()
