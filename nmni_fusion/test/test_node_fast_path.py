"""FusionNode fast path: a burst of inputs is queued (deeper default input queue, overridable through
qos_overrides) and every sample is processed exactly like OrientationFilter.update on the same arrays; the
published imu/data and imu/rpy carry exactly the filter's orientation and its roll/pitch/yaw."""

import math

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

from imu_driver.common.msg_conv import make_imu, msg_to_quat, ns_to_stamp, stamp_to_ns, stamp_to_sec  # noqa: E402
from imu_driver.common.quaternion import quat_to_rpy  # noqa: E402
from imu_driver.common.ros_testing import ros_context, spin_until  # noqa: E402
from nmni_fusion.core import OrientationFilter  # noqa: E402
from nmni_fusion.node import INPUT_QUEUE_DEPTH, FusionNode  # noqa: E402

N = 60


def _inputs(seed=1):
    rng = np.random.default_rng(seed)
    t_ns = 1_000_000_000 + np.arange(N) * 1_000_000  # 1 kHz stamps
    gyr = np.column_stack([0.01 * rng.normal(size=N), 0.01 * rng.normal(size=N), 0.3 + 0.01 * rng.normal(size=N)])
    acc = np.column_stack([0.05 * rng.normal(size=N), 0.05 * rng.normal(size=N), np.full(N, 9.81)])
    return t_ns, gyr, acc


def test_burst_is_queued_and_processed_like_the_core():
    t_ns, gyr, acc = _inputs()
    best_effort = QoSProfile(depth=N, reliability=ReliabilityPolicy.BEST_EFFORT)
    with ros_context() as ctx:
        node = FusionNode(
            "fast",
            context=ctx,
            parameter_overrides=[
                Parameter("nmni_bias_samples", value=20),
                Parameter("nmni_window", value=5),
                Parameter("improved_bias_samples", value=20),
                Parameter("improved_window", value=5),
                Parameter("world_frame", value="NED"),
            ],
        )
        assert node.sub_imu.qos_profile.depth == INPUT_QUEUE_DEPTH >= N
        feeder = rclpy.create_node("burst_feeder", context=ctx)
        pub = feeder.create_publisher(Imu, "imu/data_raw", best_effort)
        got, rpys = [], []
        feeder.create_subscription(Imu, "imu/data", got.append, QoSProfile(depth=N))
        feeder.create_subscription(Vector3Stamped, "imu/rpy", rpys.append, QoSProfile(depth=N))
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(feeder)
        try:
            assert spin_until(
                ex,
                lambda: (
                    pub.get_subscription_count() > 0
                    and feeder.count_publishers("imu/data") > 0
                    and feeder.count_publishers("imu/rpy") > 0
                ),
                5.0,
            )
            spin_until(ex, lambda: False, 0.3)  # let discovery settle both ways
            # the whole burst is written before the node's callback runs once
            for i in range(N):
                pub.publish(make_imu(ns_to_stamp(int(t_ns[i])), "imu_link", gyr[i], acc[i]))
            assert spin_until(ex, lambda: node.counts["received"] == N, 5.0), node.counts["received"]
            assert node.counts["published"] == N and node.counts["skipped"] == 0
            assert spin_until(ex, lambda: len(got) == N and len(rpys) == N, 5.0), (len(got), len(rpys))
        finally:
            ex.shutdown()
            node.destroy_node()
            feeder.destroy_node()
    # the node runs its shipped settings (RECOMMENDED) with the overrides above
    ref = OrientationFilter(
        "madgwick",
        True,
        nmni_bias_samples=20,
        nmni_window=5,
        improved_bias_samples=20,
        improved_window=5,
        world_frame="NED",
        **FusionNode.DEFAULTS,
    )
    t = [stamp_to_sec(ns_to_stamp(int(v))) for v in t_ns]  # the node's Δt: header stamp differences
    for i in range(N):
        ref.update(gyr[i], acc[i], None, 0.0 if i == 0 else t[i] - t[i - 1])
        out, r = got[i], rpys[i]
        assert stamp_to_ns(out.header.stamp) == t_ns[i] and stamp_to_ns(r.header.stamp) == t_ns[i]
        assert out.header.frame_id == "imu_link" == r.header.frame_id
        np.testing.assert_array_equal(msg_to_quat(out.orientation), ref.q)
        np.testing.assert_allclose([r.vector.x, r.vector.y, r.vector.z], quat_to_rpy(ref.q), rtol=0, atol=1e-12)
        assert [out.angular_velocity.x, out.angular_velocity.y, out.angular_velocity.z] == gyr[i].tolist()
        assert [out.linear_acceleration.x, out.linear_acceleration.y, out.linear_acceleration.z] == acc[i].tolist()
        assert list(out.orientation_covariance) == [1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4]
        assert list(out.angular_velocity_covariance) == [0.0] * 9
    assert not ref.calibrating and math.isfinite(rpys[-1].vector.z)


def test_input_queue_depth_is_overridable():
    with ros_context() as ctx:
        node = FusionNode(
            "fast_qos",
            context=ctx,
            parameter_overrides=[Parameter("qos_overrides./imu/data_raw.subscription.depth", value=7)],
        )
        try:
            assert node.sub_imu.qos_profile.depth == 7
        finally:
            node.destroy_node()


def test_raw_hot_path_corrupt_and_big_endian_inputs():
    """The raw (serialised) input path: a corrupt buffer is skipped and counted, a big-endian CDR message goes
    through the deserialised path with the same result as the little-endian one, imu/data keeps every other
    field of the input, imu/rpy carries the input header."""
    import math

    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    from imu_driver.common.msg_conv import make_imu, ns_to_stamp
    from imu_driver.common.ros_testing import ros_context, spin_until
    from nmni_fusion.node import FusionNode

    with ros_context() as ctx:
        node = FusionNode("fusion_raw", context=ctx)
        feeder = rclpy.create_node("feeder_raw", context=ctx)
        pub = feeder.create_publisher(Imu, "imu/data_raw", qos_profile_sensor_data)
        got, rpys = [], []
        feeder.create_subscription(Imu, "imu/data", got.append, 50)
        feeder.create_subscription(Vector3Stamped, "imu/rpy", rpys.append, 50)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(feeder)
        assert spin_until(
            ex,
            lambda: (
                pub.get_subscription_count() > 0
                and node.pub_rpy.get_subscription_count() > 0
                and feeder.count_publishers("imu/data") > 0
            ),
            5.0,
        )

        def send(data, expect_out=True):
            rx, n_out = node.counts["received"], len(got)
            for _ in range(20):
                pub.publish(data)
                if spin_until(ex, lambda: node.counts["received"] > rx, 0.5):
                    break
            assert node.counts["received"] == rx + 1
            if expect_out:
                assert spin_until(ex, lambda: len(got) > n_out and len(rpys) >= len(got), 2.0)

        m = make_imu(ns_to_stamp(10_000_000_000), "imu_link_x", [0.001, -0.002, 0.0], [0.3, -0.2, 9.8])
        m.angular_velocity_covariance = [float(i) for i in range(9)]
        send(serialize_message(m))
        out = got[-1]
        assert out.header == m.header and list(out.angular_velocity_covariance) == list(range(9))
        assert math.isfinite(out.orientation.w) and abs(rpys[-1].vector.x - math.atan2(-0.2, 9.8)) < 1e-6
        assert rpys[-1].header == m.header
        skipped = node.counts["skipped"]
        send(b"\x00\x01\x00\x00" + b"\xff" * 7, expect_out=False)  # truncated / corrupt
        assert node.counts["skipped"] == skipped + 1
        # the same sample again as big-endian CDR (encapsulation 00 00): deserialised path
        import struct

        le = serialize_message(
            make_imu(ns_to_stamp(10_010_000_000), "imu_link_x", [0.001, -0.002, 0.0], [0.3, -0.2, 9.8])
        )
        n = struct.unpack_from("<I", le, 12)[0]
        be = bytearray(b"\x00\x00\x00\x00" + struct.pack(">iII", 10, 10_000_000, n) + le[16 : 16 + n])
        be += b"\x00" * (-(len(be) - 4) % 8)
        vals = struct.unpack_from("<37d", le, len(be))
        be += struct.pack(">37d", *vals)
        send(bytes(be))
        assert got[-1].header.stamp.nanosec == 10_000_000 and node.counts["published"] == 2
        assert abs(got[-1].orientation.w - out.orientation.w) < 1e-3
