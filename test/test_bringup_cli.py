"""Workspace: ``suite-bringup`` (what scripts/bench.sh runs) records a bag the replay tool reads back, and its end
reports no stale channel; Ctrl-C ends it cleanly with the bag finalised."""

import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from imu_driver.bags.bagio import bag_info, read_arrays

EXE = Path(sys.executable).parent / "suite-bringup"
REPLAY = Path(sys.executable).parent / "imu-replay"


def _need():
    if not EXE.exists() or not REPLAY.exists():
        pytest.skip("console scripts not installed (scripts/setup.sh)")


@pytest.mark.slow
def test_bringup_duration_records_a_bag_that_replays(tmp_path):
    _need()
    out = tmp_path / "run"
    r = subprocess.run(
        [str(EXE), "--duration", "3", "--rate-factor", "2", "--output", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    assert f"bag written: {out}" in r.stdout
    # the end of a healthy run reports nothing stale: the stopped bench's clock stands still while the recorder
    # takes what is in flight, and the monitor must not call the channels stale then
    seen = next(ln for ln in r.stderr.splitlines() if "diagnostics seen:" in ln)
    assert "STALE" not in seen and "ERROR" not in seen, seen
    assert "no data for" not in r.stderr, r.stderr[-2000:]
    info = bag_info(out)
    assert not info.truncated and (out / "metadata.yaml").exists()
    n = {t.lstrip("/"): c for t, (_, c) in info.topics.items()}
    assert n["imu/data_raw"] >= 2.5 * 119 and n["imu/mag"] >= 2.5 * 80
    assert n["channel_a/imu/data_raw"] >= 2.5 * 50 and n["channel_b/imu/data_raw"] >= 2.5 * 50
    assert n["ptu/orientation"] >= 2.5 * 119
    a = read_arrays(out, ["imu/data_raw"])["imu/data_raw"]
    k = (a["t_ns"] * 119e-9).round()
    assert ((k[1:] - k[:-1]) == 1).all()  # no sample lost between the simulator and the recorder
    rr = subprocess.run([str(REPLAY), str(out), "--offline"], capture_output=True, text=True, timeout=120)
    assert rr.returncode == 0 and "imu/data_raw" in rr.stdout, rr.stderr


@pytest.mark.slow
def test_bringup_ctrl_c_finalises(tmp_path):
    _need()
    out = tmp_path / "run"
    p = subprocess.Popen(
        [str(EXE), "--profile", "static", "--output", str(out), "--only", "lsm9ds1_sim"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines = []  # the status line (one per wall second, not a tty): "t=   2.1s x... | imu 119 Hz"
    reader = threading.Thread(target=lambda: lines.extend(iter(p.stderr.readline, "")), daemon=True)
    reader.start()

    def sim_s():
        got = [float(m.group(1)) for ln in list(lines) for m in [re.match(r"t=\s*([\d.]+)s", ln)] if m]
        return got[-1] if got else 0.0

    deadline = time.monotonic() + 120  # played 2 s of sim time (however loaded the machine is), then Ctrl-C
    while time.monotonic() < deadline and sim_s() < 2.0 and p.poll() is None:
        time.sleep(0.1)
    p.send_signal(signal.SIGINT)
    p.wait(timeout=60)
    reader.join(timeout=10)
    se = "".join(lines)
    assert p.returncode == 0, se[-2000:]
    assert "interrupted" in se and "Traceback" not in se
    info = bag_info(out)
    assert not info.truncated and info.topics["/imu/data_raw"][1] > 100
