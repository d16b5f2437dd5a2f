"""The newcomer's first run: `suite-bringup --foxglove 0` uses the shipped simulated-bench calibration, says so
in the status line, is healthy (no WARN from the inclinometers or the monitor), and serves every topic of the
shipped Foxglove layout to a real WebSocket client while it runs.  Plus: the shipped calibration files are
what the LUT procedure on the simulated bench gives (regenerable), and the shipped layout is generated."""

import asyncio
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ptu_reference.bringup import sim_calibration
from ptu_reference.bringup.live_view import LAYOUT_FILE, layout_text, layout_topics

ROOT = Path(__file__).resolve().parents[1]


def test_shipped_calibration_is_the_bench_lut_and_regenerates():
    from oacp_inclinometer.core import Inclinometer
    from oacp_inclinometer.store import load

    for ch in sim_calibration.CHANNELS:
        shipped = load(str(sim_calibration.cal_path(ch)))
        assert "simulated bench" in shipped.source and ch in shipped.source
        rebuilt = sim_calibration.build(ch)
        for a, b in zip(sim_calibration._tables(rebuilt), sim_calibration._tables(shipped)):
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)
        # the LUT maps held readings of the simulated channel to the reference within 0.1 deg
        run = sim_calibration.bench_run(ch, step_deg=7.0, dwell_s=2.0)  # other angles than the 2-deg table
        params = sim_calibration._inclinometer_params(ch)
        r = Inclinometer(params, shipped).process(run["t"], run["acc"], run["temperature"])
        rest = np.zeros(run["t"].size, bool)
        ref = np.stack([run["ref_roll_deg"], run["ref_pitch_deg"]], 1)
        still = np.r_[False, np.all(np.diff(ref, axis=0) == 0, axis=1)]
        for i in range(25, run["t"].size):  # 0.5 s into every rest
            rest[i] = still[i - 25 : i + 1].all()
        sweep = np.where(np.abs(ref[:, 0]) > 0, 0, 1)  # roll sweep rows use roll, pitch rows pitch
        sel = rest & (np.abs(ref).max(axis=1) <= 80)
        lp = np.degrees(np.asarray(r.angles["lp"], float))  # the LP output, through the LUT
        err = lp[sel, sweep[sel]] - ref[sel, sweep[sel]]
        assert np.sqrt(np.mean(err**2)) < 0.1, np.abs(err).max()


def test_check_mode_and_path_resolution(tmp_path):
    assert sim_calibration.main(["--check"]) == 0
    vals = sim_calibration.resolve_config_paths({"calibration_file": "calibration/channel_a_sim.oacpcal", "x": 1})
    assert Path(vals["calibration_file"]).is_absolute() and Path(vals["calibration_file"]).exists()
    assert (
        sim_calibration.resolve_config_paths({"calibration_file": "/abs/x.oacpcal"})["calibration_file"]
        == "/abs/x.oacpcal"
    )
    assert sim_calibration.describe("calibrated: /a/channel_a_sim.oacpcal (LUT ...)") == "LUT (sim bench)"
    assert sim_calibration.describe("uncalibrated (no calibration_file): tilt formulas") == "UNCALIBRATED"


def test_shipped_layout_is_generated():
    assert LAYOUT_FILE.read_text() == layout_text(), "run: python -m ptu_reference.bringup.live_view"


async def _collect(url, wanted, seconds):
    import websockets

    got, channels = {}, {}
    async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], open_timeout=10) as ws:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                m = await asyncio.wait_for(ws.recv(), 0.5)
            except asyncio.TimeoutError:
                continue
            if isinstance(m, str):
                d = json.loads(m)
                if d["op"] == "advertise":
                    for c in d["channels"]:
                        channels[c["id"]] = c
                    await ws.send(
                        json.dumps(
                            {
                                "op": "subscribe",
                                "subscriptions": [{"id": c["id"], "channelId": c["id"]} for c in d["channels"]],
                            }
                        )
                    )
                continue
            topic = channels[int.from_bytes(m[1:5], "little")]["topic"]
            got[topic] = got.get(topic, 0) + 1
            if all(got.get(t, 0) >= 2 for t in wanted):
                break
    return got, {c["topic"] for c in channels.values()}


@pytest.mark.slow
def test_first_run_is_healthy_and_served_live():
    pytest.importorskip("websockets")
    exe = Path(sys.executable).with_name("suite-bringup")
    if not exe.exists():
        pytest.skip("console script not installed (run scripts/setup.sh)")
    proc = subprocess.Popen(
        [str(exe), "--no-record", "--foxglove", "0", "--rate-factor", "2", "--duration", "13"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env=dict(os.environ, PYTHONUNBUFFERED="1"),
    )
    lines = []
    url = None
    got = advertised = None
    try:
        end = time.monotonic() + 60
        while url is None and time.monotonic() < end:
            line = proc.stderr.readline()
            if not line:
                break
            lines.append(line)
            m = re.search(r"Foxglove live view on (ws://127\.0\.0\.1:\d+)", line)
            if m:
                url = m.group(1)
        assert url, "".join(lines)
        wanted = layout_topics()
        t0 = time.monotonic()
        got, advertised = asyncio.run(_collect(url, wanted, 30.0))
        t1 = time.monotonic()
        out, err = proc.communicate(timeout=90)
        print(f"collect {t1 - t0:.1f} s, rest of the run {time.monotonic() - t1:.1f} s")
        lines += err.splitlines(True)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == 0, "".join(lines[-20:])
    missing = [t for t in wanted if t not in advertised]
    assert not missing, f"layout topics not served: {missing}"
    silent = [t for t in wanted if got.get(t, 0) < 2]
    assert not silent, f"no data on {silent}"
    status = [ln for ln in lines if ln.startswith("t=") and "diag" in ln]
    assert len(status) >= 4
    # a status line printed while the sim clock had not advanced yet ("x0.0/2": the bench not yet running) can
    # still show the inclinometers' true pre-data status ("no input yet"): the health check is on the running job
    status = [ln for ln in status if not re.match(r"t=\s*[\d.]+s x0\.0/", ln)]
    assert all("cal LUT (sim bench)" in ln for ln in status[-3:]), status[-1]
    assert not [ln for ln in status if re.search(r"diag (WARN|ERROR)[^|]*(inclinometer|monitor)", ln)], [
        ln for ln in status if "WARN" in ln or "ERROR" in ln
    ]
