"""Field-log bags: the two inclination channels as rosbag2 MCAP, through the project's bag tools
(:mod:`imu_driver.bagio`).  ``geometry_msgs/msg/Vector3Stamped`` is (de)serialised here with numpy in bulk
(fixed CDR layout per frame id), which is ~50x faster than one rclpy call per message for the 2 x 540 000
messages of a field-log day.  No ROS import.
"""
from __future__ import annotations

import struct
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

__all__ = ["V3S_TYPE", "TOPIC_A", "TOPIC_B", "FRAME_A", "FRAME_B", "encode_vector3_stamped",
           "decode_vector3_stamped", "write_channels", "read_channels"]

V3S_TYPE = "geometry_msgs/msg/Vector3Stamped"
TOPIC_A = "channel_a/inclination"
TOPIC_B = "channel_b/inclination"
FRAME_A = "inclinometer_a"
FRAME_B = "inclinometer_b"
_ENCAP = b"\x00\x01\x00\x00"   # CDR little endian


def _layout(frame_len: int) -> np.dtype:
    """Structured dtype of one serialised Vector3Stamped with a frame id of ``frame_len`` bytes (no NUL)."""
    slen = frame_len + 1
    vec_off = 4 + ((12 + slen + 7) // 8) * 8            # alignment is relative to the end of the encapsulation
    return np.dtype({"names": ["encap", "sec", "nsec", "slen", "frame", "x", "y", "z"],
                     "formats": ["V4", "<i4", "<u4", "<u4", f"S{slen}", "<f8", "<f8", "<f8"],
                     "offsets": [0, 4, 8, 12, 16, vec_off, vec_off + 8, vec_off + 16],
                     "itemsize": vec_off + 24})


def encode_vector3_stamped(t_ns: np.ndarray, vec: np.ndarray, frame_id: str) -> list[bytes]:
    """CDR bytes of one Vector3Stamped per row (stamp from ``t_ns``, ``vec`` (n, 3) or (n, 2) -> z = 0)."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    vec = np.asarray(vec, dtype=float)
    fb = frame_id.encode()
    dt = _layout(len(fb))
    a = np.zeros(len(t_ns), dt)
    a["encap"] = np.void(_ENCAP)
    sec = t_ns // 1_000_000_000
    if len(sec) and (sec.min() < -2 ** 31 or sec.max() >= 2 ** 31):
        raise ValueError("stamp out of the builtin_interfaces/Time range (int32 seconds)")
    a["sec"] = sec
    a["nsec"] = t_ns % 1_000_000_000
    a["slen"] = len(fb) + 1
    a["frame"] = fb
    a["x"] = vec[:, 0]
    a["y"] = vec[:, 1]
    if vec.shape[1] > 2:
        a["z"] = vec[:, 2]
    buf = a.tobytes()
    sz = dt.itemsize
    return [buf[i:i + sz] for i in range(0, len(buf), sz)]


def decode_vector3_stamped(msgs: list[bytes]):
    """``(t_ns (n,), vec (n, 3), frame_id)`` of CDR Vector3Stamped messages."""
    n = len(msgs)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros((0, 3)), ""
    first = msgs[0]
    if len(first) < 16 or first[:2] != b"\x00\x01":
        raise ValueError("not a little-endian CDR Vector3Stamped message")
    (slen,) = struct.unpack_from("<I", first, 12)
    dt = _layout(slen - 1)
    if all(len(m) == dt.itemsize for m in msgs):
        a = np.frombuffer(b"".join(msgs), dtype=dt)
        if np.all(a["slen"] == slen):
            t = a["sec"].astype(np.int64) * 1_000_000_000 + a["nsec"].astype(np.int64)
            return t, np.column_stack([a["x"], a["y"], a["z"]]), first[16:16 + slen - 1].decode()
    t = np.zeros(n, np.int64)
    v = np.zeros((n, 3))
    for i, m in enumerate(msgs):  # frame ids of different lengths: slow path
        if len(m) < 16:
            raise ValueError("truncated Vector3Stamped message")
        sec, nsec, sl = struct.unpack_from("<iII", m, 4)
        off = 4 + ((12 + sl + 7) // 8) * 8
        t[i] = sec * 1_000_000_000 + nsec
        v[i] = struct.unpack_from("<3d", m, off)
    return t, v, first[16:16 + slen - 1].decode()


def write_channels(path, t_a, v_a, t_b, v_b, *, overwrite: bool = False,
                   progress: Callable[[int], None] | None = None, compress: bool = True) -> Path:
    """Write both channels as a rosbag2 MCAP directory ``path`` (log time = header stamp, time order)."""
    from imu_driver.bagio import BagWriter
    ma = encode_vector3_stamped(t_a, v_a, FRAME_A)
    mb = encode_vector3_stamped(t_b, v_b, FRAME_B)
    t = np.concatenate([np.asarray(t_a, np.int64), np.asarray(t_b, np.int64)])
    order = np.argsort(t, kind="stable")
    na = len(ma)
    with BagWriter(path, overwrite=overwrite, flush_period_s=None, compress=compress) as w:
        w.add_topic(TOPIC_A, V3S_TYPE)
        w.add_topic(TOPIC_B, V3S_TYPE)
        write = w.write
        step = 50_000
        for s in range(0, len(order), step):
            for j in order[s:s + step].tolist():
                if j < na:
                    write(TOPIC_A, int(t_a[j]), ma[j])
                else:
                    write(TOPIC_B, int(t_b[j - na]), mb[j - na])
            if progress is not None:
                progress(min(step, len(order) - s))
    return Path(path)


def read_channels(path, topics: Iterable[str] = (TOPIC_A, TOPIC_B)):
    """``((t_a, v_a), (t_b, v_b))`` from a bag (v: (n, 2) roll, pitch [rad]), in file order per topic."""
    from imu_driver.bagio import read_raw
    topics = list(topics)
    raw: dict[str, list[bytes]] = {t.lstrip("/"): [] for t in topics}
    for topic, _t, mtype, data in read_raw(path, topics):
        key = topic.lstrip("/")
        if mtype != V3S_TYPE:
            raise ValueError(f"topic {topic} has type {mtype}, expected {V3S_TYPE}")
        raw[key].append(data)
    out = []
    for t in topics:
        ts, v, _ = decode_vector3_stamped(raw[t.lstrip("/")])
        out.append((ts, v[:, :2]))
    return tuple(out)
