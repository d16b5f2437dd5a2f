"""suite-bringup: parameter files, node creation from the registry, optional nodes, in-process run, CLI errors."""

import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.experimental import EventsExecutor

from imu_driver.bags.bagio import bag_info
from imu_driver.common.ros_testing import ros_context, spin_until
from ptu_reference.bringup import run as B
from ptu_reference.bringup.suite_graph import SUITE_NODES, NodeEntry


def _write(tmp_path, text, name="p.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_load_param_file_keys_wildcard_and_nesting(tmp_path):
    p = _write(
        tmp_path,
        """
/**:
  ros__parameters: {use_sim_time: true, seed: 3}
lsm9ds1_sim:
  ros__parameters: {seed: 4, frame_id: "x"}
/channel_a:
  lis2dw12_sim:
    ros__parameters: {seed: 7, qos_overrides: {a: {b: 1}}}
channel_b/lis2dw12_sim:
  ros__parameters: {seed: 8}
""",
    )
    f = B.load_param_file(p)
    assert f["/**"] == {"use_sim_time": True, "seed": 3}
    assert f["/channel_a/lis2dw12_sim"] == {"seed": 7, "qos_overrides.a.b": 1}
    entries = {e.full_name: e for e in SUITE_NODES}
    assert B.overrides_for(entries["/lsm9ds1_sim"], [f])["seed"] == 4
    a = B.overrides_for(entries["/channel_a/lis2dw12_sim"], [f])
    assert a["seed"] == 7 and a["frame_id"] == "channel_a_link" and a["use_sim_time"] is True
    assert B.overrides_for(entries["/channel_b/lis2dw12_sim"], [f])["seed"] == 8
    assert B.overrides_for(entries["/recorder"], [f])["seed"] == 3
    # later files win
    g = B.load_param_file(_write(tmp_path, "lsm9ds1_sim:\n  ros__parameters: {seed: 9}\n", "q.yaml"))
    assert B.overrides_for(entries["/lsm9ds1_sim"], [f, g])["seed"] == 9


def test_bad_param_files(tmp_path):
    with pytest.raises(ValueError, match="no such parameter file"):
        B.load_param_file(tmp_path / "missing.yaml")
    with pytest.raises(ValueError, match="not valid YAML"):
        B.load_param_file(_write(tmp_path, "a: [1, 2\n"))
    with pytest.raises(ValueError, match="must be a mapping"):
        B.load_param_file(_write(tmp_path, "a: 3\n"))


def test_default_config_is_valid_for_every_node():
    f = B.load_param_file(B.DEFAULT_CONFIG)
    assert f["/ptu_bench"]["profile"] in __import__("imu_driver.sim.profiles").sim.profiles.PROFILES
    for e in SUITE_NODES:
        B.overrides_for(e, [f])  # no error


@pytest.mark.slow
def test_in_process_bringup_records_and_skips_missing_optional(tmp_path, monkeypatch):
    bogus = NodeEntry("ghost", "no_such_pkg.node:GhostNode", "no_such_pkg", "ghost", optional=True)
    monkeypatch.setattr(B, "SUITE_NODES", list(SUITE_NODES[:4]) + [bogus] + [SUITE_NODES[-1]])
    files = [B.load_param_file(B.DEFAULT_CONFIG)]
    notices = []
    out = tmp_path / "bag"
    with ros_context() as ctx:
        b = B.Bringup(
            context=ctx,
            files=files,
            log=notices.append,
            options=dict(output=str(out), rate_factor=4.0, profile="static"),
        )
        b.create()
        assert "/ghost" in b.skipped and any("ghost" in n for n in notices)
        assert set(b.nodes) == {
            "/ptu_bench",
            "/lsm9ds1_sim",
            "/channel_a/lis2dw12_sim",
            "/channel_b/lis2dw12_sim",
            "/recorder",
        }
        assert b.bench.core.profile.profile == "static" and b.bench.core.bench.real_time_factor == 4.0
        ex = EventsExecutor(context=ctx)
        for n in b.nodes.values():
            ex.add_node(n)
        assert spin_until(ex, lambda: b.bench.sim_time_s >= 3.0, 30.0)
        b.bench.timer.cancel()
        spin_until(ex, lambda: False, 0.5)
        counts = dict(b.recorder.counts)
        b.destroy()
    info = bag_info(out)
    assert not info.truncated
    n_imu = info.topics["/imu/data_raw"][1]
    assert n_imu == counts["/imu/data_raw"] and n_imu >= 2 * 119
    assert info.topics["/channel_b/imu/data_raw"][1] >= 2 * 50
    assert info.topics["/ptu/orientation"][1] >= 2 * 119
    # every LSM9DS1 sample received: stamps on the 119 Hz grid without holes
    from imu_driver.bags.bagio import read_arrays

    t = read_arrays(out, ["/imu/data_raw"])["imu/data_raw"]["t_ns"]
    k = (t * 119e-9).round()
    assert (abs(k[1:] - k[:-1] - 1) < 1e-9).all()


def test_required_node_import_failure_is_an_error(monkeypatch):
    bogus = NodeEntry("ghost", "no_such_pkg.node:GhostNode", "no_such_pkg", "ghost", optional=False)
    monkeypatch.setattr(B, "SUITE_NODES", [bogus])
    with pytest.raises(ValueError, match="cannot import no_such_pkg"):
        B.Bringup(options={}).create()


def _cli(*args, timeout=90):
    exe = Path(sys.executable).parent / "suite-bringup"
    if not exe.exists():
        pytest.skip("suite-bringup not installed")
    return subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=timeout)


def _one_line(r):
    lines = [l for l in r.stderr.splitlines() if l.startswith("suite-bringup: error")]
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]


@pytest.mark.slow
def test_cli_bad_input_one_line(tmp_path):
    assert "allowed values" in _one_line(_cli("--profile", "warp"))
    assert "no such parameter file" in _one_line(_cli("--config", str(tmp_path / "none.yaml")))
    assert "--duration" in _one_line(_cli("--duration", "-3"))
    bad = _write(tmp_path, "lsm9ds1_sim:\n  ros__parameters: {gyro_full_scale_dps: 300}\n")
    line = _one_line(_cli("--config", str(bad), "--no-record"))
    assert "gyro_full_scale_dps" in line and "245, 500, 2000" in line
    bad = _write(tmp_path, "lsm9ds1_sim:\n  ros__parameters: {frame_id: 7}\n", "t.yaml")
    assert "frame_id" in _one_line(_cli("--config", str(bad), "--no-record"))
