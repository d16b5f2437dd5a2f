"""RecorderNode and the ``imu-record`` CLI: chosen topics -> rosbag2 MCAP (via :mod:`imu_driver.bags.bagio`).

Subscriptions are raw (serialised CDR is written as received, no re-encoding) with a best-effort, deep
queue (compatible with reliable and best-effort publishers); latched topics (``/tf_static``,
``monitor/rest_request``, or any topic whose publishers are all transient-local) are subscribed reliable and
transient-local, as ``ros2 bag record`` adapts to its publishers, so messages sent before the recorder started
are recorded too.  Topic types come from the suite's known names (``imu/data_raw`` ...) or from graph discovery
(polled every 0.2 s until every topic is found).  Each topic's ``offered_qos_profiles`` are its publishers' QoS
at its first message.

Timing as ``ros2 bag record``: the log time of a message is its receive time on the recorder's ROS clock
(sim time under ``use_sim_time``; the recorder switches ``use_sim_time`` on by itself as soon as ``/clock`` is
published), its publish time the middleware's source timestamp (the message info's ``source_timestamp``: the
publisher's system clock at publication, also under sim time, as rosbag2 records it), and the header stamps stay as
published.  The subscriptions are :class:`~imu_driver.common.info_subscription.InfoSubscription` s, which get the
message info under every executor (rclpy 7.1's EventsExecutor, which ``imu-record`` and ``suite-bringup`` spin,
does not pass it to a subscription callback); the receive time is taken when the message is taken from the
middleware.  A message without a source timestamp (0: the middleware gives none) gets its log time as publish
time and is counted (:attr:`RecorderNode.publish_time_fallbacks`, in diagnostics and in the final log line);
``publish_time: log`` makes every publish time the log time.  A driver's latency or a
clock fault therefore shows in the recording as log time - header stamp.  A message that arrives before any
valid time (sim time before the first /clock) is held and written at the first valid time.
``stamp_source: header`` makes the header stamp the log time instead (a TFMessage: its first transform's
stamp; a message without a header: the receive time).  Chunks are flushed to disk every
``flush_period_s``; ``close()`` (Ctrl-C, SIGTERM, bringup exit) first takes every message already delivered,
then finalises the bag (summary + metadata.yaml).  ``compression: zstd`` compresses the MCAP chunks;
``split_bytes`` / ``split_duration_s`` split the bag as rosbag2 does (``<name>_0.mcap``, ``<name>_1.mcap``, ...).
"""

from __future__ import annotations

import datetime
import functools
import struct
from dataclasses import dataclass
from pathlib import Path

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from imu_driver.bags.bagio import SUITE_TYPES, BagError, BagWriter, message_class
from imu_driver.common.info_subscription import InfoSubscription
from imu_driver.common.params import ParamError, ParamSpec, param
from imu_driver.common.ros_names import check_topic_name
from imu_driver.common.ros_node import OK, WARN, DiagnosticsPublisher, SpecParameters, hardware_id

__all__ = ["RecorderParams", "RecorderNode", "DEFAULT_TOPICS", "main"]

DEFAULT_TOPICS = "imu/data_raw,imu/mag,imu/temperature,ptu/orientation,ptu/rpy,bench/temperature"


@dataclass(frozen=True)
class RecorderParams(ParamSpec):
    """Parameters of the recorder."""

    output: str = param("", "bag directory to create ('' = ./out/record_<UTC time>)", read_only=True)
    topics: str = param(
        DEFAULT_TOPICS,
        "comma-separated topics to record (relative names resolve in the node's namespace)",
        read_only=True,
    )
    topic_types: str = param(
        "",
        "comma-separated topic:type for topics the recorder cannot guess, e.g. 'a/b:std_msgs/msg/Float64'",
        read_only=True,
    )
    stamp_source: str = param(
        "receive",
        "bag log time: receive time on the node's ROS clock (as ros2 bag "
        "record; sim time under use_sim_time) or the message header stamp",
        choices=("receive", "header"),
        read_only=True,
    )
    publish_time: str = param(
        "middleware",
        "bag publish time: the middleware's source timestamp (the publisher's system clock, as rosbag2; the log time "
        "for a message without one, counted) or the log time",
        choices=("middleware", "log"),
        read_only=True,
    )
    flush_period_s: float = param(
        0.5, "write the pending chunk to disk at least this often (wall)", unit="s", min=0.0, max=3600.0
    )
    queue_depth: int = param(5000, "subscription queue depth", min=1, max=1000000, read_only=True)
    overwrite: bool = param(False, "replace an existing bag directory", read_only=True)
    compression: str = param("none", "MCAP chunk compression", choices=("none", "zstd"), read_only=True)
    split_bytes: int = param(
        0,
        "start a new bag file after this many bytes (0 = no split; rosbag2 --max-bag-size)",
        unit="B",
        min=0,
        max=2**62,
        read_only=True,
    )
    split_duration_s: float = param(
        0.0,
        "start a new bag file after this much log time (0 = no split; rosbag2 --max-bag-duration)",
        unit="s",
        min=0.0,
        max=1e9,
        read_only=True,
    )
    auto_sim_time: bool = param(
        True, "switch use_sim_time on when /clock is published (one clock for log times)", read_only=True
    )

    def topic_list(self) -> list[str]:
        return [t.strip() for t in self.topics.split(",") if t.strip()]

    def type_map(self) -> dict[str, str]:
        out = {}
        for item in (x.strip() for x in self.topic_types.split(",") if x.strip()):
            if ":" not in item:
                raise ParamError("topic_types", f"expected topic:type, got {item!r}")
            k, v = item.split(":", 1)
            out[k.strip()] = v.strip()
        return out

    def validate(self) -> None:
        if not self.topic_list():
            raise ParamError("topics", "need at least one topic")
        self.type_map()


#: topics whose publishers latch (reliable + transient local): recorded with a matching subscription
LATCHED = ("/tf_static", "monitor/rest_request")


def _guess_type(name: str) -> str | None:
    key = name.lstrip("/")
    for suffix, t in SUITE_TYPES.items():
        s = suffix.lstrip("/")
        if key == s or key.endswith("/" + s):
            return t
    return None


class RecorderNode(Node):
    """Records chosen topics into a rosbag2 MCAP bag until :meth:`close`."""

    @classmethod
    def param_specs(cls):
        """The parameter specs this node declares (``--help`` lists them)."""
        return (RecorderParams,)

    def __init__(self, node_name: str = "recorder", **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = SpecParameters(self, [RecorderParams], on_change=self._on_change)
        p: RecorderParams = self.params.get(RecorderParams)
        #: publish times from the middleware's message info (else the log time)
        self.middleware_publish_time = p.publish_time == "middleware"
        #: messages recorded with the log time as publish time although publish_time is middleware (no source
        #: timestamp from the middleware)
        self.publish_time_fallbacks = 0
        out = p.output or str(
            Path("out") / ("record_" + datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ"))
        )
        self.output = Path(out)
        for t in p.topic_list():
            check_topic_name(self, "topics", t)  # one-line error before anything is created
        self.writer = BagWriter(
            self.output,
            overwrite=p.overwrite,
            flush_period_s=p.flush_period_s,
            compression=p.compression,
            split_bytes=p.split_bytes,
            split_duration_s=p.split_duration_s,
        )
        self.counts: dict[str, int] = {}
        self.types: dict[str, str] = {}
        self._held: list[tuple[str, bytes, int | None]] = []
        self.held_total = 0
        self.tf_like: set[str] = set()
        self.unavailable: dict[str, str] = {}
        self.pending: dict[str, str | None] = {}
        self.stamped: dict[str, bool] = {}
        self._subs = {}
        explicit = p.type_map()
        for t in p.topic_list():
            full = self.resolve_topic_name(t)
            typ = explicit.get(t) or explicit.get(full) or _guess_type(full)
            self.pending[full] = typ
            if typ is not None:
                self._subscribe(full, typ)
        self._discovery = (
            self.create_timer(0.2, self._discover) if any(v is None for v in self.pending.values()) else None
        )
        self.closed = False
        self._clock_check = self.create_timer(0.2, self._check_clock) if p.auto_sim_time else None
        # sim time for the log times from the recorder's own /clock subscription with a deep queue: rclpy's time
        # source subscribes with depth 1, which was seen to take only the first and last /clock of a publisher in
        # another process under load (the log times of a replayed bag then stood still)
        from rosgraph_msgs.msg import Clock

        self._sim_ns = 0
        self._clock_sub = self.create_subscription(
            Clock,
            "/clock",
            self._on_clock,
            QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST),
        )
        self.diag = DiagnosticsPublisher(self, self._status, hardware_id=hardware_id(self, "recorder"), task="recorder")
        self._flush_timer = _wall_flush_timer(self, p.flush_period_s)
        self.get_logger().info(f"recording {', '.join(self.pending)} -> {self.output}")

    def _on_change(self, values) -> None:
        self.writer.flush_period_s = values["RecorderParams"].flush_period_s

    def _check_clock(self) -> None:
        if self.get_parameter("use_sim_time").value:
            self._clock_check.cancel()
        elif self.count_publishers("/clock") > 0:
            self.set_parameters([Parameter("use_sim_time", value=True)])
            self.get_logger().info("/clock is published: use_sim_time on (one clock for the bag's log times)")
            self._clock_check.cancel()

    def _latched(self, topic: str) -> bool:
        if any(topic == self.resolve_topic_name(t) for t in LATCHED):
            return True
        pubs = self.get_publishers_info_by_topic(topic)
        return bool(pubs) and all(
            i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
            and i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
            for i in pubs
        )

    def _subscribe(self, topic: str, typ: str) -> None:
        try:
            cls = message_class(typ)
        except BagError as e:  # e.g. tf2_msgs not built (scripts/setup.sh needs cmake and a compiler)
            self.unavailable[topic] = typ
            self.pending[topic] = typ
            self.get_logger().warning(f"not recording {topic}: {e}")
            return
        self.types[topic] = typ
        fields = list(cls.get_fields_and_field_types().items())
        first = fields[0] if fields else ("", "")
        self.stamped[topic] = first[1] in ("std_msgs/Header", "builtin_interfaces/Time")
        if typ == "tf2_msgs/msg/TFMessage":
            self.tf_like.add(topic)
        depth = self.params.get(RecorderParams).queue_depth
        if self._latched(topic):
            qos = QoSProfile(
                depth=depth,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
                history=HistoryPolicy.KEEP_LAST,
            )
        else:
            qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
        self.counts[topic] = 0
        if self.middleware_publish_time:  # the message info (source timestamp) under any executor
            self._subs[topic] = InfoSubscription(
                self, cls, topic, qos, functools.partial(self._on_msg, topic), self._now_ns, raw=True
            )
        else:
            self._subs[topic] = self.create_subscription(
                cls, topic, lambda data, topic=topic: self._on_msg(topic, data, None, self._now_ns()), qos, raw=True
            )
        self.pending[topic] = typ

    def _discover(self) -> None:
        known = dict(self.get_topic_names_and_types())
        for topic, typ in list(self.pending.items()):
            if typ is None and topic in known and known[topic]:
                self._subscribe(topic, known[topic][0])
        if all(v is not None for v in self.pending.values()):
            self._discovery.cancel()

    def _add_to_bag(self, topic: str) -> None:
        """Register the topic in the bag with its publishers' offered QoS (as rosbag2 records them)."""
        pubs = [i.qos_profile for i in self.get_publishers_info_by_topic(topic)]
        self.writer.add_topic(topic, self.types[topic], qos=pubs or None)

    def _stamp(self, topic: str, data: bytes) -> int | None:
        """Header stamp (ns) of a CDR message, or None (no header, or header mode off)."""
        if self.params.get(RecorderParams).stamp_source != "header":
            return None
        if self.stamped.get(topic) and len(data) >= 12:
            sec, nsec = struct.unpack_from("<iI", data, 4)  # CDR (little endian): header.stamp first
            return sec * 1_000_000_000 + nsec
        if topic in self.tf_like and len(data) >= 16:
            (n,) = struct.unpack_from("<I", data, 4)  # TFMessage: transforms[0].header.stamp
            if n > 0:
                sec, nsec = struct.unpack_from("<iI", data, 8)
                return sec * 1_000_000_000 + nsec
        return None

    def _on_msg(self, topic: str, data: bytes, info: dict | None, receive_ns: int) -> None:
        """One message: ``info`` the middleware's message info (None: publish time = log time), ``receive_ns`` the
        recorder's clock when it was taken."""
        if self.closed:
            return
        src = info.get("source_timestamp") if isinstance(info, dict) else None
        pub = int(src) if src else None  # 0 / missing: the middleware gave no source timestamp
        if pub is None and self.middleware_publish_time:
            self.publish_time_fallbacks += 1
        t_ns = self._stamp(topic, data)
        if t_ns is None or t_ns <= 0:
            t_ns = receive_ns
            if t_ns <= 0:
                # no valid time yet (sim time before the first /clock): hold, write at the first valid time
                if len(self._held) < 10000:
                    self._held.append((topic, bytes(data), pub))
                    self.held_total += 1
                return
        if self._held:
            held, self._held = self._held, []
            for tp, d, p in held:
                self._write(tp, t_ns, d, p)
        self._write(topic, t_ns, bytes(data), pub)

    def _on_clock(self, msg) -> None:
        self._sim_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec

    def _now_ns(self) -> int:
        """The recorder's ROS clock: under use_sim_time the latest /clock (0 before the first), else the node clock
        (system time)."""
        if self.get_parameter("use_sim_time").value:
            return self._sim_ns
        return self.get_clock().now().nanoseconds

    def _write(self, topic: str, t_ns: int, data: bytes, publish_ns: int | None = None) -> None:
        if self.counts[topic] == 0 and topic not in self.writer.counts:
            self._add_to_bag(topic)
        self.writer.write(topic, t_ns, data, publish_ns=publish_ns)
        self.counts[topic] += 1

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    def close(self) -> Path:
        """Finalise the bag (idempotent); returns its path."""
        if not self.closed:
            self.closed = True
            if self._held:  # no valid time ever arrived: the node clock (wall when not on sim time)
                t = max(self._now_ns(), 1)
                held, self._held = self._held, []
                for tp, d, p in held:
                    self._write(tp, t, d, p)
            for topic in self.types:  # subscribed topics without messages are listed too (rosbag2)
                if topic not in self.writer.counts and topic not in self.unavailable:
                    self._add_to_bag(topic)
            self.writer.close()
            fallback = (
                f"; {self.publish_time_fallbacks} without a middleware publish time (publish time = log time)"
                if self.publish_time_fallbacks
                else ""
            )
            self.get_logger().info(f"bag finalised: {self.output} ({self.message_count} messages{fallback})")
        return self.output

    def destroy_node(self):
        self.close()
        for sub in self._subs.values():
            if isinstance(sub, InfoSubscription):
                sub.destroy()
        return super().destroy_node()

    def _status(self):
        missing = [t for t, v in self.pending.items() if v is None]
        level, msg = (WARN, "topics not yet discovered: " + ", ".join(missing)) if missing else (OK, "recording")
        if self.unavailable:
            level = WARN
            msg += "; message type not installed, not recorded: " + ", ".join(sorted(self.unavailable))
        if self.closed:
            msg = "closed"
        kv = {f"count {t}": n for t, n in self.counts.items()}
        kv["output"] = str(self.output)
        kv["held_until_valid_time"] = self.held_total
        kv["publish_time"] = self.params.get(RecorderParams).publish_time
        kv["publish_time_from_log_time"] = self.publish_time_fallbacks
        return [("", level, msg, kv)]


def _wall_flush_timer(node: "RecorderNode", period: float):
    """Flush the pending chunk every ``period`` s of wall time even when no message arrives (the write path
    flushes only on a write), so a SIGKILL loses at most one flush period of what was received."""
    from rclpy.clock import Clock, ClockType

    def tick():
        if not node.closed:
            node.writer.flush()

    return node.create_timer(period, tick, clock=Clock(clock_type=ClockType.STEADY_TIME))


def main(args=None) -> int:
    """``imu-record [-o DIR] [--topics a,b] [--ros-args ...]``: record until Ctrl-C / SIGTERM."""
    import argparse
    import sys

    from imu_driver.common.node_main import ROS_USAGE, parameters_help, run_node, split_ros_args

    argv = list(sys.argv[1:] if args is None else args)
    argv, ros_args = split_ros_args(argv)
    ap = argparse.ArgumentParser(
        prog="imu-record",
        description="record topics into a rosbag2 MCAP bag",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=f"ROS arguments: {ROS_USAGE}\n\nnode parameters (-p NAME:=VALUE):\n"
        + parameters_help((RecorderParams,)),
    )
    ap.add_argument("-o", "--output", default="", help="bag directory to create (default ./out/record_<time>)")
    ap.add_argument("--topics", default=None, help=f"comma-separated topics (default {DEFAULT_TOPICS})")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing output directory")
    ap.add_argument(
        "--compression",
        choices=("none", "zstd"),
        default=None,
        help="MCAP chunk compression (as ros2 bag record --storage-preset-profile zstd_fast)",
    )
    ap.add_argument(
        "-b",
        "--max-bag-size",
        type=int,
        default=None,
        metavar="BYTES",
        help="split the bag into files of this size (as ros2 bag record -b)",
    )
    ap.add_argument(
        "-d",
        "--max-bag-duration",
        type=float,
        default=None,
        metavar="S",
        help="split the bag into files of this log-time span (as ros2 bag record -d)",
    )
    ns = ap.parse_args(argv)
    for flag, v in (("--max-bag-size", ns.max_bag_size), ("--max-bag-duration", ns.max_bag_duration)):
        if v is not None and not v > 0:
            print(f"imu-record: error: {flag} must be > 0, got {v}", file=sys.stderr)
            return 2
    extra = ["--ros-args"] if not ros_args else []
    if ns.output:
        extra += ["-p", f"output:={ns.output}"]
    if ns.topics:
        extra += ["-p", f"topics:={ns.topics}"]
    if ns.overwrite:
        extra += ["-p", "overwrite:=true"]
    if ns.compression:
        extra += ["-p", f"compression:={ns.compression}"]
    if ns.max_bag_size:
        extra += ["-p", f"split_bytes:={ns.max_bag_size}"]
    if ns.max_bag_duration:
        extra += ["-p", f"split_duration_s:={float(ns.max_bag_duration)}"]
    if ns.output and Path(ns.output).exists() and not ns.overwrite:
        print(f"imu-record: error: {ns.output} exists already (use --overwrite)", file=sys.stderr)
        return 2
    return run_node(RecorderNode, ["imu-record"] + ros_args + extra, prog="imu-record")


def config_yaml(node_name: str = "/**") -> str:
    return RecorderParams.to_yaml(node_name)
