"""Shipped config == spec, README table == spec, Vector3Stamped CDR codec == rclpy, the field-log CLI
(generate MCAP -> analyze == on-the-fly, plot, JSON) and its one-line errors."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from redundancy_monitor.bags import FRAME_A, TOPIC_A, decode_vector3_stamped, encode_vector3_stamped, read_channels
from redundancy_monitor.cli import main
from redundancy_monitor.params import MonitorParams

PKG = Path(__file__).resolve().parents[1]


def test_shipped_yaml_equals_spec():
    assert (PKG / "config" / "redundancy_monitor.yaml").read_text() == MonitorParams.to_yaml("/**")


def test_readme_parameter_table_equals_spec():
    assert MonitorParams.markdown_table() in (PKG / "README.md").read_text()


def test_entry_points_declared():
    text = (PKG / "setup.py").read_text()
    for ep in (
        "redundancy-monitor = redundancy_monitor.node:main",
        "redundancy-fieldlog = redundancy_monitor.cli:main",
    ):
        assert ep in text


@pytest.mark.parametrize("frame", ["", "a", "inclinometer_a", "x" * 7, "x" * 8])
def test_cdr_codec_matches_rclpy(frame):
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.serialization import deserialize_message, serialize_message

    rng = np.random.default_rng(len(frame))
    t = rng.integers(0, 2_000_000_000 * 10**9, 20)
    v = rng.normal(size=(20, 3))
    msgs = encode_vector3_stamped(t, v, frame)
    for i in (0, 7, 19):
        m = deserialize_message(msgs[i], Vector3Stamped)
        assert m.header.frame_id == frame
        assert m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec == t[i]
        assert (m.vector.x, m.vector.y, m.vector.z) == tuple(v[i])
        assert len(serialize_message(m)) == len(msgs[i])
    t2, v2, f2 = decode_vector3_stamped(msgs)
    np.testing.assert_array_equal(t2, t)
    np.testing.assert_array_equal(v2, v)
    assert f2 == frame
    # mixed frame ids (slow path) decode too
    m = Vector3Stamped()
    m.header.frame_id = frame + "zz"
    m.vector.x = 2.5
    t3, v3, _ = decode_vector3_stamped(msgs[:2] + [bytes(serialize_message(m))])
    assert v3[2, 0] == 2.5 and t3[2] == 0


def _one_line_error(capsys, argv):
    rc = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("redundancy-fieldlog: error: "), err
    return err[0]


@pytest.mark.slow
def test_cli_generate_then_analyze_equals_on_the_fly(tmp_path, capsys):
    out = tmp_path / "log"
    assert main(["generate", "--out", str(out), "--days", "1,2", "--duration-s", "40", "--no-progress"]) == 0
    capsys.readouterr()
    man = json.loads((out / "fieldlog.json").read_text())
    assert set(man["days"]) == {"1", "2"} and man["seed"] == 2026
    (ta, va), (tb, vb) = read_channels(out / "day1")
    assert abs(len(ta) - 2000) <= 1 and abs(len(tb) - 2000) <= 1 and np.all(np.diff(ta) > 0)
    # the project's bag reader sees the same messages
    from imu_driver.bags.bagio import read_messages

    first = next(iter(read_messages(out / "day1", topics=[TOPIC_A])))
    assert first[0].lstrip("/") == TOPIC_A and first[2].header.frame_id == FRAME_A
    assert first[2].vector.y == va[0, 1]
    assert main(["analyze", str(out), "--no-progress", "--json", str(tmp_path / "bags.json")]) == 0
    text = capsys.readouterr().out
    assert re.search(r"^\s+1\s+\d+\s+\d+", text, re.M) and "time:" in text
    assert (out / "fieldlog_analysis.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (
        main(
            [
                "analyze",
                "--on-the-fly",
                "--days",
                "1,2",
                "--duration-s",
                "40",
                "--no-progress",
                "--plot",
                str(tmp_path / "otf.png"),
                "--json",
                str(tmp_path / "otf.json"),
            ]
        )
        == 0
    )
    a = json.loads((tmp_path / "bags.json").read_text())["days"]
    b = json.loads((tmp_path / "otf.json").read_text())["days"]
    assert a == b
    assert (tmp_path / "otf.png").exists()
    # existing bags are not overwritten silently
    msg = _one_line_error(capsys, ["generate", "--out", str(out), "--days", "1", "--duration-s", "40", "--no-progress"])
    assert "exists" in msg


def test_cli_bad_input_one_line_errors(tmp_path, capsys):
    assert "does not exist" in _one_line_error(capsys, ["analyze", str(tmp_path / "nope"), "--no-progress"])
    (tmp_path / "empty").mkdir()
    assert "no field-log bags" in _one_line_error(capsys, ["analyze", str(tmp_path / "empty"), "--no-progress"])
    bad = tmp_path / "bad" / "day1"
    bad.mkdir(parents=True)
    (bad / "day1.mcap").write_bytes(b"this is not an mcap file at all")
    _one_line_error(capsys, ["analyze", str(tmp_path / "bad"), "--no-progress"])
    _one_line_error(capsys, ["analyze", "--no-progress"])  # neither DIR nor --on-the-fly
    _one_line_error(capsys, ["analyze", str(tmp_path), "--on-the-fly"])  # both
    _one_line_error(capsys, ["analyze", "--on-the-fly", "--days", "0"])
    _one_line_error(capsys, ["analyze", "--on-the-fly", "--duration-s", "-3"])
    _one_line_error(capsys, ["frobnicate"])
    (tmp_path / "f").write_text("x")
    _one_line_error(capsys, ["generate", "--out", str(tmp_path / "f"), "--days", "1", "--duration-s", "5"])
