"""benchmarks/bench_heading_budget.py and its results file: the strapdown integration it measures the heading
against is exact on a synthetic trial with a known constant bias (and sees a gyro scale error), and
benchmarks/results/heading_budget.json agrees with broad.json on the figures both hold (VQF and the improved
variants, 6D, per trial; each file written by one run, tolerance 1e-3 deg).
BROAD: Laidig, Caruso, Cereatti and Seel, 2021, Data 6(7):72."""

import math
from pathlib import Path

import numpy as np
import pytest

from imu_driver.common.quaternion import quat_integrate
from ptu_reference.evaluation.broad import Trial, trial_metrics

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
TOL = 1e-3


def _trial(scale=1.0, bias=(0.004, -0.003, 0.005), rate=100.0):
    """20 s: 3 s rest, 14 s of rotation about a turning axis, 3 s rest; gyro = scale * truth + bias."""
    n = int(20 * rate)
    t = np.arange(n) / rate
    moving = (t >= 3.0) & (t < 17.0)
    w = np.zeros((n, 3))
    w[moving] = np.c_[0.6 * np.sin(0.7 * t), 0.4 * np.cos(0.5 * t), 0.8 + 0.3 * np.sin(0.3 * t)][moving]
    # truth: q[k] takes in the rate of sample k (what the benchmark's integration assumes of a filter's output)
    q = quat_integrate(np.array([1.0, 0.0, 0.0, 0.0]), np.r_[w[1:], np.zeros((1, 3))], 1.0 / rate)
    gyr = scale * w + np.asarray(bias)
    z = np.zeros((n, 3))
    return Trial(name="synthetic", rate=rate, gyr=gyr, acc=z, mag=z, quat=q, movement=moving)


def test_integration_with_the_rest_bias_is_exact_for_a_constant_bias(benchmark_module):
    bench = benchmark_module("bench_heading_budget")
    tr = _trial()
    q, bias = bench.integration_estimate(tr)
    assert np.allclose(bias, (0.004, -0.003, 0.005), atol=1e-12)
    m = trial_metrics(q, tr, "6d")
    assert m["total_rmse_deg"] < 1e-6, m
    assert bench.rest_bias_change(tr) == pytest.approx(0.0, abs=1e-9)


def test_integration_sees_a_gyro_scale_error_as_heading_error(benchmark_module):
    bench = benchmark_module("bench_heading_budget")
    q, _ = bench.integration_estimate(_trial(scale=1.01))
    m = trial_metrics(q, _trial(scale=1.01), "6d")
    # 1 % of roughly 10 rad about the vertical
    assert m["heading_rmse_deg"] > 0.5, m


def test_rest_segments_and_a_trial_without_rest(benchmark_module):
    bench = benchmark_module("bench_heading_budget")
    assert bench.rest_segments(np.array([False, False, True, True, False, True])) == [(0, 2), (4, 5)]
    tr = _trial()
    moving = Trial(**{**tr.__dict__, "movement": np.ones(tr.n, dtype=bool)})
    with pytest.raises(ValueError, match="no rest"):
        bench.integration_estimate(moving)


def test_heading_budget_results_agree_with_broad_results(results_file):
    doc, broad_doc = results_file("heading_budget.json"), results_file("broad.json")
    f = doc["figures"]
    assert doc["benchmark"] == "bench_heading_budget.py" and len(doc["settings"]["trials"]) == 16
    res = broad_doc["results"]
    for trial, row in f["per_trial"].items():
        for name in ("vqf", "nmni_madgwick_improved", "nmni_mahony_improved"):
            for k in ("total_rmse_deg", "heading_rmse_deg", "inclination_rmse_deg"):
                assert row[name][k] == pytest.approx(res[f"{name}/6d"][trial][k], abs=TOL), (trial, name, k)
        h = row["integration"]["heading_rmse_deg"]
        assert math.isfinite(h) and h > 0
    for name, m in f["means"].items():
        for k, v in m.items():
            per = [r[name][k] for r in f["per_trial"].values()]
            assert v == pytest.approx(sum(per) / len(per), abs=1e-9), (name, k)
    s = f["scale_calibration"]
    assert set(s["picks_percent"]) == set(f["per_trial"])
    assert s["loto_ratio_to_raw"] == pytest.approx(s["loto_deg"] / s["vqf_raw_deg"], rel=1e-9)
    assert s["vqf_raw_deg"] == pytest.approx(f["means"]["vqf"]["total_rmse_deg"], abs=TOL)
    assert s["in_sample_best_deg"] <= s["vqf_raw_deg"] + 1e-12
