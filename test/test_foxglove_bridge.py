"""suite-foxglove against real nodes, through a real Foxglove WebSocket client (``websockets`` speaking the
``foxglove.sdk.v1`` protocol on 127.0.0.1): advertised channels, decoded messages (CDR with the advertised
ros2msg schema, JSON, protobuf FrameTransforms via the advertised FileDescriptorSet), rejection of non-finite
values, and survival of a client that disconnects mid-stream.  Every wait is bounded."""

import asyncio
import base64
import json
import math
import struct
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("foxglove")
websockets = pytest.importorskip("websockets")
pytest.importorskip("google.protobuf")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import QuaternionStamped, Vector3Stamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

from imu_driver.common.msg_conv import make_imu, ns_to_stamp  # noqa: E402
from imu_driver.common.ros_testing import ros_context  # noqa: E402
from imu_driver.tools.foxglove_bridge import BridgeParams, FoxgloveBridgeNode  # noqa: E402
from imu_driver.tools.foxglove_core import RateCap, frame_name, selected, status_json, unit_quaternion, vector_degrees  # noqa: E402,E501
from nmni_fusion.node import FusionNode  # noqa: E402
from redundancy_monitor.node import MonitorNode  # noqa: E402

ROLL = 0.2
SUBPROTOCOL = "foxglove.sdk.v1"
WANTED = (
    "/nmni_madgwick/imu/data",
    "/nmni_madgwick/imu/rpy",
    "/foxglove/transforms",
    "/foxglove/deg/nmni_madgwick/imu/rpy",
    "/diagnostics",
    "/inclination/voted",
    "/monitor/counters",
    "/foxglove/status/monitor/counters",
    "/channel_a/inclination",
    "/channel_b/inclination",
)


class Graph:
    def __init__(self, ctx):
        self.fusion = FusionNode(
            "nmni_madgwick",
            context=ctx,
            cli_args=["--ros-args", "-r", "imu/data:=nmni_madgwick/imu/data", "-r", "imu/rpy:=nmni_madgwick/imu/rpy"],
            parameter_overrides=[Parameter("algorithm", value="madgwick"), Parameter("nmni", value=True)],
        )
        self.monitor = MonitorNode("monitor", context=ctx)
        self.bridge = FoxgloveBridgeNode(
            context=ctx,
            parameter_overrides=[
                Parameter("port", value=0),
                Parameter("discovery_period_s", value=0.2),
                Parameter("max_rate_hz", value=200.0),
            ],
        )
        self.feeder = rclpy.create_node("feeder", context=ctx)
        self.pub = self.feeder.create_publisher(Imu, "imu/data_raw", qos_profile_sensor_data)
        self.pa = self.feeder.create_publisher(Vector3Stamped, "channel_a/inclination", 10)
        self.pb = self.feeder.create_publisher(Vector3Stamped, "channel_b/inclination", 10)
        self.pq = self.feeder.create_publisher(QuaternionStamped, "ptu/orientation", 10)
        self.bad = threading.Event()  # publish NaN on the reference / a channel while set
        self.i = 0
        self.t0 = time.time_ns()
        self.feeder.create_timer(0.01, self.tick)
        self.ex = SingleThreadedExecutor(context=ctx)
        for n in (self.fusion, self.monitor, self.bridge, self.feeder):
            self.ex.add_node(n)
        self.stop = threading.Event()
        self.th = threading.Thread(target=self.spin, daemon=True)
        self.th.start()

    def tick(self):
        self.i += 1
        stamp = ns_to_stamp(self.t0 + self.i * 10_000_000)
        g = 9.81
        self.pub.publish(make_imu(stamp, "imu_link", [0.0, 0.0, 0.0], [0.0, g * math.sin(ROLL), g * math.cos(ROLL)]))
        if self.i % 2:
            return
        nan = self.bad.is_set()
        for p in (self.pa, self.pb):
            m = Vector3Stamped()
            m.header.stamp = stamp
            m.vector.x, m.vector.y = (float("nan") if nan and p is self.pb else 0.1), -0.05
            p.publish(m)
        q = QuaternionStamped()
        q.header.stamp = stamp
        q.quaternion.w = float("nan") if nan else 1.0
        self.pq.publish(q)

    def spin(self):
        while not self.stop.is_set():
            self.ex.spin_once(timeout_sec=0.02)

    def close(self):
        self.stop.set()
        self.th.join(timeout=5)
        self.ex.shutdown(timeout_sec=1.0)
        for n in (self.fusion, self.monitor, self.bridge, self.feeder):
            n.destroy_node()


@pytest.fixture(scope="module")
def graph():
    with ros_context() as ctx:
        g = Graph(ctx)
        try:
            yield g
        finally:
            g.close()


def _proto_class(channel):
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


async def _session(port, want, seconds, *, abort_after=None):
    """Connect, subscribe to every advertised channel, collect decoded messages per topic for ``seconds``."""
    got: dict[str, list] = {}
    channels: dict[int, dict] = {}
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=10) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        info = json.loads(await asyncio.wait_for(ws.recv(), 10))
        assert info["op"] == "serverInfo"
        end = time.monotonic() + seconds
        n_bin = 0
        while time.monotonic() < end:
            try:
                m = await asyncio.wait_for(ws.recv(), 0.5)
            except asyncio.TimeoutError:
                continue
            if isinstance(m, str):
                d = json.loads(m)
                if d["op"] == "advertise":
                    subs = []
                    for c in d["channels"]:
                        channels[c["id"]] = c
                        subs.append({"id": c["id"], "channelId": c["id"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                continue
            assert m[0] == 0x01  # MessageData
            sub_id, _log_time = struct.unpack_from("<IQ", m, 1)
            ch = channels[sub_id]
            payload = m[13:]
            got.setdefault(ch["topic"], []).append((ch, payload))
            n_bin += 1
            if abort_after is not None and n_bin >= abort_after:
                ws.transport.abort()  # vanish mid-stream, no close handshake
                return got, channels
            if want and all(len(got.get(t, ())) >= 3 for t in want):
                break
    return got, channels


@pytest.mark.slow
def test_channels_and_decoded_messages(graph):
    assert BridgeParams().host == "127.0.0.1" and graph.bridge.url.startswith("ws://127.0.0.1:")
    got, channels = asyncio.run(_session(graph.bridge.port, WANTED, 25.0))
    topics = {c["topic"]: c for c in channels.values()}
    for t in WANTED:
        assert t in topics, f"{t} not advertised; got {sorted(topics)}"
        assert len(got.get(t, ())) >= 3, f"no messages on {t}"
    assert "/clock" not in topics and "/ptu/truth" not in topics  # excluded by default
    # CDR with the advertised ros2msg schema: decoded as the ROS message
    c = topics["/nmni_madgwick/imu/rpy"]
    assert (c["encoding"], c["schemaName"], c["schemaEncoding"]) == (
        "cdr",
        "geometry_msgs/msg/Vector3Stamped",
        "ros2msg",
    )
    assert "float64 x" in c["schema"]
    rpy = deserialize_message(got["/nmni_madgwick/imu/rpy"][-1][1], Vector3Stamped)
    assert abs(rpy.vector.x - ROLL) < 0.05
    diag = deserialize_message(got["/diagnostics"][-1][1], DiagnosticArray)
    assert diag.status and all(s.name for s in diag.status)
    # JSON degrees
    deg = json.loads(got["/foxglove/deg/nmni_madgwick/imu/rpy"][-1][1])
    assert abs(deg["roll"] - math.degrees(ROLL)) < 3.0 and set(deg) >= {"roll", "pitch", "yaw", "stamp"}
    # the monitor's state and counters as JSON numbers
    st = json.loads(got["/foxglove/status/monitor/counters"][-1][1])
    assert st["level_name"] in ("OK", "WARN", "ERROR", "STALE")
    assert any(isinstance(v, (int, float)) for v in st["values"].values())
    # protobuf FrameTransforms with the SDK's schema, decoded with the advertised descriptor set
    c = topics["/foxglove/transforms"]
    assert (c["encoding"], c["schemaName"]) == ("protobuf", "foxglove.FrameTransforms")
    cls = _proto_class(c)
    frames = {}
    for _, payload in got["/foxglove/transforms"]:
        for tf in cls.FromString(payload).transforms:
            frames[tf.child_frame_id] = tf
    tf = frames["nmni_madgwick"]
    assert tf.parent_frame_id == "world"
    q = tf.rotation
    roll = math.atan2(2 * (q.w * q.x + q.y * q.z), 1 - 2 * (q.x**2 + q.y**2))
    assert abs(roll - ROLL) < 0.05
    assert "ptu" in frames and frames["ptu"].rotation.w == pytest.approx(1.0)


@pytest.mark.slow
def test_nonfinite_never_sent_and_client_abort_survived(graph):
    before = graph.bridge.counts["rejected_nonfinite"]
    graph.bad.set()
    try:
        # a client that vanishes mid-stream (TCP abort after 40 messages)
        asyncio.run(_session(graph.bridge.port, (), 15.0, abort_after=40))
        got, channels = asyncio.run(
            _session(graph.bridge.port, ("/foxglove/transforms", "/foxglove/deg/channel_b/inclination"), 6.0)
        )
    finally:
        graph.bad.clear()
    assert graph.bridge.counts["rejected_nonfinite"] > before
    for _, payload in got.get("/foxglove/deg/channel_b/inclination", []):
        assert "NaN" not in payload.decode() and all(math.isfinite(v) for k, v in json.loads(payload).items())
    topics = {c["topic"]: c for c in channels.values()}
    cls = _proto_class(topics["/foxglove/transforms"])
    for _, payload in got["/foxglove/transforms"]:
        for tf in cls.FromString(payload).transforms:
            assert tf.child_frame_id != "ptu" or all(math.isfinite(getattr(tf.rotation, k)) for k in "xyzw")
    # after the abort the bridge still serves a new client with fresh data, and has forgotten the dead one
    got, _ = asyncio.run(_session(graph.bridge.port, ("/nmni_madgwick/imu/rpy",), 15.0))
    assert len(got["/nmni_madgwick/imu/rpy"]) >= 3
    end = time.monotonic() + 5
    while graph.bridge.listener.subscriptions and time.monotonic() < end:
        time.sleep(0.05)
    assert graph.bridge.listener.subscriptions == 0
    status = graph.bridge._status()[0]
    assert status[3]["relayed"] > 0 and status[3]["transforms"] > 0


def test_bridge_refuses_a_port_in_use(graph):
    with ros_context() as ctx:
        with pytest.raises(ValueError, match="cannot serve Foxglove WebSocket on 127.0.0.1"):
            FoxgloveBridgeNode("second", context=ctx, parameter_overrides=[Parameter("port", value=graph.bridge.port)])


def test_console_script_one_line_errors():
    import os
    import subprocess
    import sys

    exe = os.path.join(os.path.dirname(sys.executable), "suite-foxglove")
    if not os.path.exists(exe):
        pytest.skip("console script not installed (run scripts/setup.sh)")
    r = subprocess.run([exe, "--ros-args", "-p", "port:=70000"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("suite-foxglove: error: ") and "port" in r.stderr


def test_core_helpers():
    assert selected("/a/b", [], ["/clock"]) and not selected("/clock", [], ["/clock"])
    assert selected("/channel_a/x", ["/channel_a/*"], []) and not selected("/channel_b/x", ["/channel_a/*"], [])
    assert frame_name("/nmni_mahony/imu/data") == "nmni_mahony" and frame_name("/ptu/orientation") == "ptu"
    assert frame_name("/imu/data") == "imu"
    assert unit_quaternion(0, 0, 0, float("nan")) is None and unit_quaternion(0, 0, 0, 0) is None
    assert unit_quaternion(0, 0, 0, 5.0) is None and unit_quaternion(0, 0, 0, 1.02) == pytest.approx((0, 0, 0, 1))
    assert vector_degrees(float("inf"), 0, 0) is None and vector_degrees(1e6, 0, 0) is None
    assert vector_degrees(math.pi / 2, 0, 0)["roll"] == pytest.approx(90.0)
    s = status_json(1, "m", "msg", "hw", {"warnings": "12", "ratio": "0.5", "state": "OK", "x": "nan"})
    assert s["values"] == {"warnings": 12, "ratio": 0.5, "state": "OK", "x": "nan"} and s["level_name"] == "WARN"
    cap = RateCap(10.0)
    sent = sum(cap.allow("t", i * 0.01) for i in range(100))  # 100 Hz for 1 s, capped at 10 Hz
    assert sent == 10 and cap.dropped_total == 90
    assert cap.allow("t", 0.0)  # clock jumped back (sim time restarted): restart
    with pytest.raises(ValueError):
        RateCap(0.0)
