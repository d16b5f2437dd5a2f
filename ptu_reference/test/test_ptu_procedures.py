"""Bench procedures through the PTU sources: the LUT calibration sweep (thesis chapter V) through the
emulator on a real pty and the simulated LIS2DW12 inclinometer, re-calibration where verification fails,
the static (III.1/III.2) and dynamic (III.6) tests, and the CLI's one-line errors."""

import os
import subprocess
import sys

import numpy as np
import pytest

from oacp_inclinometer.store import load
from ptu_reference.ptu.emulator import EmulatorServer, PtuModel
from ptu_reference.ptu.procedures import calibrate_lut, dynamic_test, static_test
from ptu_reference.ptu.sources import SerialPtu, SimInclinometer, SimPtu

BIN = os.path.dirname(sys.executable)


@pytest.fixture(scope="module")
def emulator_cli():
    """``ptu-emulator --pty`` as a separate process (unpaced, motion 50x faster than wall time)."""
    proc = subprocess.Popen(
        [os.path.join(BIN, "ptu-emulator"), "--pty", "--baud", "0", "--time-scale", "50", "--quiet"],
        stdout=subprocess.PIPE,
        text=True,
    )
    path = proc.stdout.readline().strip()
    assert path.startswith("/dev/"), path
    yield path
    proc.terminate()
    proc.wait(timeout=10)


def bench(*args, timeout=240):
    return subprocess.run([os.path.join(BIN, "ptu-bench"), *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
def test_lut_thesis_key_through_emulator_cli(emulator_cli, tmp_path):
    out = tmp_path / "cal.oacp"
    r = bench(
        "calibrate-lut",
        "--source",
        "serial",
        "--port",
        emulator_cli,
        "--key",
        "acc",
        "-o",
        str(out),
        "--no-progress",
        "--out",
        str(tmp_path / "tables"),
    )
    assert r.returncode == 0, r.stderr
    cal = load(str(out))  # CRC-checked store
    assert cal.lut.key == "acc" and cal.lut.roll.keys.size == 181 and cal.lut.pitch.keys.size == 181
    s80 = cal.meta["verification"]
    text = (tmp_path / "tables" / "calibrate_lut.md").read_text()
    assert "| roll |" in text and "| pitch |" in text and "max error ±80°" in r.stdout
    import json

    res = json.loads((tmp_path / "tables" / "calibrate_lut.json").read_text())
    # thesis key: within the 0.2° tolerance over ±80° (near ±90° dX/dθ = cos θ -> 0 limits it)
    assert res["summary_80"]["roll"]["max_abs_error_deg"] <= 0.2
    assert res["summary_80"]["pitch"]["max_abs_error_deg"] <= 0.2
    assert res["summary_80"]["roll"]["verified"] >= 68
    assert res["summary_90"]["roll"]["failing"] + res["summary_90"]["pitch"]["failing"] > 0  # beyond ±80°
    assert all(abs(row["ref_deg"]) > 80.0 for row in res["rows"] if row["final"] and not row["ok"])
    assert s80["roll"]["verified"] == res["summary_90"]["roll"]["verified"]
    # the reference is the reported position: table angles are whole PTU positions (build_lut keeps 1e-6°)
    res_deg = 185.1428 / 3600.0
    np.testing.assert_allclose(
        cal.lut.roll.angles_deg / res_deg, np.round(cal.lut.roll.angles_deg / res_deg), atol=1e-3
    )
    assert not np.allclose(cal.lut.roll.angles_deg, np.round(cal.lut.roll.angles_deg))  # not the commanded 1° grid
    r2 = subprocess.run([os.path.join(BIN, "oacp-check-cal"), str(out)], capture_output=True, text=True, timeout=60)
    assert r2.returncode == 0 and "OK" in r2.stdout


@pytest.mark.slow
def test_lut_atan2_key_full_range_through_emulator_equals_sim():
    with EmulatorServer(PtuModel(time_scale=50.0), mode="pty") as srv:
        ptu = SerialPtu(srv.path).open()
        rep = calibrate_lut(ptu, key="atan2", wall_dwell=False)
        ptu.close()
    s = rep.summary(None)
    assert s["roll"]["max_abs_error_deg"] <= 0.2 and s["pitch"]["max_abs_error_deg"] <= 0.2  # over ±90°
    assert s["roll"]["verified"] == s["pitch"]["verified"] == 79
    # the simulated PTU reports the same positions, so the same table comes out (independent motion model)
    sim = calibrate_lut(SimPtu(), key="atan2")
    np.testing.assert_allclose(sim.cal.lut.roll.keys, rep.cal.lut.roll.keys, atol=1e-9)
    np.testing.assert_allclose(sim.cal.lut.pitch.angles_deg, rep.cal.lut.pitch.angles_deg, atol=1e-9)


class Disturbed(SimInclinometer):
    """The bench is knocked during one calibration rest: +0.6° worth of offset on that rest only."""

    def __init__(self, *a, at=30.0, **kw):
        super().__init__(*a, **kw)
        self.at, self.hit = at, False

    def collect(self, pan, tilt, seconds):
        t, acc, temp = super().collect(pan, tilt, seconds)
        if not self.hit and abs(pan - self.at) < 0.03:
            self.hit = True
            acc = acc + np.array([0.0, 0.1, 0.0])  # ~0.6° at 30° on the roll key
        return t, acc, temp


def test_verification_failure_is_recalibrated():
    incs = {"roll": Disturbed("side_roll", 0), "pitch": SimInclinometer("side_pitch", 1)}
    rep = calibrate_lut(SimPtu(), key="atan2", lo=0.0, hi=60.0, step=1.0, inclinometers=incs)
    first = [r for r in rep.rows if r["round"] == 0 and r["table"] == "roll" and not r["ok"]]
    assert first and all(29.0 < r["ref_deg"] < 31.5 for r in first)  # the knocked point fails
    assert any(abs(a - 30.0) < 0.1 for t, a in rep.recalibrated if t == "roll")  # and is measured again
    final = rep.summary(None)
    assert final["roll"]["failing"] == 0 and final["roll"]["max_abs_error_deg"] <= 0.2
    assert rep.cal.meta["verification"]["roll"]["failing"] == 0


def test_static_test_sim_and_emulator(tmp_path):
    r = static_test(SimPtu(), duration_s=60.0)
    rows = {x["filter"]: x for x in r["rows"]}
    for alg in ("madgwick", "mahony"):  # thesis III.1/III.2: raw drifts, NMNI holds
        assert rows[alg]["yaw_drift_deg"] > 5.0 and rows["nmni_" + alg]["yaw_drift_deg"] < 0.1
    assert r["ptu_moved_deg"] == 0.0
    with EmulatorServer(PtuModel(time_scale=20.0), mode="pty") as srv:
        res = bench(
            "static",
            "--source",
            "serial",
            "--port",
            srv.path,
            "--tilt",
            "20",
            "--duration",
            "30",
            "--out",
            str(tmp_path),
            "--no-progress",
        )
    assert res.returncode == 0, res.stderr
    import json

    j = json.loads((tmp_path / "static.json").read_text())
    assert abs(j["pose_deg"]["tilt"] - 20.0) <= 185.1428 / 7200 + 1e-9 and j["ptu_moved_deg"] == 0.0
    rows = {x["filter"]: x for x in j["rows"]}
    assert rows["nmni_madgwick"]["pitch_err_deg"] < 0.3 and "| nmni_mahony |" in res.stdout


@pytest.mark.slow
def test_dynamic_test_through_paced_emulator():
    """9600-baud paced pty: polled positions as the reference, checked against the commanded trajectory."""
    proc = subprocess.Popen(
        [os.path.join(BIN, "ptu-emulator"), "--pty", "--baud", "9600", "--quiet"], stdout=subprocess.PIPE, text=True
    )
    try:
        ptu = SerialPtu(proc.stdout.readline().strip()).open()
        r = dynamic_test(ptu, amplitude_deg=30.0, speed_deg_s=45.0, cycles=1, dwell_s=0.5)
        ptu.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    c = r["reference_check"]
    assert 0.005 < r["poll_interval_s"] < 0.1 and r["polls"] > 50  # ~15 ms per PP+TP at 9600 baud
    # 95 % of the polled feedback within one position + speed x command latency of the commanded
    # trajectory (the rest: scheduling hiccups of a loaded machine)
    assert c["p95_abs_dev_deg"] <= c["expected_bound_deg"] + 1e-9
    assert c["rms_dev_deg"] <= c["expected_bound_deg"]
    rows = {x["filter"]: x for x in r["rows"]}
    assert rows["nmni_madgwick"]["axis_hold_err_deg"] < rows["madgwick"]["axis_hold_err_deg"]
    sim = dynamic_test(SimPtu(), amplitude_deg=90.0, cycles=2)
    srows = {x["filter"]: x for x in sim["rows"]}
    assert srows["nmni_madgwick"]["axis_rmse_deg"] < 1.0 < srows["madgwick"]["axis_rmse_deg"]
    assert sim["reference_check"]["max_abs_dev_deg"] <= sim["reference_check"]["resolution_deg"]


@pytest.mark.slow
def test_cli_errors_are_one_line(tmp_path):
    cases = [
        ("calibrate-lut", "--source", "serial", "-o", str(tmp_path / "x")),  # no --port
        ("calibrate-lut", "--source", "serial", "--port", "/dev/does-not-exist", "-o", str(tmp_path / "x")),
        ("calibrate-lut", "--min", "-170", "-o", str(tmp_path / "x")),  # beyond the limits
        ("calibrate-lut", "--step", "0", "-o", str(tmp_path / "x")),
        ("dynamic", "--amplitude", "170"),
        ("static", "--duration", "nan"),
        ("static", "--pan", "inf"),
        ("calibrate-lut", "--settle", "nan", "-o", str(tmp_path / "x")),
        ("calibrate-lut", "--speed", "nan", "-o", str(tmp_path / "x")),
        ("static", "--sensor", "topic"),  # needs serial
        ("dynamic", "--source", "serial", "--port", "/dev/null", "--timeout", "nan"),
    ]
    for args in cases:
        r = bench(*args, "--no-progress", timeout=60)
        assert r.returncode == 2, (args, r.stdout, r.stderr)
        assert r.stderr.startswith("ptu-bench: error:") and r.stderr.count("\n") == 1, (args, r.stderr)
        assert not (tmp_path / "x").exists()


def test_limit_hit_during_sweep_fails_cleanly(tmp_path):
    with EmulatorServer(PtuModel(time_scale=50.0), mode="pty") as srv:
        srv.model.faults.limit_hit_next_move = "P"
        r = bench(
            "calibrate-lut",
            "--source",
            "serial",
            "--port",
            srv.path,
            "-o",
            str(tmp_path / "c"),
            "--no-progress",
            timeout=60,
        )
    assert r.returncode == 2 and "limit hit on pan" in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "c").exists()
