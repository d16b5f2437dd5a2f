"""Workspace test: `ptu-bench broad` on two shared BROAD trials, project filters and the peers in one run,
JSON in the exact documented shape, with accuracy sanity checks against the real optical reference."""

import json
import os
import subprocess
import sys

import pytest

from ptu_reference.evaluation.broad import default_data_dir
from ptu_reference.evaluation.peers import available

DATA = default_data_dir()
TRIALS = ["02_undisturbed_slow_rotation_B", "25_disturbed_tapping_B"]
KEYS = ["total_rmse_deg", "heading_rmse_deg", "inclination_rmse_deg", "rest_drift_deg_per_min"]

pytestmark = pytest.mark.skipif(
    not all(os.path.isfile(os.path.join(DATA, t + ".hdf5")) for t in TRIALS),
    reason=f"BROAD trials not available in {DATA}",
)


@pytest.mark.slow
def test_broad_cli_two_trials_exact_json_with_peers(tmp_path):
    out = tmp_path / "broad.json"
    exe = os.path.join(os.path.dirname(sys.executable), "ptu-bench")
    cmd = [exe] if os.path.exists(exe) else [sys.executable, "-m", "ptu_reference.evaluation.cli"]
    r = subprocess.run(
        cmd
        + ["broad", "--data", DATA, "--trials", ",".join(TRIALS), "--mode", "6d,9d", "--json", str(out), "--jobs", "2"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    doc = json.loads(out.read_text())
    assert list(doc) == ["results"]
    res = doc["results"]
    keys = set(res)
    for k in keys:
        algo, mode = k.rsplit("/", 1)
        assert mode in ("6d", "9d") and algo
        assert sorted(res[k]) == sorted(TRIALS)
        for m in res[k].values():
            assert list(m) == KEYS
            for v in m.values():
                assert v is None or (isinstance(v, float) and v >= 0.0)
    project = {"nmni_madgwick", "nmni_mahony", "madgwick", "mahony", "complementary", "kalman"}
    for a in project:
        assert {f"{a}/6d", f"{a}/9d"} <= keys, a
    av = available()
    peers = [p for p in ("vqf", "vqf_offline", "imufusion") if av[p]]
    for p in peers:
        assert {f"{p}/6d", f"{p}/9d"} <= keys
    # sanity on real data: the best filters reach BROAD-level accuracy on the undisturbed trial
    t = TRIALS[0]
    if av["vqf"]:
        assert res["vqf/6d"][t]["total_rmse_deg"] < 2.0
    assert res["nmni_mahony/6d"][t]["inclination_rmse_deg"] < 3.0
    # the markdown tables: one summary row per algo/mode and per-group tables with the trials.json groups
    assert "| vqf/9d | 2 |" in r.stdout or not av["vqf"]
    assert "| undisturbed | 1 |" in r.stdout and "| disturbed | 1 |" in r.stdout
    assert "broad:" in r.stderr  # tqdm progress bar
