"""Calibration store: CRC32 round-trip, refusal of corrupted / truncated / wrong-version files (API and
the `oacp-check-cal` tool: one line, non-zero exit), and `oacp-calibrate` end to end (simulated runs and
a recorded-run .npz)."""

import os
import subprocess
import sys
import zlib

import numpy as np
import pytest

from oacp_inclinometer import store
from oacp_inclinometer.calibration import AxisLut, Lut, TemperatureModel
from oacp_inclinometer.cli import calibrate_main, check_cal_main, simulate_calibration_runs
from oacp_inclinometer.store import Calibration, CalibrationError

BIN = os.path.dirname(sys.executable)


def _cal():
    ang = np.linspace(-90, 90, 19)
    lut = Lut(
        "acc",
        AxisLut(np.sin(np.radians(ang)) * 1.01 + 0.003, ang),
        AxisLut(-np.sin(np.radians(ang)) * 0.99 - 0.002, ang),
    )
    temps = np.arange(-10.0, 71.0, 10.0)
    B = np.column_stack([np.full(8, 1.5e-4), np.linspace(-2e-4, -1e-4, 8), np.full(8, 5e-5)])
    return Calibration(
        lut=lut, temperature=TemperatureModel("table", temps=temps, B=B), source="unit test", meta={"lp_mode": "f_cut"}
    )


def test_round_trip_preserves_content_and_crc(tmp_path):
    cal = _cal()
    p = tmp_path / "a.oacpcal"
    store.save(str(p), cal)
    data = p.read_bytes()
    header, body = data.split(b"\n", 1)
    magic, ver, length, crc = header.decode().split()
    assert (magic, ver, int(length)) == ("OACP-CAL", "1", len(body))
    assert int(crc, 16) == zlib.crc32(body)
    back = store.load(str(p))
    np.testing.assert_array_equal(back.lut.roll.keys, cal.lut.roll.keys)
    np.testing.assert_array_equal(back.lut.pitch.angles_deg, cal.lut.pitch.angles_deg)
    T = np.array([-20.0, -10.0, 3.3, 25.0, 70.0, 80.0])
    np.testing.assert_allclose(back.temperature.bias(T), cal.temperature.bias(T), rtol=0, atol=1e-15)
    assert back.temperature.bias(25.0) == pytest.approx([0, 0, 0])
    # B_n integrates: bias(35) - bias(25) = B(25..30)*5 + B(30..40)*5 on channel X
    assert back.temperature.bias(35.0)[0] == pytest.approx(1.5e-4 * 10)
    assert store.dumps(back) == data  # byte-identical re-serialisation


def _corruptions(data: bytes):
    header, body = data.split(b"\n", 1)
    flipped = bytearray(data)
    flipped[len(header) + 40] ^= 0x01
    yield "flipped bit", bytes(flipped), "bad CRC32"
    yield "truncated", data[: len(data) - 100], "truncated"
    yield "trailing data", data + b"x", "trailing data"
    new_body = body.replace(b'"version": 1', b'"version": 2')
    yield "body version", header + b"\n" + new_body, "bad CRC32"
    v2 = f"OACP-CAL 2 {len(body)} {zlib.crc32(body):08x}".encode()
    yield "header version", v2 + b"\n" + body, "unsupported calibration version"
    b2 = body.replace(b'"version": 1', b'"version": 3')
    yield (
        "consistent but wrong body version",
        f"OACP-CAL 1 {len(b2)} {zlib.crc32(b2):08x}".encode() + b"\n" + b2,
        "unsupported body version",
    )
    yield "not a calibration", b"hello world\n{}", "not an OACP calibration file"
    yield "empty", b"", "not an OACP calibration file"
    bad = b'{"version": 1, "lut": {"key": "acc"}}'
    yield "missing tables", f"OACP-CAL 1 {len(bad)} {zlib.crc32(bad):08x}".encode() + b"\n" + bad, "invalid content"


def test_corrupted_files_are_refused(tmp_path, capsys):
    good = tmp_path / "good.oacpcal"
    store.save(str(good), _cal())
    data = good.read_bytes()
    assert check_cal_main([str(good)]) == 0
    assert "OK" in capsys.readouterr().out
    for i, (what, blob, reason) in enumerate(_corruptions(data)):
        p = tmp_path / f"bad{i}.oacpcal"
        p.write_bytes(blob)
        with pytest.raises(CalibrationError, match=reason):
            store.load(str(p))
        assert check_cal_main([str(p)]) == 1, what
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("oacp-check-cal: error: ") and reason in err, (what, err)
    with pytest.raises(CalibrationError, match="cannot read"):
        store.load(str(tmp_path / "missing.oacpcal"))


@pytest.mark.slow
def test_console_scripts_one_line_errors(tmp_path):
    good = tmp_path / "g.oacpcal"
    store.save(str(good), _cal())
    bad = tmp_path / "b.oacpcal"
    bad.write_bytes(good.read_bytes()[:-10])
    r = subprocess.run(
        [os.path.join(BIN, "oacp-check-cal"), str(good), str(bad)], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 1
    assert r.stdout.startswith(f"{good}: OK")
    assert r.stderr.strip().splitlines() == [
        f"oacp-check-cal: error: {bad}: truncated: body has "
        f"{len(bad.read_bytes().split(chr(10).encode(), 1)[1])} of "
        f"{len(good.read_bytes().split(chr(10).encode(), 1)[1])} bytes"
    ]
    assert "Traceback" not in r.stderr
    r = subprocess.run(
        [os.path.join(BIN, "oacp-calibrate"), "--run", str(tmp_path / "nope.npz"), "-o", str(tmp_path / "x")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1
    assert r.stderr.startswith("oacp-calibrate: error: ") and "Traceback" not in r.stderr


def test_oacp_calibrate_recorded_and_simulated_runs(tmp_path, capsys):
    run, chamber = simulate_calibration_runs(step=10.0, seed=3, chamber_duration=300.0)
    np.savez(tmp_path / "run.npz", **run)
    np.savez(tmp_path / "chamber.npz", **chamber)
    out = tmp_path / "cal.oacpcal"
    assert (
        calibrate_main(
            [
                "--run",
                str(tmp_path / "run.npz"),
                "--chamber",
                str(tmp_path / "chamber.npz"),
                "-o",
                str(out),
                "--key",
                "atan2",
            ]
        )
        == 0
    )
    cal = store.load(str(out))
    assert cal.lut.key == "atan2" and cal.temperature.model == "table"
    np.testing.assert_allclose(cal.lut.roll.angles_deg, np.arange(-90.0, 91.0, 10.0), atol=1e-9)
    assert cal.temperature.temps.tolist() == list(np.arange(-10.0, 71.0, 10.0))
    # the derived B_n recovers the simulator's zero-g temperature coefficient (channel X = sensor y)
    from imu_driver.sim.sensor import LIS2DW12_BENCH_ERRORS as SIM_ERRORS

    tc_y = SIM_ERRORS["acc_offset_tc"][1] / 9.80665
    np.testing.assert_allclose(cal.temperature.B[:, 0], tc_y, atol=2e-5)
    assert check_cal_main([str(out)]) == 0
    out2 = tmp_path / "sim.oacpcal"
    assert (
        calibrate_main(["--simulate", "--step", "15", "--seed", "1", "-o", str(out2), "--temperature-model", "tco"])
        == 0
    )
    cal2 = store.load(str(out2))
    assert cal2.temperature.model == "tco" and cal2.lut.roll.keys.size == 13
    capsys.readouterr()
    assert calibrate_main(["--simulate", "--step", "0", "-o", str(out2)]) == 1
    assert "--step" in capsys.readouterr().err


def test_oacp_calibrate_from_recorded_bags(tmp_path):
    """Simulated runs written as rosbag2/MCAP (as imu-record would) -> oacp-calibrate --bag -> a store that
    equals the one derived from the same data as arrays."""
    from imu_driver.bags.bagio import BagWriter
    from imu_driver.common.msg_conv import make_imu, make_temperature, make_vector3_stamped, ns_to_stamp

    run, chamber = simulate_calibration_runs(step=30.0, seed=5, chamber_duration=120.0)

    def write(path, d, with_ref):
        with BagWriter(str(path)) as w:
            w.add_topic("/imu/data_raw", "sensor_msgs/msg/Imu")
            w.add_topic("/imu/temperature", "sensor_msgs/msg/Temperature")
            if with_ref:
                w.add_topic("/ptu/rpy", "geometry_msgs/msg/Vector3Stamped")
            for i in range(d["t"].size):
                ns = int(round(d["t"][i] * 1e9))
                st = ns_to_stamp(ns)
                if with_ref:
                    w.write(
                        "/ptu/rpy",
                        ns,
                        make_vector3_stamped(st, "ptu", np.radians([d["ref_roll_deg"][i], d["ref_pitch_deg"][i], 0.0])),
                    )
                m = make_imu(st, "imu_link", (0.0, 0.0, 0.0), d["acc"][i])
                m.angular_velocity_covariance = [-1.0] + [0.0] * 8
                w.write("/imu/data_raw", ns, m)
                if i % 10 == 0:
                    w.write("/imu/temperature", ns, make_temperature(st, "imu_link", float(d["temperature"][i])))

    write(tmp_path / "sweep", run, True)
    write(tmp_path / "chamber", chamber, False)
    out = tmp_path / "bag.oacpcal"
    assert (
        calibrate_main(["--bag", str(tmp_path / "sweep"), "--chamber-bag", str(tmp_path / "chamber"), "-o", str(out)])
        == 0
    )
    cal = store.load(str(out))
    assert cal.lut.roll.keys.size == 7 and cal.lut.pitch.keys.size == 7
    np.testing.assert_allclose(cal.lut.roll.angles_deg, np.arange(-90.0, 91.0, 30.0), atol=1e-6)
    from oacp_inclinometer.cli import calibrate
    from oacp_inclinometer.params import InclinometerParams

    ref = calibrate(run, chamber, params=InclinometerParams(lp_mode="f_cut", lp_f_cut=10.0))
    np.testing.assert_allclose(cal.lut.roll.keys, ref.lut.roll.keys, atol=2e-4)  # temperature held vs every sample
    np.testing.assert_allclose(cal.temperature.B, ref.temperature.B, atol=2e-5)
    assert calibrate_main(["--bag", str(tmp_path / "sweep"), "--reference-topic", "nope", "-o", str(out)]) == 1
