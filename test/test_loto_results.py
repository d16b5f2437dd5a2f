"""benchmarks/results/loto.json (benchmarks/bench_loto.py): the leave-one-trial-out estimate is a full run over the
shared BROAD trials, for both improved variants in 6D and 9D, with the neutral defaults and under the ``broad``
sensor profile (its output lead chosen in each fold among PROFILE_LEADS); its in-sample figures agree with the two
other benchmarks that run the same settings (broad.json: the neutral defaults; profiles.json: each profile).
The files are compared with each other, each written by one run on one machine; tolerance 1e-3 deg.
BROAD: Laidig, Caruso, Cereatti and Seel, 2021, Data 6(7):72."""

import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
FILTERS = ("nmni_madgwick_improved", "nmni_mahony_improved")
TOL = 1e-3


def test_loto_covers_both_variants_modes_and_the_profile(results_file, benchmark_module):
    doc = results_file("loto.json")
    bench = benchmark_module("bench_loto")
    s, f = doc["settings"], doc["figures"]
    assert doc["benchmark"] == "bench_loto.py" and len(s["trials"]) == 16, s["trials"]
    assert s["profile"] == bench.PROFILE and s["profile_leads_samples"] == list(bench.PROFILE_LEADS)
    for mode in ("6d", "9d"):
        for name in FILTERS:
            neutral, prof = f[mode][name], f[f"{mode}_profile_{bench.PROFILE}"][name]
            for row in (neutral, prof):
                for k in ("loto_deg", "loto_ratio_to_vqf", "vqf_deg", "shipped_deg", "shipped_ratio_to_vqf"):
                    assert row[k] is not None and math.isfinite(row[k]) and row[k] > 0, (mode, name, k, row[k])
                assert sum(row["picks"].values()) == 16
            # the profile rows add the lead candidates to the same configurations, scored against the same VQF
            assert prof["configurations"] == len(bench.PROFILE_LEADS) * neutral["configurations"]
            assert prof["vqf_deg"] == pytest.approx(neutral["vqf_deg"], abs=TOL)
            # every fold picked one of the lead candidates
            for pick in prof["picks"]:
                lead = float(pick.rsplit("lead_samples=", 1)[1])
                assert lead in bench.PROFILE_LEADS, pick


def test_loto_in_sample_figures_agree_with_broad_and_profiles_results(results_file, benchmark_module):
    doc = results_file("loto.json")
    broad_doc, prof_doc = results_file("broad.json"), results_file("profiles.json")
    bench = benchmark_module("bench_loto")
    rows = prof_doc["figures"]["rows"]
    for name in FILTERS:
        for mode in ("6d", "9d"):
            res = broad_doc["results"][f"{name}/{mode}"]
            per = [v["total_rmse_deg"] for v in res.values() if isinstance(v, dict) and "total_rmse_deg" in v]
            assert len(per) == 16
            # the neutral in-sample figure is the shipped defaults' BROAD figure
            assert doc["figures"][mode][name]["shipped_deg"] == pytest.approx(sum(per) / len(per), abs=TOL)
            # the profile's in-sample figure (its own lead) is profiles.json's figure for that profile
            assert doc["figures"][f"{mode}_profile_{bench.PROFILE}"][name]["shipped_deg"] == pytest.approx(
                rows[f"{name}@{bench.PROFILE}"][f"{mode}_total"], abs=TOL
            )
