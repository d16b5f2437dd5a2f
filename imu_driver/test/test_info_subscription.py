"""InfoSubscription: the middleware's message info (source timestamp) reaches the callback under rclpy's
EventsExecutor, which passes none to a plain subscription callback, and under the SingleThreadedExecutor; the
subscription is in the graph until destroyed."""

import time

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.experimental import EventsExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from imu_driver.common.info_subscription import InfoSubscription  # noqa: E402
from imu_driver.common.ros_testing import ros_context, spin_until  # noqa: E402

N = 30


@pytest.mark.parametrize("executor", [EventsExecutor, SingleThreadedExecutor])
@pytest.mark.parametrize("raw", [False, True])
def test_every_message_arrives_with_its_source_timestamp(executor, raw):
    with ros_context() as ctx:
        node = rclpy.create_node("info_sub", context=ctx)
        got = []
        sub = InfoSubscription(
            node,
            String,
            "/info_sub_test",
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),
            lambda msg, info, t: got.append((msg, info, t)),
            time.time_ns,
            raw=raw,
        )
        pub = node.create_publisher(String, "/info_sub_test", 100)
        ex = executor(context=ctx)
        ex.add_node(node)
        try:
            assert spin_until(ex, lambda: pub.get_subscription_count() == 1, 10.0)
            assert sub.get_publisher_count() == 1
            sent = []
            for k in range(N):
                sent.append(time.time_ns())
                pub.publish(String(data=f"m{k}"))
            assert spin_until(ex, lambda: len(got) >= N, 10.0), len(got)
            datas = [deserialize_message(m, String).data if raw else m.data for m, _, _ in got]
            want = [f"m{k}" for k in range(N)]
            assert datas == want  # every message, in order
            for (_, info, t), t_sent in zip(got, sent):
                src = info["source_timestamp"]
                assert t_sent <= src <= t, (t_sent, src, t)  # the publisher's clock at publication
            sub.destroy()
            assert spin_until(ex, lambda: pub.get_subscription_count() == 0, 10.0)
            sub.destroy()  # idempotent
        finally:
            ex.shutdown()
            node.destroy_node()
