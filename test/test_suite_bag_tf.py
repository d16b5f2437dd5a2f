"""The main job's bag (suite-bringup) as an integrator opens it in Foxglove: TF (a moving base_link in map from the
fusion estimate, the static mounts of imu_link and the channel links from parameters), /diagnostics and the
monitor topics recorded, one clock for log times, publishers' QoS; and standalone imu-record keeps one clock."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from imu_driver.bags.bagio import bag_info, read_messages

pytest.importorskip("tf2_msgs.msg", reason="tf2_msgs not built (scripts/setup.sh needs cmake and a C compiler)")


@pytest.fixture(scope="module")
def suite_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite") / "bag"
    exe = str(Path(sys.executable).with_name("suite-bringup"))
    r = subprocess.run(
        [exe, "--duration", "4", "--rate-factor", "4", "--output", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return out


def _angle(q1, q2):
    return math.degrees(2 * math.acos(min(1.0, abs(float(np.dot(q1, q2))))))


def _q(r):
    return np.array([r.w, r.x, r.y, r.z])


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@pytest.mark.slow
def test_bag_has_static_mounts_and_a_moving_frame(suite_bag):
    static = [tr for _tp, _t, m in read_messages(suite_bag, topics=["/tf_static"]) for tr in m.transforms]
    mounts = {
        tr.child_frame_id: (
            tr.header.frame_id,
            (tr.transform.translation.x, tr.transform.translation.y, tr.transform.translation.z),
        )
        for tr in static
    }
    assert mounts == {
        "imu_link": ("base_link", (0.0, 0.0, 0.03)),
        "channel_a_link": ("base_link", (0.08, 0.05, 0.0)),
        "channel_b_link": ("base_link", (0.08, -0.05, 0.0)),
    }  # from bringup.yaml
    # matched by header stamp (the sample time; the bag's log time is when the recorder received each message)
    tf = [
        (_ns(m.transforms[0].header.stamp), m.transforms[0]) for _tp, _t, m in read_messages(suite_bag, topics=["/tf"])
    ]
    assert len(tf) > 100 and {(tr.header.frame_id, tr.child_frame_id) for _t, tr in tf} == {("map", "base_link")}
    qs = np.array([_q(tr.transform.rotation) for _t, tr in tf])
    assert max(_angle(qs[0], q) for q in qs) > 5.0  # the frame moves
    est = {
        _ns(m.header.stamp): _q(m.orientation)
        for _tp, _t, m in read_messages(suite_bag, topics=["/nmni_madgwick/imu/data"])
    }
    for t, tr in tf[::25]:  # the transform is the fusion orientation (mount rotation 0)
        assert abs(abs(float(np.dot(est[t], _q(tr.transform.rotation)))) - 1.0) < 1e-12
    ref = {
        _ns(m.header.stamp): _q(m.quaternion) for _tp, _t, m in read_messages(suite_bag, topics=["/ptu/orientation"])
    }
    common = sorted(set(ref) & {t for t, _ in tf})
    assert common and max(_angle(ref[t], qs[[x for x, _ in tf].index(t)]) for t in common[-20:]) < 5.0


@pytest.mark.slow
def test_bag_records_everything_on_one_clock_with_qos(suite_bag):
    info = bag_info(suite_bag)
    for t in (
        "/diagnostics",
        "/monitor/rest_request",
        "/monitor/counters",
        "/inclination/voted",
        "/nmni_madgwick/imu/data",
        "/channel_a/inclination",
        "/tf",
        "/tf_static",
    ):
        assert info.topics.get(t, ("", 0))[1] > 0, t
    assert 3.0 < info.duration < 6.0  # sim seconds: no wall-clock stamp mixed in
    meta = yaml.safe_load((suite_bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["ros_distro"] == "jazzy"
    qos = {
        t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
        for t in meta["topics_with_message_count"]
    }
    assert all(qos.values())
    assert qos["/tf_static"][0]["durability"] == "transient_local" and len(qos["/tf_static"]) == 3
    assert qos["/imu/data_raw"][0]["reliability"] in ("best_effort", "reliable")
    assert qos["/monitor/rest_request"][0]["durability"] == "transient_local"


@pytest.mark.slow
def test_bag_decodes_in_mcap_ros2_as_foxglove_does(suite_bag):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (f,) = suite_bag.glob("*.mcap")
    with open(f, "rb") as fh:
        r = make_reader(fh, decoder_factories=[DecoderFactory()])
        s = r.get_summary()
        schemas = {c.topic: s.schemas[c.schema_id] for c in s.channels.values()}
        assert schemas["/tf"].name == "tf2_msgs/msg/TFMessage" and schemas["/tf"].encoding == "ros2msg"
        n = sum(1 for _ in r.iter_decoded_messages(topics=["/tf", "/tf_static"]))
    assert n > 100


def test_standalone_recorder_one_clock(tmp_path):
    """imu-record started without use_sim_time next to a sim-time publisher: a headerless topic and the
    recorder's own clock follow /clock, so the bag does not span decades."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Bool

    from imu_driver.common.msg_conv import make_imu, ns_to_stamp
    from imu_driver.common.ros_testing import ros_context, spin_until
    from imu_driver.bags.recorder import RecorderNode
    from sensor_msgs.msg import Imu

    out = tmp_path / "rec"
    with ros_context() as ctx:
        feeder = rclpy.create_node("feeder", context=ctx)
        clock = feeder.create_publisher(Clock, "/clock", 10)
        imu = feeder.create_publisher(Imu, "imu/data_raw", 10)
        flag = feeder.create_publisher(Bool, "flag", 10)
        clock.publish(Clock(clock=ns_to_stamp(1_000_000_000_000)))
        rec = RecorderNode(
            context=ctx,
            parameter_overrides=[
                Parameter("output", value=str(out)),
                Parameter("topics", value="imu/data_raw,flag"),
                Parameter("topic_types", value="flag:std_msgs/msg/Bool"),
            ],
        )
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(rec)
        ex.add_node(feeder)
        try:
            assert spin_until(ex, lambda: rec.get_parameter("use_sim_time").value, 5.0)
            assert spin_until(ex, lambda: imu.get_subscription_count() > 0 and flag.get_subscription_count() > 0, 5.0)
            for k in range(50):
                t = 1_000_000_000_000 + k * 10_000_000  # sim time: 1000 s
                clock.publish(Clock(clock=ns_to_stamp(t)))
                imu.publish(make_imu(ns_to_stamp(t), "imu_link", [0.0, 0.0, 0.0], [0.0, 0.0, 9.8]))
                flag.publish(Bool(data=bool(k % 2)))
                spin_until(ex, lambda: False, 0.005)
            assert spin_until(
                ex, lambda: rec.counts.get("/flag", 0) >= 45 and rec.counts.get("/imu/data_raw", 0) >= 45, 10.0
            )
        finally:
            rec.close()
            rec.destroy_node()
            feeder.destroy_node()
    info = bag_info(out)
    assert info.duration < 5.0, info.duration
    assert 999.0 < info.start_ns * 1e-9 < 1001.0


def test_replayed_static_transforms_reach_a_late_subscriber(suite_bag):
    """imu-replay republishes /tf_static latched (reliable, transient local), as its publishers offered it, so
    a viewer that connects after the static transforms were sent (Foxglove bridge) still gets them."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from tf2_msgs.msg import TFMessage

    from imu_driver.common.ros_testing import ros_context, spin_until
    from imu_driver.bags.replay import ReplayNode

    with ros_context() as ctx:
        node = ReplayNode(context=ctx, bag=suite_bag, topics=["/tf_static", "/tf"], rate=20.0, delay=0.0)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        try:
            assert spin_until(ex, lambda: node.finished, 30.0)
            late = Node("late_viewer", context=ctx)
            got = []
            late.create_subscription(
                TFMessage,
                "/tf_static",
                got.append,
                QoSProfile(
                    depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
                ),
            )
            ex.add_node(late)
            assert spin_until(ex, lambda: len(got) >= 3, 10.0)
            assert {m.transforms[0].child_frame_id for m in got} == {"imu_link", "channel_a_link", "channel_b_link"}
            late.destroy_node()
        finally:
            node.destroy_node()
