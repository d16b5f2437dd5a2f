"""A Foxglove client that connects late still gets the latched topics (/tf_static): the static transform is
published once, before the bridge starts; a WebSocket client (``websockets``, subprotocol ``foxglove.sdk.v1``)
connects seconds after the last publication and must receive it, decoded, with the published values.  A second
late client gets it too.  Every wait is bounded."""

import asyncio
import json
import struct
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("foxglove")
websockets = pytest.importorskip("websockets")
tf2_msgs = pytest.importorskip("tf2_msgs.msg")
from geometry_msgs.msg import TransformStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402

from imu_driver.common.ros_testing import ros_context  # noqa: E402
from imu_driver.tools.foxglove_bridge import FoxgloveBridgeNode  # noqa: E402
from imu_driver.tools.foxglove_core import LatchedStore  # noqa: E402

SUBPROTOCOL = "foxglove.sdk.v1"


async def _collect(port, topic, seconds):
    """Connect, subscribe to every channel, return the payloads received on ``topic`` within ``seconds``."""
    got, channels = [], {}
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=10) as ws:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not got:
            try:
                m = await asyncio.wait_for(ws.recv(), 0.5)
            except asyncio.TimeoutError:
                continue
            if isinstance(m, str):
                d = json.loads(m)
                if d["op"] == "advertise":
                    subs = [{"id": c["id"], "channelId": c["id"]} for c in d["channels"]]
                    channels.update({c["id"]: c for c in d["channels"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                continue
            sub_id, _ = struct.unpack_from("<IQ", m, 1)
            if channels[sub_id]["topic"] == topic:
                got.append(m[13:])
    return got, {c["topic"] for c in channels.values()}


def _static_tf(stamp_ns):
    t = TransformStamped()
    t.header.stamp.sec, t.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    t.header.frame_id, t.child_frame_id = "base_link", "imu_link"
    t.transform.translation.x, t.transform.translation.z = 0.12, 0.05
    t.transform.rotation.z, t.transform.rotation.w = 0.7071067811865476, 0.7071067811865476
    return tf2_msgs.TFMessage(transforms=[t])


@pytest.mark.slow
def test_late_client_gets_tf_static():
    with ros_context() as ctx:
        pubn = rclpy.create_node("static_pub", context=ctx)
        latched = QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
        )
        pub = pubn.create_publisher(tf2_msgs.TFMessage, "/tf_static", latched)
        pub.publish(_static_tf(1_000_000_000))  # once, before the bridge exists
        bridge = FoxgloveBridgeNode(
            context=ctx, parameter_overrides=[Parameter("port", value=0), Parameter("discovery_period_s", value=0.2)]
        )
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(pubn)
        ex.add_node(bridge)
        stop = threading.Event()
        th = threading.Thread(
            target=lambda: [ex.spin_once(timeout_sec=0.02) for _ in iter(stop.is_set, True)], daemon=True
        )
        th.start()
        try:
            end = time.monotonic() + 20
            while time.monotonic() < end and not ("/tf_static" in bridge.latched and bridge.latched.kept["/tf_static"]):
                time.sleep(0.05)
            assert "/tf_static" in bridge.latched, "the bridge did not subscribe /tf_static as a latched topic"
            assert bridge.latched.kept["/tf_static"], "the bridge did not receive the latched /tf_static"
            time.sleep(3.0)  # the client joins late: seconds after the only publication
            for _ in range(2):  # and a second late client gets it as well
                got, topics = asyncio.run(_collect(bridge.port, "/tf_static", 15.0))
                assert "/tf_static" in topics
                assert got, "late client received no /tf_static message"
                msg = deserialize_message(got[0], tf2_msgs.TFMessage)
                tf = msg.transforms[0]
                assert (tf.header.frame_id, tf.child_frame_id) == ("base_link", "imu_link")
                assert abs(tf.transform.translation.x - 0.12) < 1e-12
                assert abs(tf.transform.rotation.z - 0.7071067811865476) < 1e-12
            assert bridge.counts["latched_replayed"] >= 2
        finally:
            stop.set()
            th.join(timeout=5)
            ex.shutdown(timeout_sec=1.0)
            bridge.destroy_node()
            pubn.destroy_node()


def test_latched_store_keeps_last_and_hands_out_once():
    s = LatchedStore(depth=2)
    s.add_topic("/tf_static")
    for i in range(3):
        s.keep("/tf_static", bytes([i]), i)
    s.subscribed("/not_latched")
    assert s.take_pending() == []
    s.subscribed("/tf_static")
    s.subscribed("/tf_static")
    assert s.take_pending() == [("/tf_static", [(b"\x01", 1), (b"\x02", 2)])]
    assert s.take_pending() == []
