"""ptu-bench CLI plumbing on synthetic files: bad input gives one line + non-zero exit; tune grid parsing;
JSON shape; the tuned YAML is accepted by the fusion parameter specs."""

import json
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest
import yaml

from ptu_reference.evaluation.cli import main
from ptu_reference.evaluation.tune import TuneError, parse_grid

BIN = os.path.join(os.path.dirname(sys.executable), "ptu-bench")


def _cli(*args):
    cmd = [BIN] if os.path.exists(BIN) else [sys.executable, "-m", "ptu_reference.evaluation.cli"]
    return subprocess.run(cmd + list(args), capture_output=True, text=True, timeout=120)


def _one_line_error(r):
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("ptu-bench: error: ")
    assert "Traceback" not in r.stderr
    return lines[0]


def _write_synthetic(path, seconds=30.0, rate=100.0, seed=0):
    """A tiny BROAD-shaped trial: rest, a slow rotation about z, rest (reference = true orientation)."""
    from imu_driver.common.quaternion import quat_conj, quat_from_axis_angle, quat_rotate

    n = int(seconds * rate)
    t = np.arange(n) / rate
    wz = np.where((t > 5) & (t < 20), 0.3 * np.sin(2 * np.pi * (t - 5) / 15), 0.0)
    yaw = np.cumsum(wz) / rate
    q = quat_from_axis_angle(np.array([0, 0, 1.0]), yaw)
    rng = np.random.default_rng(seed)
    gyr = np.stack([np.zeros(n), np.zeros(n), wz], axis=1) + 0.001 * rng.normal(size=(n, 3))
    acc = quat_rotate(quat_conj(q), np.array([0, 0, 9.81])) + 0.02 * rng.normal(size=(n, 3))
    mag = quat_rotate(quat_conj(q), np.array([0, 20.0, -40.0]))
    with h5py.File(path, "w") as f:
        f["imu_gyr"], f["imu_acc"], f["imu_mag"], f["opt_quat"] = gyr, acc, mag, q
        f["movement"] = (t > 5) & (t < 20)
        f.attrs["sampling_rate"] = rate


def test_missing_folder_is_one_line_error(tmp_path):
    line = _one_line_error(_cli("broad", "--data", str(tmp_path / "missing"), "--algos", "vqf"))
    assert "not found" in line


def test_non_broad_hdf5_is_one_line_error(tmp_path):
    with h5py.File(tmp_path / "x.hdf5", "w") as f:
        f["something"] = np.zeros((3, 3))
    line = _one_line_error(_cli("broad", "--data", str(tmp_path), "--algos", "vqf"))
    assert "not a BROAD trial" in line
    (tmp_path / "x.hdf5").write_bytes(b"\x00garbage" * 64)
    line = _one_line_error(_cli("broad", "--data", str(tmp_path), "--algos", "vqf"))
    assert "not a readable BROAD HDF5" in line


@pytest.mark.slow
def test_unknown_algorithm_mode_and_option_are_one_line_errors(tmp_path):
    _write_synthetic(tmp_path / "01_s.hdf5")
    line = _one_line_error(_cli("broad", "--data", str(tmp_path), "--algos", "no_such_filter"))
    assert "unknown algorithm 'no_such_filter'" in line and "known:" in line
    assert "mode" in _one_line_error(_cli("broad", "--data", str(tmp_path), "--mode", "7d"))
    _one_line_error(_cli("broad", "--bogus-option"))
    _one_line_error(_cli("tune", "--data", str(tmp_path), "--algo", "nmni_madgwick", "--grid", "betta=0.1"))


@pytest.mark.slow
def test_cli_on_synthetic_trial_writes_exact_json_shape(tmp_path, capsys):
    _write_synthetic(tmp_path / "01_s.hdf5")
    _write_synthetic(tmp_path / "02_s.hdf5", seed=1)
    out = tmp_path / "r.json"
    rc = main(
        [
            "broad",
            "--data",
            str(tmp_path),
            "--algos",
            "nmni_mahony,vqf",
            "--mode",
            "6d,9d",
            "--json",
            str(out),
            "--plots",
            str(tmp_path / "plots"),
            "--no-progress",
        ]
    )
    assert rc == 0
    doc = json.loads(out.read_text())
    assert list(doc) == ["results"]
    assert sorted(doc["results"]) == ["nmni_mahony/6d", "nmni_mahony/9d", "vqf/6d", "vqf/9d"]
    for per in doc["results"].values():
        assert sorted(per) == ["01_s", "02_s"]
        for m in per.values():
            assert list(m) == ["total_rmse_deg", "heading_rmse_deg", "inclination_rmse_deg", "rest_drift_deg_per_min"]
            assert all(v is None or isinstance(v, float) for v in m.values())
    # noise-free reference and an almost ideal IMU: VQF must be accurate here
    assert doc["results"]["vqf/6d"]["01_s"]["total_rmse_deg"] < 2.0
    text = capsys.readouterr().out
    assert "| vqf/6d | 2 |" in text and "#### nmni_mahony/9d" in text
    pngs = sorted(os.listdir(tmp_path / "plots"))
    assert "errors_01_s.png" in pngs and "groups_6d_total.png" in pngs and "ours_vs_vqf_6d.png" in pngs


def test_parse_grid_forms():
    g = parse_grid(["beta=0.1,0.2", "kp=1:3:3", "ki=0.001:0.1:3:log"])
    assert g["beta"] == [0.1, 0.2] and g["kp"] == [1.0, 2.0, 3.0]
    assert g["ki"] == pytest.approx([0.001, 0.01, 0.1])
    with pytest.raises(TuneError):
        parse_grid(["beta"])
    with pytest.raises(TuneError):
        parse_grid(["beta=1:x:3"])


def test_tune_finds_tagp_and_writes_a_fusion_yaml(tmp_path, capsys):
    pytest.importorskip("nmni_fusion.batch")
    from nmni_fusion.params import MadgwickParams, NodeParams

    _write_synthetic(tmp_path / "01_s.hdf5")
    y = tmp_path / "tagp.yaml"
    rc = main(
        [
            "tune",
            "--data",
            str(tmp_path),
            "--algo",
            "nmni_madgwick",
            "--mode",
            "6d",
            "--grid",
            "beta=0.01,0.1,2.0",
            "--jobs",
            "2",
            "--yaml",
            str(y),
            "--node-name",
            "madgwick",
            "--json",
            str(tmp_path / "t.json"),
            "--no-progress",
        ]
    )
    assert rc == 0
    rows = json.loads((tmp_path / "t.json").read_text())["rows"]
    totals = [r["mean"]["total_rmse_deg"] for r in rows]
    assert totals == sorted(totals) and len(rows) == 3
    doc = yaml.safe_load(y.read_text())
    p = doc["madgwick"]["ros__parameters"]
    assert p["beta"] == rows[0]["params"]["beta"]
    assert p["algorithm"] == "madgwick" and p["nmni"] is True and p["use_mag"] is False
    # every key is a real node parameter and the values validate
    MadgwickParams.from_dict({"beta": p["beta"]})
    NodeParams.from_dict({k: v for k, v in p.items() if k in NodeParams.names()})
    assert "TAGP (nmni_madgwick/6d): beta=" in capsys.readouterr().out
    # the real node accepts the file: no unknown parameter, the TAGP value is live
    from imu_driver.common.ros_testing import ros_context
    from nmni_fusion.node import FusionNode

    with ros_context() as ctx:
        node = FusionNode(node_name="madgwick", context=ctx, cli_args=["--ros-args", "--params-file", str(y)])
        try:
            assert node.params.unknown == []
            assert node.get_parameter("beta").value == pytest.approx(rows[0]["params"]["beta"])
            assert node.get_parameter("nmni").value is True
        finally:
            node.destroy_node()


def test_list_shows_project_filters_and_peers(capsys):
    from ptu_reference.evaluation.peers import available

    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "| nmni_mahony | project | 6d, 9d |" in out
    if available()["vqf"]:
        assert "| vqf | peer |" in out


def test_peers_are_enu_sensor_to_world_in_9d(tmp_path):
    """Fusion's ENU setting and VQF's frame: the 9D heading must match the synthetic ENU reference."""
    from ptu_reference.evaluation.broad import load_trial, trial_metrics
    from ptu_reference.evaluation.peers import available, run_imufusion, run_vqf, run_vqf_offline

    _write_synthetic(tmp_path / "01_s.hdf5")
    t = load_trial(str(tmp_path / "01_s.hdf5"))
    av = available()
    runners = [
        (n, f) for n, f in (("vqf", run_vqf), ("vqf_offline", run_vqf_offline), ("imufusion", run_imufusion)) if av[n]
    ]
    if not runners:
        pytest.skip("no peers installed")
    for name, fn in runners:
        m = trial_metrics(fn(t.gyr, t.acc, t.mag, t.rate), t, "9d")
        assert m["heading_rmse_deg"] < 3.0, (name, m)
        assert m["inclination_rmse_deg"] < 2.0, (name, m)


def test_convert_cli_writes_the_three_topics(tmp_path, capsys):
    from rosbags.highlevel import AnyReader
    from pathlib import Path

    _write_synthetic(tmp_path / "01_s.hdf5", seconds=3.0)
    out = tmp_path / "bag"
    assert main(["convert", str(tmp_path / "01_s.hdf5"), str(out)]) == 0
    with AnyReader([Path(out)]) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        types = {c.topic: c.msgtype for c in r.connections}
        first = {}
        for c, t_ns, raw in r.messages():
            first.setdefault(c.topic, (t_ns, r.deserialize(raw, c.msgtype)))
    assert counts == {"/imu/data_raw": 300, "/imu/mag": 300, "/reference/orientation": 300}  # fully qualified
    assert types["/reference/orientation"] == "geometry_msgs/msg/QuaternionStamped"
    assert all(c.ext.offered_qos_profiles for c in r.connections)
    first = {k.lstrip("/"): v for k, v in first.items()}
    t_ns, mag = first["imu/mag"]
    assert t_ns == 1000 * 10**9 and mag.header.stamp.sec == 1000
    assert abs(mag.magnetic_field.y - 20e-6) < 1e-9  # µT -> tesla
    assert first["imu/data_raw"][1].orientation_covariance[0] == -1.0
    # an existing output is refused with one line
    r2 = _cli("convert", str(tmp_path / "01_s.hdf5"), str(out))
    assert "exists already" in _one_line_error(r2)
    assert "not found" in _one_line_error(
        _cli("convert", "no_such_trial", str(tmp_path / "b2"), "--data", str(tmp_path))
    )
