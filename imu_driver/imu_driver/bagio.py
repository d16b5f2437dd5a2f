"""rosbag2 MCAP reading and writing for the suite (rosbags writer, crash-tolerant MCAP reader).

API summary::

    from imu_driver.bagio import BagWriter, read_messages, read_arrays, bag_info, BagError
    with BagWriter("out/run1") as w:                      # a rosbag2 directory: run1/run1.mcap + metadata.yaml
        w.add_topic("imu/data_raw", "sensor_msgs/msg/Imu")  # or the message class
        w.write("imu/data_raw", t_ns, msg)                # an rclpy message (or CDR bytes)
    for topic, t_ns, msg in read_messages("out/run1", topics=["imu/data_raw"]):
        ...                                               # rclpy message objects, in file order
    arrays = read_arrays("bags/static")                   # {topic: {"t": (N,) s, "gyr": ..., "acc": ...}}
    bag_info(path) -> BagInfo(topics={name: (type, count)}, start_ns, end_ns, truncated)

* Paths may be the bag directory, its ``.mcap`` file, or a bare ``.mcap`` file.
* The reader streams the MCAP records itself, so a file cut off by a crash (no summary, no footer, no
  ``metadata.yaml``) is read up to the last complete message (inside an uncompressed chunk too).
  A missing / empty / non-MCAP file raises :class:`BagError` (one-line message).
* The writer chunks are flushed to disk every ``flush_period_s`` of wall time (and on ``flush()``),
  so a crash loses at most that much; ``close()`` writes the summary and ``metadata.yaml``.
* With ``canonical=True`` the output is byte-for-byte deterministic for the same messages (no wall-clock
  time in the file; CDR padding zeroed by re-encoding through the rosbags typestore).
* ``read_arrays`` converts the suite's message types to numpy (see :func:`message_to_arrays`); this is the
  offline replay mode: feed the arrays straight into the pure cores, without DDS.
"""
from __future__ import annotations

import importlib
import io
import os
import struct
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

import numpy as np

__all__ = ["BagWriter", "BagError", "read_messages", "read_raw", "read_arrays", "bag_info", "BagInfo",
           "message_class", "message_to_arrays", "resolve_mcap", "SUITE_TYPES"]

MAGIC = b"\x89MCAP0\r\n"

SUITE_TYPES = {
    "imu/data_raw": "sensor_msgs/msg/Imu",
    "imu/data": "sensor_msgs/msg/Imu",
    "imu/mag": "sensor_msgs/msg/MagneticField",
    "imu/temperature": "sensor_msgs/msg/Temperature",
    "ptu/orientation": "geometry_msgs/msg/QuaternionStamped",
    "ptu/rpy": "geometry_msgs/msg/Vector3Stamped",
    "ptu/truth": "sensor_msgs/msg/Imu",
    "bench/temperature": "sensor_msgs/msg/Temperature",
    "/clock": "rosgraph_msgs/msg/Clock",
    "imu/rpy": "geometry_msgs/msg/Vector3Stamped",
    "inclination": "geometry_msgs/msg/Vector3Stamped",
    "inclination/voted": "geometry_msgs/msg/Vector3Stamped",
}


class BagError(ValueError):
    """A bag could not be opened or written; the message is a single line."""


_TYPESTORE = None


def _typestore():
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_typestore
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def message_class(msgtype: str):
    """The rclpy message class of ``pkg/msg/Name`` (or ``pkg/Name``)."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3:
        raise BagError(f"bad message type name {msgtype!r}")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.{parts[1]}"), parts[2])
    except (ImportError, AttributeError):
        raise BagError(f"message type {msgtype!r} is not available") from None


def _type_name(msgtype) -> str:
    if isinstance(msgtype, str):
        p = msgtype.split("/")
        return f"{p[0]}/msg/{p[1]}" if len(p) == 2 else msgtype
    mod = msgtype.__module__.split(".")  # e.g. sensor_msgs.msg._imu
    return f"{mod[0]}/{mod[1]}/{msgtype.__name__}"


# ---- writer ---------------------------------------------------------------------------------------------
class BagWriter:
    """rosbag2 (storage ``mcap``) writer over :class:`rosbags.rosbag2.Writer`.

    ``path`` is the bag directory to create (must not exist; ``overwrite=True`` removes an old one).
    """

    def __init__(self, path: str | os.PathLike, *, overwrite: bool = False, flush_period_s: float | None = 0.5,
                 compress: bool = False, canonical: bool = False):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
        self.path = Path(path)
        if self.path.exists():
            if not overwrite:
                raise BagError(f"{self.path} exists already")
            import shutil
            shutil.rmtree(self.path) if self.path.is_dir() else self.path.unlink()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._w = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:
            self._w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._w.open()
        self._conns: dict[str, Any] = {}
        self._types: dict[str, str] = {}
        self.counts: dict[str, int] = {}
        self.flush_period_s = flush_period_s
        self._last_flush = time.monotonic()
        self.closed = False
        self._ser = None
        # rclpy's CDR leaves alignment padding bytes uninitialised; canonical=True re-encodes every message
        # through the rosbags typestore (zero padding) so equal messages give equal bytes (bit-for-bit bags)
        self.canonical = canonical

    @property
    def mcap_path(self) -> Path:
        return self.path / f"{self.path.name}.mcap"

    def add_topic(self, name: str, msgtype, qos: Iterable | None = None) -> None:
        """Register a topic (idempotent for the same type)."""
        tname = _type_name(msgtype)
        if name in self._conns:
            if self._types[name] != tname:
                raise BagError(f"topic {name} already added with type {self._types[name]}")
            return
        self._conns[name] = self._w.add_connection(name, tname, typestore=_typestore(),
                                                   offered_qos_profiles=list(qos or ()))
        self._types[name] = tname
        self.counts[name] = 0

    def write(self, topic: str, t_ns: int, msg) -> None:
        """Append one message (rclpy message object or already-serialised CDR bytes)."""
        if topic not in self._conns:
            if isinstance(msg, (bytes, bytearray, memoryview)):
                raise BagError(f"topic {topic} was not added")
            self.add_topic(topic, type(msg))
        if isinstance(msg, (bytes, bytearray, memoryview)):
            data = bytes(msg)
        else:
            if self._ser is None:
                from rclpy.serialization import serialize_message
                self._ser = serialize_message
            data = self._ser(msg)
            if self.canonical:
                ts = _typestore()
                mt = self._types[topic]
                data = bytes(ts.serialize_cdr(ts.deserialize_cdr(data, mt), mt))
        self._w.write(self._conns[topic], int(t_ns), data)
        self.counts[topic] += 1
        if self.flush_period_s is not None and time.monotonic() - self._last_flush > self.flush_period_s:
            self.flush()

    def flush(self) -> None:
        """Write the pending chunk to disk (readable after a crash)."""
        st = self._w.storage
        if st is not None and st.chunk.bio.tell():
            st.close_chunk()
            st.bio.flush()
            with _suppress():
                os.fsync(st.bio.fileno())
        self._last_flush = time.monotonic()

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._w.close()

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _suppress:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return True


# ---- reader ---------------------------------------------------------------------------------------------
def resolve_mcap(path: str | os.PathLike) -> Path:
    """The ``.mcap`` file of a bag directory or file path; raises BagError when there is none."""
    p = Path(path)
    if p.is_dir():
        files = sorted(p.glob("*.mcap"))
        if not files:
            raise BagError(f"{p}: no .mcap file in the bag directory")
        if len(files) > 1:
            raise BagError(f"{p}: several .mcap files; give one of them")
        p = files[0]
    if not p.exists():
        raise BagError(f"{p}: no such file or directory")
    if not p.is_file():
        raise BagError(f"{p}: not a file")
    with p.open("rb") as f:
        head = f.read(8)
    if len(head) < 8 or head != MAGIC:
        raise BagError(f"{p}: not an MCAP bag file" + (" (empty)" if not head else ""))
    return p


@dataclass
class BagInfo:
    path: Path
    topics: dict[str, tuple[str, int]] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    truncated: bool = False
    messages: int = 0

    @property
    def duration(self) -> float:
        return 0.0 if self.start_ns is None else (self.end_ns - self.start_ns) * 1e-9


class _Stream:
    """Minimal MCAP record parser that stops cleanly at a truncated record."""

    def __init__(self, data: memoryview):
        self.d = data
        self.truncated = False

    def records(self, start: int, end: int, nested: bool = False):
        d = self.d
        pos = start
        while pos + 9 <= end:
            op = d[pos]
            (length,) = struct.unpack_from("<Q", d, pos + 1)
            body = pos + 9
            if body + length > end:
                # a record cut off: inside an uncompressed chunk we can still read its complete messages
                if op == 0x06 and not nested:
                    yield from self._chunk(body, end, partial=True)
                self.truncated = True
                return
            yield op, body, body + length
            pos = body + length
        if pos != end and not nested:
            self.truncated = True

    def _chunk(self, s: int, e: int, partial: bool = False):
        d = self.d
        try:
            hdr = 8 + 8 + 8 + 4
            (clen,) = struct.unpack_from("<I", d, s + hdr)
            comp = bytes(d[s + hdr + 4: s + hdr + 4 + clen]).decode()
            p = s + hdr + 4 + clen
            (rlen,) = struct.unpack_from("<Q", d, p)
            p += 8
        except (struct.error, UnicodeDecodeError):
            self.truncated = True
            return
        if comp == "":
            yield from self.records(p, min(p + rlen, e), nested=True)
            if p + rlen > e:
                self.truncated = True
            return
        if partial:
            self.truncated = True
            return
        raw = bytes(d[p: p + rlen])
        if comp == "zstd":
            import zstandard
            data = zstandard.ZstdDecompressor().decompress(raw, max_output_size=2 ** 31)
        elif comp == "lz4":
            import lz4.frame
            data = lz4.frame.decompress(raw)
        else:
            raise BagError(f"unsupported MCAP chunk compression {comp!r}")
        sub = _Stream(memoryview(data))
        for op, a, b in sub.records(0, len(data), nested=True):
            yield op, (sub.d, a), b


def _string(d, p):
    (n,) = struct.unpack_from("<I", d, p)
    return bytes(d[p + 4: p + 4 + n]).decode(), p + 4 + n


def read_raw(path, topics: Iterable[str] | None = None, info: BagInfo | None = None
             ) -> Iterator[tuple[str, int, str, bytes]]:
    """Yield ``(topic, log_time_ns, msgtype, cdr_bytes)`` in file order, tolerant of truncation."""
    p = resolve_mcap(path)
    want = None if topics is None else {_norm(t) for t in topics}
    data = memoryview(p.read_bytes())
    st = _Stream(data)
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    if info is not None:
        info.path = p

    def handle(op, d, a, b):
        if op == 0x03:  # schema
            (sid,) = struct.unpack_from("<H", d, a)
            name, _ = _string(d, a + 2)
            schemas[sid] = name
        elif op == 0x04:  # channel
            cid, sid = struct.unpack_from("<HH", d, a)
            topic, q = _string(d, a + 4)
            channels[cid] = (topic, schemas.get(sid, ""))
            if info is not None and topic not in info.topics:
                info.topics[topic] = (schemas.get(sid, ""), 0)
        elif op == 0x05:  # message
            cid, _seq, log_time = struct.unpack_from("<HIQ", d, a)
            if cid not in channels:
                return None
            topic, mtype = channels[cid]
            if info is not None:
                tt, c = info.topics.get(topic, (mtype, 0))
                info.topics[topic] = (tt, c + 1)
                info.messages += 1
                info.start_ns = log_time if info.start_ns is None else min(info.start_ns, log_time)
                info.end_ns = log_time if info.end_ns is None else max(info.end_ns, log_time)
            if want is not None and _norm(topic) not in want:
                return None
            return topic, log_time, mtype, bytes(d[a + 22: b])
        return None

    for op, a, b in st.records(8, len(data)):
        if op == 0x06:
            for iop, ia, ib in st._chunk(a, b):
                if isinstance(ia, tuple):
                    d2, ia = ia
                else:
                    d2 = data
                r = handle(iop, d2, ia, ib)
                if r is not None:
                    yield r
        elif op == 0x02:  # footer: end of data
            break
        else:
            r = handle(op, data, a, b)
            if r is not None:
                yield r
    if info is not None:
        info.truncated = st.truncated


def _norm(topic: str) -> str:
    return topic.lstrip("/")


def read_messages(path, topics: Iterable[str] | None = None, *, info: BagInfo | None = None
                  ) -> Iterator[tuple[str, int, Any]]:
    """Yield ``(topic, log_time_ns, rclpy_message)``; topics are matched with or without a leading '/'."""
    from rclpy.serialization import deserialize_message
    classes: dict[str, Any] = {}
    for topic, t_ns, mtype, data in read_raw(path, topics, info):
        cls = classes.get(mtype)
        if cls is None:
            cls = classes[mtype] = message_class(mtype)
        yield topic, t_ns, deserialize_message(data, cls)


def bag_info(path) -> BagInfo:
    info = BagInfo(Path(path))
    for _ in read_raw(path, topics=(), info=info):
        pass
    return info


# ---- numpy conversion (offline replay) ------------------------------------------------------------------
def _stamp(h) -> int:
    return int(h.stamp.sec) * 1_000_000_000 + int(h.stamp.nanosec)


def message_to_arrays(msg) -> dict[str, Any] | None:
    """Fields of one suite message as numbers: keys per type (``t_ns`` header stamp always)."""
    name = type(msg).__name__
    if name == "Imu":
        o = msg.orientation
        return {"t_ns": _stamp(msg.header),
                "gyr": (msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z),
                "acc": (msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z),
                "q": (o.w, o.x, o.y, o.z), "frame_id": msg.header.frame_id}
    if name == "MagneticField":
        m = msg.magnetic_field
        return {"t_ns": _stamp(msg.header), "mag": (m.x, m.y, m.z), "frame_id": msg.header.frame_id}
    if name == "Temperature":
        return {"t_ns": _stamp(msg.header), "temperature": msg.temperature, "frame_id": msg.header.frame_id}
    if name == "QuaternionStamped":
        o = msg.quaternion
        return {"t_ns": _stamp(msg.header), "q": (o.w, o.x, o.y, o.z), "frame_id": msg.header.frame_id}
    if name == "Vector3Stamped":
        v = msg.vector
        return {"t_ns": _stamp(msg.header), "vec": (v.x, v.y, v.z), "frame_id": msg.header.frame_id}
    if name == "Clock":
        return {"t_ns": int(msg.clock.sec) * 1_000_000_000 + int(msg.clock.nanosec)}
    if hasattr(msg, "header"):
        return {"t_ns": _stamp(msg.header)}
    return None


def read_arrays(path, topics: Iterable[str] | None = None) -> dict[str, dict[str, np.ndarray]]:
    """Every (selected) topic as numpy arrays: ``t`` (s, header stamps), ``t_ns``, ``log_t_ns`` and the
    per-type fields of :func:`message_to_arrays` stacked (e.g. ``gyr`` (N,3), ``q`` (N,4) wxyz).
    Topic keys are given without a leading '/' except ``/clock``."""
    acc: dict[str, dict[str, list]] = {}
    for topic, t_ns, msg in read_messages(path, topics):
        d = message_to_arrays(msg)
        if d is None:
            continue
        key = topic if topic.startswith("/clock") else _norm(topic)
        slot = acc.setdefault(key, {"log_t_ns": []})
        slot["log_t_ns"].append(t_ns)
        for k, v in d.items():
            if k == "frame_id":
                slot.setdefault("frame_id", v)
                continue
            slot.setdefault(k, []).append(v)
    out: dict[str, dict[str, np.ndarray]] = {}
    for topic, slot in acc.items():
        o = {}
        for k, v in slot.items():
            o[k] = v if k == "frame_id" else np.asarray(v, dtype=np.int64 if k.endswith("t_ns") else float)
        o["t"] = o["t_ns"] * 1e-9
        out[topic] = o
    return out
