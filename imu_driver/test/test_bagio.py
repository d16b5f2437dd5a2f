"""bagio: rosbag2 MCAP writer/reader round trip, determinism, crash tolerance, bad files."""

import zlib
from pathlib import Path

import numpy as np
import pytest

from imu_driver.bags.bagio import BagError, BagInfo, BagWriter, bag_info, read_arrays, read_messages, read_raw
from imu_driver.common.msg_conv import (
    cov_diag,
    make_imu,
    make_mag,
    make_quaternion_stamped,
    make_temperature,
    ns_to_stamp,
)


def _messages(n=300):
    rng = np.random.default_rng(0)
    out = []
    for k in range(n):
        t = 1_000_000_000 + k * 8_403_361
        st = ns_to_stamp(t)
        out.append(
            (
                "imu/data_raw",
                t,
                make_imu(
                    st,
                    "imu_link",
                    rng.normal(size=3),
                    rng.normal(size=3),
                    gyr_cov=cov_diag(0.01),
                    acc_cov=cov_diag(0.1),
                ),
            )
        )
        if k % 2 == 0:
            out.append(("imu/mag", t, make_mag(st, "imu_link", rng.normal(size=3) * 1e-5)))
        if k % 10 == 0:
            out.append(("imu/temperature", t, make_temperature(st, "imu_link", 25.0 + k * 0.01)))
            out.append(("ptu/orientation", t, make_quaternion_stamped(st, "map", [1.0, 0.0, 0.0, 0.0])))
    return out


def _write(path, msgs, **kw):
    with BagWriter(path, **kw) as w:
        for topic, t, m in msgs:
            w.write(topic, t, m)
    return path


def test_round_trip_identical(tmp_path):
    msgs = _messages()
    _write(tmp_path / "bag", msgs)
    assert (tmp_path / "bag" / "metadata.yaml").exists()
    back = list(read_messages(tmp_path / "bag"))
    assert len(back) == len(msgs)
    for (t1, s1, m1), (t2, s2, m2) in zip(msgs, back):
        assert "/" + t1.lstrip("/") == t2 and s1 == s2 and m1 == m2  # stored fully qualified; field by field
    sel = list(read_messages(tmp_path / "bag" / "bag_0.mcap", topics=["/imu/mag"]))
    assert len(sel) == sum(1 for m in msgs if m[0] == "imu/mag")
    info = bag_info(tmp_path / "bag")
    assert info.topics["/imu/data_raw"] == ("sensor_msgs/msg/Imu", 300) and not info.truncated
    arr = read_arrays(tmp_path / "bag")
    assert arr["imu/data_raw"]["gyr"].shape == (300, 3)
    np.testing.assert_array_equal(arr["imu/data_raw"]["t_ns"], [m[1] for m in msgs if m[0] == "imu/data_raw"])
    assert arr["imu/temperature"]["temperature"][3] == pytest.approx(25.3)


def test_opens_in_rosbags_reader(tmp_path):
    from rosbags.highlevel import AnyReader

    msgs = _messages(50)
    _write(tmp_path / "bag", msgs)
    with AnyReader([tmp_path / "bag"]) as r:
        got = [(c.topic, t, r.deserialize(raw, c.msgtype)) for c, t, raw in r.messages()]
    assert len(got) == len(msgs)
    imu = [g for g in got if g[0] == "/imu/data_raw"]  # written fully qualified, as rosbag2 does
    first = [m for m in msgs if m[0] == "imu/data_raw"]
    assert [g[2].angular_velocity.x for g in imu] == [m[2].angular_velocity.x for m in first]


def test_deterministic_bytes(tmp_path):
    """Same messages, same machine, canonical CDR, no wall-clock flushing (chunk boundaries would otherwise
    depend on timing under load): the two files are the same bytes."""
    msgs = _messages(100)
    a = _write(tmp_path / "a" / "bag", msgs, canonical=True, flush_period_s=None)
    b = _write(tmp_path / "b" / "bag", msgs, canonical=True, flush_period_s=None)
    assert (a / "bag_0.mcap").read_bytes() == (b / "bag_0.mcap").read_bytes()
    assert (a / "metadata.yaml").read_bytes() == (b / "metadata.yaml").read_bytes()


def test_truncated_file_reads_up_to_last_complete_message(tmp_path):
    msgs = _messages(400)
    _write(tmp_path / "bag", msgs, flush_period_s=None)
    data = (tmp_path / "bag" / "bag_0.mcap").read_bytes()
    full = list(read_raw(tmp_path / "bag"))
    prev = -1
    for frac in (0.1, 0.37, 0.5, 0.8):
        cut = tmp_path / f"cut{frac}.mcap"
        cut.write_bytes(data[: int(len(data) * frac)])
        info = BagInfo(cut)
        got = list(read_raw(cut, info=info))
        assert info.truncated
        assert 0 < len(got) < len(full) and len(got) > prev
        assert got == full[: len(got)]  # a prefix, every message complete
        # nothing complete was dropped: the next message would not have fitted in the cut (the schema and
        # channel records with their QoS profiles, ~3 kB, come before the first message)
        assert len(got) >= int(len(full) * frac) - 10
        prev = len(got)


def test_writer_flushes_so_a_crash_leaves_a_readable_file(tmp_path):
    msgs = _messages(200)
    w = BagWriter(tmp_path / "bag", flush_period_s=0.0)  # flush after every message
    for topic, t, m in msgs:
        w.write(topic, t, m)
    # simulate a crash: no close(); the file on disk is what survives
    got = list(read_messages(tmp_path / "bag"))
    assert len(got) == len(msgs) and got[-1][2] == msgs[-1][2]
    assert not (tmp_path / "bag" / "metadata.yaml").exists()
    w.close()


def test_bad_files(tmp_path):
    with pytest.raises(BagError, match="no such file"):
        list(read_raw(tmp_path / "missing.mcap"))
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(BagError, match="not an MCAP"):
        list(read_raw(tmp_path / "empty.mcap"))
    (tmp_path / "text.mcap").write_text("hello world, not a bag")
    with pytest.raises(BagError, match="not an MCAP"):
        bag_info(tmp_path / "text.mcap")
    (tmp_path / "dir").mkdir()
    with pytest.raises(BagError, match="no .mcap"):
        bag_info(tmp_path / "dir")
    _write(tmp_path / "bag", _messages(3))
    with pytest.raises(BagError, match="exists"):
        BagWriter(tmp_path / "bag")


# ---- bulk fixed-layout CDR codec == rclpy -------------------------------------------------------------
from imu_driver.bags.bagio import FIXED_LAYOUTS, decode_fixed, encode_fixed  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
FIXED_TYPES = [t for t in FIXED_LAYOUTS if t != "rosgraph_msgs/msg/Clock"]


def _flat(v):
    """A message field as a flat list in .msg order (nested structs flattened, like FIXED_LAYOUTS)."""
    if hasattr(v, "get_fields_and_field_types"):
        return [x for f in v.get_fields_and_field_types() for x in _flat(getattr(v, f))]
    if hasattr(v, "__len__") and not isinstance(v, (str, bytes)):
        return [float(x) for x in v]
    return [v]


def _assert_decoded_equals(mtype, raws, msgs):
    d = decode_fixed(mtype, raws)
    assert d["ok"].all()
    for i, m in enumerate(msgs):
        for name, _base, count in FIXED_LAYOUTS[mtype]:
            if name == "header":
                assert d["t_ns"][i] == m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                assert (d["sec"][i], d["nanosec"][i]) == (m.header.stamp.sec, m.header.stamp.nanosec)
                assert d["frame_id"][i].decode() == m.header.frame_id
                continue
            want = _flat(getattr(m, name))
            got = d[name][i].tolist() if count > 1 else [d[name][i].item()]
            assert len(want) == count and got == want, (mtype, name, i)


@pytest.mark.slow
@pytest.mark.parametrize("bag", ["static", "dynamic", "vibration"])
def test_fast_decode_equals_rclpy_on_shipped_bags(bag):
    from rclpy.serialization import deserialize_message

    from imu_driver.bags.bagio import message_class

    path = ROOT / "bags" / bag
    if not path.exists():
        pytest.skip("shipped bags not present")
    per: dict = {}
    for topic, _t, mtype, data in read_raw(path):
        per.setdefault((topic, mtype), []).append(data)
    assert {m for _, m in per} <= set(FIXED_TYPES)
    for (_topic, mtype), raws in per.items():
        cls = message_class(mtype)
        _assert_decoded_equals(mtype, raws, [deserialize_message(r, cls) for r in raws])
    # read_arrays: the bulk path gives exactly the generic (rclpy per message) result
    fast, slow = read_arrays(path), read_arrays(path, fast=False)
    assert list(fast) == list(slow)
    for topic in fast:
        assert list(fast[topic]) == list(slow[topic])
        for k, v in fast[topic].items():
            if k == "frame_id":
                assert v == slow[topic][k]
            else:
                assert v.dtype == slow[topic][k].dtype
                np.testing.assert_array_equal(v, slow[topic][k])


def _random_message(mtype, rng, frame):
    from imu_driver.bags.bagio import message_class

    m = message_class(mtype)()
    m.header.stamp.sec = int(rng.integers(-(2**31), 2**31))
    m.header.stamp.nanosec = int(rng.integers(0, 1_000_000_000))
    m.header.frame_id = frame

    def fill(obj):
        for f, typ in obj.get_fields_and_field_types().items():
            if f == "header":
                continue
            v = getattr(obj, f)
            if hasattr(v, "get_fields_and_field_types"):
                fill(v)
            elif typ.startswith("double["):
                setattr(obj, f, rng.normal(size=len(v)) * 10.0 ** rng.integers(-8, 8))
            else:
                setattr(obj, f, float(rng.normal() * 10.0 ** rng.integers(-8, 8)))

    fill(m)
    return m


@pytest.mark.parametrize("mtype", FIXED_TYPES)
def test_fast_decode_equals_rclpy_random_frame_ids(mtype):
    from rclpy.serialization import deserialize_message, serialize_message

    from imu_driver.bags.bagio import _typestore, message_class

    rng = np.random.default_rng(zlib.crc32(mtype.encode()))
    frames = ["", "a", "ab", "abc", "imu_link", "x" * 7, "x" * 8, "x" * 9, "ümlaut_frame", "f" * 40]
    msgs = [_random_message(mtype, rng, frames[int(rng.integers(len(frames)))]) for _ in range(300)]
    raws = [bytes(serialize_message(m)) for m in msgs]
    assert len({len(r) for r in raws}) > 1  # several frame-id lengths in one batch
    _assert_decoded_equals(mtype, raws, msgs)
    # one group only (the single np.frombuffer path)
    same = [r for r, m in zip(raws, msgs) if m.header.frame_id == msgs[0].header.frame_id]
    _assert_decoded_equals(mtype, same, [m for m in msgs if m.header.frame_id == msgs[0].header.frame_id])
    # big-endian CDR (rosbags can write it) decodes to the same values
    ts = _typestore()
    be = [bytes(ts.serialize_cdr(ts.deserialize_cdr(r, mtype), mtype, little_endian=False)) for r in raws[:50]]
    assert be[0][1] == 0
    _assert_decoded_equals(mtype, be, msgs[:50])
    # the encoder: rclpy reads it back, and it is byte-identical to the canonical (zero-padding) CDR
    cls = message_class(mtype)
    d = decode_fixed(mtype, raws)
    fields = {n: d[n] for n, _b, _c in FIXED_LAYOUTS[mtype] if n != "header"}
    enc = encode_fixed(mtype, fields, t_ns=d["t_ns"], frame_id="imu_link")
    for i in (0, 1, 299):
        back = deserialize_message(enc[i], cls)
        msgs[i].header.frame_id = "imu_link"
        assert back == msgs[i]
        assert enc[i] == bytes(ts.serialize_cdr(ts.deserialize_cdr(enc[i], mtype), mtype))


def test_odd_messages_fall_back_to_rclpy(tmp_path):
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    rng = np.random.default_rng(7)
    imus = [_random_message("sensor_msgs/msg/Imu", rng, "imu_link") for _ in range(40)]
    for k, m in enumerate(imus):
        m.header.stamp = ns_to_stamp(1_000_000_000 + k * 1_000_000)
    raws = [bytes(serialize_message(m)) for m in imus]
    raws[3] = raws[3] + b"\x07" * 8  # 8 trailing bytes: not the fixed layout (rclpy ignores them)
    raws[4] = raws[4] + b"\x00" * 4  # up to 7 bytes of trailing padding are accepted
    d = decode_fixed("sensor_msgs/msg/Imu", raws)
    assert d["ok"].tolist() == [i != 3 for i in range(40)]
    with pytest.raises(ValueError, match="message 3 "):
        decode_fixed("sensor_msgs/msg/Imu", raws, strict=True)
    assert not decode_fixed("sensor_msgs/msg/Imu", [raws[0][:20], b"\x00\x03" + raws[0][2:]])["ok"].any()
    assert decode_fixed("std_msgs/msg/String", raws) is None
    with BagWriter(tmp_path / "odd") as w:
        w.add_topic("imu/data_raw", "sensor_msgs/msg/Imu")
        for k, r in enumerate(raws):
            w.write("imu/data_raw", 1_000_000_000 + k * 1_000_000, r)
            w.write("/clock", 1_000_000_000 + k * 1_000_000, Clock(clock=ns_to_stamp(1_000_000_000 + k)))
    fast, slow = read_arrays(tmp_path / "odd"), read_arrays(tmp_path / "odd", fast=False)
    for topic in ("imu/data_raw", "/clock"):
        assert list(fast[topic]) == list(slow[topic])
        for k, v in fast[topic].items():
            np.testing.assert_array_equal(v, slow[topic][k])
    np.testing.assert_array_equal(fast["/clock"]["t_ns"], 1_000_000_000 + np.arange(40))
    assert fast["imu/data_raw"]["gyr"][3].tolist() == _flat(imus[3].angular_velocity)


@pytest.mark.slow
def test_indexed_bulk_reader_equals_record_scan(tmp_path):
    """The bulk path (MessageIndex offsets verified against the chunk, numpy gather) sees exactly what mcap's
    record readers see record by record, and a crash-truncated file (no summary, no index for the last chunk)
    gives the same arrays on both paths."""
    from imu_driver.bags.bagio import _collect

    msgs = _messages(400)
    paths = [
        _write(tmp_path / "plain", msgs, flush_period_s=0.0),  # one chunk per message
        _write(tmp_path / "zstd", msgs, compress=True),
        _write(tmp_path / "one", msgs, flush_period_s=None),
    ]
    paths += [ROOT / "bags" / b for b in ("static", "vibration") if (ROOT / "bags" / b).exists()]
    for path in paths:
        for topics in (None, ["imu/mag", "/ptu/orientation"]):
            a, b = _collect(path, topics, bulk=True), _collect(path, topics, bulk=False)
            assert list(a) == list(b) and a
            for k in a:
                assert a[k][0] == b[k][0]
                np.testing.assert_array_equal(a[k][1], b[k][1])  # log times
                np.testing.assert_array_equal(a[k][2], b[k][2])  # publish times
                assert list(a[k][3]) == list(b[k][3])
    data = (tmp_path / "one" / "one_0.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) // 2])
    fast, slow = read_arrays(tmp_path / "cut.mcap"), read_arrays(tmp_path / "cut.mcap", fast=False)
    assert 0 < len(fast["imu/data_raw"]["t"]) < 400
    for topic in slow:
        for k, v in slow[topic].items():
            np.testing.assert_array_equal(fast[topic][k], v)
