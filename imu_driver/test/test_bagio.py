"""bagio: rosbag2 MCAP writer/reader round trip, determinism, crash tolerance, bad files."""
from pathlib import Path

import numpy as np
import pytest

from imu_driver.bagio import BagError, BagInfo, BagWriter, bag_info, read_arrays, read_messages, read_raw
from imu_driver.common.msg_conv import (cov_diag, make_imu, make_mag, make_quaternion_stamped, make_temperature,
                                        ns_to_stamp)


def _messages(n=300):
    rng = np.random.default_rng(0)
    out = []
    for k in range(n):
        t = 1_000_000_000 + k * 8_403_361
        st = ns_to_stamp(t)
        out.append(("imu/data_raw", t, make_imu(st, "imu_link", rng.normal(size=3), rng.normal(size=3),
                                                gyr_cov=cov_diag(0.01), acc_cov=cov_diag(0.1))))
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
        assert t1 == t2 and s1 == s2 and m1 == m2  # rclpy messages compare field by field
    sel = list(read_messages(tmp_path / "bag" / "bag.mcap", topics=["/imu/mag"]))
    assert len(sel) == sum(1 for m in msgs if m[0] == "imu/mag")
    info = bag_info(tmp_path / "bag")
    assert info.topics["imu/data_raw"] == ("sensor_msgs/msg/Imu", 300) and not info.truncated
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
    imu = [g for g in got if g[0] == "imu/data_raw"]
    first = [m for m in msgs if m[0] == "imu/data_raw"]
    assert [g[2].angular_velocity.x for g in imu] == [m[2].angular_velocity.x for m in first]


def test_deterministic_bytes(tmp_path):
    msgs = _messages(100)
    a = _write(tmp_path / "a" / "bag", msgs, canonical=True)
    b = _write(tmp_path / "b" / "bag", msgs, canonical=True)
    assert (a / "bag.mcap").read_bytes() == (b / "bag.mcap").read_bytes()
    assert (a / "metadata.yaml").read_bytes() == (b / "metadata.yaml").read_bytes()


def test_truncated_file_reads_up_to_last_complete_message(tmp_path):
    msgs = _messages(400)
    _write(tmp_path / "bag", msgs, flush_period_s=None)
    data = (tmp_path / "bag" / "bag.mcap").read_bytes()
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
        # nothing complete was dropped: the next message would not have fitted in the cut
        assert len(got) >= int(len(full) * frac) - 5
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
