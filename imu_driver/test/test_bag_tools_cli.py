"""imu-record / imu-replay as real processes: record what a replay publishes, finalise on SIGTERM, compare."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from imu_driver.bags.bagio import BagWriter, bag_info, read_arrays, read_messages
from imu_driver.common.msg_conv import cov_diag, make_imu, make_mag, make_quaternion_stamped, ns_to_stamp

BIN = Path(sys.executable).parent


def _bin(name):
    p = BIN / name
    if not p.exists():
        pytest.skip(f"{name} not installed (run scripts/setup.sh)")
    return str(p)


def _source_bag(path: Path, n=240):
    rng = np.random.default_rng(4)
    with BagWriter(path) as w:
        for k in range(n):
            t = 1_000_000_000 + k * 8_403_361
            st = ns_to_stamp(t)
            w.write(
                "/imu/data_raw",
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
            if k % 3 == 0:
                w.write("/imu/mag", t, make_mag(st, "imu_link", rng.normal(size=3) * 1e-5))
                w.write("/ptu/orientation", t, make_quaternion_stamped(st, "map", [1.0, 0.0, 0.0, 0.0]))
    return path


def _start_recorder(args):
    """Start imu-record and wait (bounded) until it logs that it is recording (signal handlers installed)."""
    import threading

    proc = subprocess.Popen([_bin("imu-record"), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    ready = threading.Event()

    def pump():
        for line in proc.stderr:
            lines.append(line)
            if "recording" in line:
                ready.set()

    th = threading.Thread(target=pump, daemon=True)
    th.start()
    assert ready.wait(60), "".join(lines)
    return proc, lines, th


def _assert_recorded(src, out, topics, tol_s=None):
    """Every message of ``topics`` of ``src`` was recorded into ``out`` with identical content (header stamps
    untouched), and each log time -- the recorder's receive time on the sim clock that the replay publishes --
    is within ``tol_s`` of the source's log time (the replay's /clock follows the messages one tick behind)."""

    def by_topic(bag):
        out = {}
        for t, s, m in read_messages(bag):
            if t.lstrip("/") in topics:
                out.setdefault(t.lstrip("/"), []).append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, s, m))
        return {k: sorted(v, key=lambda x: x[0]) for k, v in out.items()}

    a, b = by_topic(src), by_topic(out)
    assert sorted(a) == sorted(b) == sorted(topics)
    for topic in topics:
        assert [x[2] for x in b[topic]] == [x[2] for x in a[topic]], topic  # every message, identical content
        lag = (np.array([x[1] for x in b[topic]]) - np.array([x[1] for x in a[topic]])) * 1e-9
        if tol_s is not None:
            assert np.all(np.abs(lag) <= tol_s), (topic, lag.min(), lag.max())
    # imu-record's publish time is the middleware's source timestamp (the replay's wall clock, ns since 1970),
    # not the log time (sim time, seconds from the bag's start)
    import time as _time

    for topic, rec in read_arrays(out).items():
        assert np.all(np.abs(rec["pub_t_ns"] - _time.time_ns()) < 3600 * 10**9), topic
        assert np.all(rec["pub_t_ns"] > rec["log_t_ns"] + 10**18), topic


def _one_line_error(proc):
    lines = [l for l in proc.stderr.splitlines() if l.strip()]
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


@pytest.mark.slow
def test_record_replay_round_trip_and_sigterm(tmp_path):
    src = _source_bag(tmp_path / "src")
    out = tmp_path / "rec"
    env = dict(os.environ)
    rec, lines, th = _start_recorder(["-o", str(out), "--topics", "imu/data_raw,imu/mag,ptu/orientation"])
    try:
        rp = subprocess.run(
            [_bin("imu-replay"), str(src), "--rate", "4", "--delay", "1.0", "--wait-for-subscribers", "30"],
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert rp.returncode == 0, rp.stderr
        time.sleep(1.0)
    finally:
        rec.send_signal(signal.SIGTERM)
        rec.wait(timeout=30)
        th.join(5)
    assert rec.returncode == 0, "".join(lines)
    assert (out / "metadata.yaml").exists()  # finalised
    _assert_recorded(src, out, ["imu/data_raw", "imu/mag", "ptu/orientation"])


@pytest.mark.slow
def test_record_log_time_follows_the_replayed_clock(tmp_path):
    """imu-record next to imu-replay (another process): the log times are the receive times on the replayed
    /clock, not one stuck value."""
    src = _source_bag(tmp_path / "src")
    out = tmp_path / "rec"
    rec, lines, th = _start_recorder(["-o", str(out), "--topics", "imu/data_raw,imu/mag,ptu/orientation"])
    try:
        rp = subprocess.run(
            [_bin("imu-replay"), str(src), "--rate", "4", "--delay", "1.0", "--wait-for-subscribers", "30"],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert rp.returncode == 0, rp.stderr
        time.sleep(1.0)
    finally:
        rec.send_signal(signal.SIGTERM)
        rec.wait(timeout=30)
        th.join(5)
    assert rec.returncode == 0, "".join(lines)
    _assert_recorded(src, out, ["imu/data_raw", "imu/mag", "ptu/orientation"])
    # the log times move with the replayed clock (not stuck at one value) and stay within its span; each is the
    # time the recorder's callback ran, so on a loaded machine its executor's backlog shows as extra lag
    rec_a, src_a = read_arrays(out), read_arrays(src)
    for topic in ("imu/data_raw", "imu/mag", "ptu/orientation"):
        log = rec_a[topic]["log_t_ns"]
        order = np.argsort(rec_a[topic]["t_ns"], kind="stable")
        lag = (log[order] - np.sort(src_a[topic]["log_t_ns"])) * 1e-9
        src_log = src_a[topic]["log_t_ns"]
        # a stuck clock gives one or two values (the first and the last /clock); the replay sends one per 5 ms
        assert len(np.unique(log)) >= 10, (topic, len(np.unique(log)), len(log))
        assert src_log.min() - 5e8 <= log.min() and log.max() <= src_log.max() + 5e8, (topic, lag.min(), lag.max())


def test_record_sigint_without_messages_leaves_valid_bag(tmp_path):
    out = tmp_path / "empty"
    rec, lines, th = _start_recorder(["-o", str(out)])
    rec.send_signal(signal.SIGINT)
    rec.wait(timeout=30)
    assert rec.returncode == 0, "".join(lines)
    info = bag_info(out)
    assert info.messages == 0 and not info.truncated and "/imu/data_raw" in info.topics


@pytest.mark.slow
def test_cli_errors_are_one_line(tmp_path):
    r = subprocess.run([_bin("imu-replay"), str(tmp_path / "nope")], capture_output=True, text=True, timeout=60)
    assert "no such file" in _one_line_error(r)
    (tmp_path / "x.mcap").write_bytes(b"\x00" * 100)
    r = subprocess.run(
        [_bin("imu-replay"), str(tmp_path / "x.mcap"), "--offline"], capture_output=True, text=True, timeout=60
    )
    assert "not an MCAP" in _one_line_error(r)
    src = _source_bag(tmp_path / "src", n=20)
    data = (src / "src_0.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[:40])
    r = subprocess.run([_bin("imu-replay"), str(tmp_path / "cut.mcap")], capture_output=True, text=True, timeout=60)
    assert "no complete message" in _one_line_error(r)
    r = subprocess.run([_bin("imu-record"), "-o", str(src)], capture_output=True, text=True, timeout=60)
    assert "exists" in _one_line_error(r)
    r = subprocess.run([_bin("imu-replay"), str(src), "--rate", "-1"], capture_output=True, text=True, timeout=60)
    assert "--rate" in _one_line_error(r)


def test_offline_summary_of_truncated_bag(tmp_path):
    src = _source_bag(tmp_path / "src")
    data = (src / "src_0.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) // 2])
    r = subprocess.run(
        [_bin("imu-replay"), str(tmp_path / "cut.mcap"), "--offline", "--export", str(tmp_path / "a.npz")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    assert "truncated" in r.stdout and "imu/data_raw" in r.stdout
    z = np.load(tmp_path / "a.npz")
    assert 0 < z["imu__data_raw__gyr"].shape[0] < 240


@pytest.mark.slow
def test_record_zstd_and_split_like_ros2_bag(tmp_path):
    """imu-record --compression zstd -d S: zstd chunks, <name>_N.mcap files, one metadata.yaml, every message."""
    import yaml
    from mcap.reader import make_reader

    src = _source_bag(tmp_path / "src")
    out = tmp_path / "rec"
    rec, lines, th = _start_recorder(
        [
            "-o",
            str(out),
            "--topics",
            "imu/data_raw,imu/mag,ptu/orientation",
            "--compression",
            "zstd",
            "--max-bag-duration",
            "0.2",
        ]
    )
    try:
        rp = subprocess.run(
            [_bin("imu-replay"), str(src), "--rate", "4", "--delay", "1.0", "--wait-for-subscribers", "30"],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert rp.returncode == 0, rp.stderr
        time.sleep(1.0)
    finally:
        rec.send_signal(signal.SIGTERM)
        rec.wait(timeout=30)
        th.join(5)
    assert rec.returncode == 0, "".join(lines)
    files = sorted(out.glob("*.mcap"))
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(files) >= 2 and meta["relative_file_paths"] == [f"rec_{i}.mcap" for i in range(len(files))]
    for f in files:
        with open(f, "rb") as fh:
            assert {c.compression for c in make_reader(fh).get_summary().chunk_indexes} == {"zstd"}
    _assert_recorded(src, out, ["imu/data_raw", "imu/mag", "ptu/orientation"])
