"""Dask scale-out (imu_driver.common.dask_map): ptu-bench broad/tune, imu-replay FOLDER --offline and
redundancy-fieldlog analyze give the same results on Dask (a loopback cluster: --scheduler to one started here,
and the default --dask local cluster) as on the single-process path; connection errors are one line."""

import json
import os
import sys

import numpy as np
import pytest

pytest.importorskip("distributed")

from imu_driver.common.dask_map import local_cluster  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "ptu_reference", "test"))
from test_eval_cli import _write_synthetic  # noqa: E402


@pytest.fixture(scope="module")
def scheduler():
    cluster = local_cluster(2)
    try:
        addr = cluster.scheduler_address
        assert addr.startswith("tcp://127.0.0.1:"), addr  # loopback only
        yield addr
    finally:
        cluster.close()


def _same_json(a, b, tol=1e-12):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _same_json(a[k], b[k], tol)
    elif isinstance(a, list):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _same_json(x, y, tol)
    elif isinstance(a, float) and isinstance(b, float):
        if np.isnan(a) or np.isnan(b):
            assert np.isnan(a) and np.isnan(b), (a, b)
            return
        assert abs(a - b) <= tol * max(1.0, abs(a)), (a, b)
    else:
        assert a == b


@pytest.mark.slow
def test_ptu_bench_broad_and_tune_dask_equal_local(tmp_path, scheduler, capsys):
    from ptu_reference.evaluation.cli import main

    for k in range(3):
        _write_synthetic(tmp_path / f"0{k}_s.hdf5", seed=k)
    common = ["--data", str(tmp_path), "--no-progress"]
    b = ["broad", "--algos", "nmni_madgwick_improved,nmni_madgwick_smoother,vqf", *common]
    assert main([*b, "--json", str(tmp_path / "local.json")]) == 0
    assert main([*b, "--json", str(tmp_path / "dask.json"), "--scheduler", scheduler]) == 0
    loc = json.loads((tmp_path / "local.json").read_text())
    dsk = json.loads((tmp_path / "dask.json").read_text())
    assert len(loc["results"]) == 6 and all(len(v) == 3 for v in loc["results"].values())
    _same_json(loc, dsk)
    t = ["tune", "--algo", "nmni_madgwick_b0.04", "--grid", "beta=0.02,0.1", "--jobs", "1", *common]
    assert main([*t, "--json", str(tmp_path / "tl.json")]) == 0
    assert main([*t, "--json", str(tmp_path / "td.json"), "--scheduler", scheduler]) == 0
    _same_json(json.loads((tmp_path / "tl.json").read_text()), json.loads((tmp_path / "td.json").read_text()))
    capsys.readouterr()


@pytest.mark.slow
def test_imu_replay_folder_default_local_cluster_equals_local(tmp_path, capsys):
    from imu_driver.bags.replay import main

    folder = os.path.join(ROOT, "bags")
    assert main([folder, "--offline", "--filter", "nmni_madgwick", "--export", str(tmp_path / "l")]) == 0
    out_l = capsys.readouterr().out
    assert (
        main(
            [
                folder,
                "--offline",
                "--filter",
                "nmni_madgwick",
                "--export",
                str(tmp_path / "d"),
                "--dask",
                "--dask-workers",
                "2",
            ]
        )
        == 0
    )
    out_d = capsys.readouterr().out
    assert out_l.replace(str(tmp_path / "l"), "X") == out_d.replace(str(tmp_path / "d"), "X").replace(" on Dask", "")
    names = sorted(p.name for p in (tmp_path / "l").iterdir())
    assert names == ["dynamic.npz", "static.npz", "vibration.npz"]
    for n in names:
        a, b = np.load(tmp_path / "l" / n), np.load(tmp_path / "d" / n)
        assert sorted(a.files) == sorted(b.files) and "_filter__q" in a.files
        for k in a.files:
            assert np.allclose(a[k], b[k], rtol=0, atol=1e-12, equal_nan=True), (n, k)


@pytest.mark.slow
def test_fieldlog_analyze_dask_equals_local(tmp_path, scheduler, capsys):
    from redundancy_monitor.cli import main

    out = tmp_path / "log"
    assert main(["generate", "--out", str(out), "--days", "1-3", "--duration-s", "30", "--no-progress"]) == 0
    a = ["analyze", str(out), "--no-progress", "--no-plot"]
    assert main([*a, "--json", str(tmp_path / "l.json")]) == 0
    assert main([*a, "--json", str(tmp_path / "d.json"), "--scheduler", scheduler]) == 0
    loc = json.loads((tmp_path / "l.json").read_text())
    assert [d["day"] for d in loc["days"]] == [1, 2, 3]
    _same_json(loc, json.loads((tmp_path / "d.json").read_text()))
    capsys.readouterr()


@pytest.mark.slow
def test_unreachable_scheduler_is_one_line_error(tmp_path, capsys):
    from ptu_reference.evaluation.cli import main as bench
    from redundancy_monitor.cli import main as fieldlog

    _write_synthetic(tmp_path / "01_s.hdf5")
    bad = ["--scheduler", "tcp://127.0.0.1:9", "--dask-timeout", "2"]
    assert bench(["broad", "--data", str(tmp_path), "--algos", "vqf", "--no-progress", *bad]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot connect to the Dask scheduler tcp://127.0.0.1:9" in err[0], err
    out = tmp_path / "log"
    assert fieldlog(["generate", "--out", str(out), "--days", "1", "--duration-s", "20", "--no-progress"]) == 0
    capsys.readouterr()
    assert fieldlog(["analyze", str(out), "--no-progress", "--no-plot", *bad]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot connect" in err[0], err
