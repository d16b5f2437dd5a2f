"""BROAD accuracy table of the nmni_fusion filters with VQF measured in the same run.

    .venv/bin/python -m nmni_fusion.benchmarks.broad_table [--data DIR] [--trials N] [--ablation]

Needs ``ptu_reference.evaluation.broad`` (loader + BROAD metrics) and ``vqf``.  Metric: q_err = q_est ⊗ q_ref⁻¹,
total / heading / inclination RMSE over ``movement`` samples with a valid reference, 6D after removing the
circular-mean heading offset; rest drift = |slope| of the heading error over the final rest (°/min).
Means over trials.  Data: Laidig et al. (2021), BROAD, Data 6(7):72, CC BY 4.0.
"""
from __future__ import annotations

import argparse
import sys
import time

ROWS = [
    ("VQF 2.1.2 (defaults, updateBatch)", "vqf", {}),
    ("Madgwick, raw gyro, β=0.04", "madgwick", dict(nmni=False, beta=0.04)),
    ("NMNI-Madgwick, β=0.04", "madgwick", dict(nmni=True, beta=0.04)),
    ("Madgwick, raw gyro, β=0.40 (thesis)", "madgwick", dict(nmni=False)),
    ("NMNI-Madgwick, β=0.40 (thesis)", "madgwick", dict(nmni=True)),
    ("Mahony, raw gyro (thesis Kp/Ki)", "mahony", dict(nmni=False)),
    ("NMNI-Mahony (thesis Kp/Ki)", "mahony", dict(nmni=True)),
    ("NMNI-complementary α=0.98", "complementary", dict(nmni=True)),
    ("NMNI-Kalman (thesis Q/R)", "kalman", dict(nmni=True)),
    ("improved NMNI-Madgwick, β=0.01", "madgwick", dict(nmni=True, variant="improved", beta=0.01)),
    ("improved NMNI-Mahony (thesis Kp/Ki)", "mahony", dict(nmni=True, variant="improved")),
]
ABLATION = [
    ("improved Mahony without acc low-pass", "mahony", dict(nmni=True, variant="improved", acc_lowpass_tau=0.0)),
    ("improved Mahony, per-axis gating", "mahony", dict(nmni=True, variant="improved", joint_gating=False)),
    ("improved Mahony, thesis N=100/n=10", "mahony", dict(nmni=True, variant="improved", improved_bias_samples=0,
                                                          improved_window=0)),
    ("improved Mahony + rest bias re-est. 5 s", "mahony", dict(nmni=True, variant="improved", rest_bias_tau=5.0)),
    ("improved Mahony, acc low-pass of unit vectors", None, None),
]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="broad_table", description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=None, help="BROAD folder (default <repo>/../shared/data/broad)")
    ap.add_argument("--trials", type=int, default=0, help="use only the first N trials (0 = all)")
    ap.add_argument("--ablation", action="store_true", help="also the improved-variant ablation rows")
    a = ap.parse_args(argv)
    try:
        from ptu_reference.evaluation import broad
        from ptu_reference.evaluation.peers import run_vqf
    except ImportError as e:
        ap.error(f"needs ptu_reference.evaluation and vqf: {e}")
    from nmni_fusion.batch import estimate
    try:
        trials = broad.load_trials(a.data or broad.default_data_dir())
    except (broad.BroadError, OSError) as e:
        ap.error(str(e))
    if a.trials:
        trials = trials[:a.trials]
    rows = ROWS + ([r for r in ABLATION if r[1] is not None] if a.ablation else [])
    print(f"BROAD: {len(trials)} trials; means over trials; RMSE over movement samples (deg), drift deg/min")
    print("| filter | 6D total | 6D heading | 6D incl. | 6D rest drift | 9D total | 9D incl. |")
    print("|---|---|---|---|---|---|---|")
    for label, alg, kw in rows:
        t0 = time.perf_counter()
        out = {}
        for mode in ("6d", "9d"):
            res = []
            for tr in trials:
                mag = tr.mag if mode == "9d" else None
                if alg == "vqf":
                    q = run_vqf(tr.gyr, tr.acc, mag, rate=tr.rate)
                else:
                    q = estimate(tr.gyr, tr.acc, mag, rate=tr.rate, algorithm=alg, **kw)
                res.append(broad.trial_metrics(q, tr, mode))
            out[mode] = broad.mean_metrics(res)
        s, n = out["6d"], out["9d"]
        print(f"| {label} | {s['total_rmse_deg']:.3f} | {s['heading_rmse_deg']:.3f} | "
              f"{s['inclination_rmse_deg']:.3f} | {s['rest_drift_deg_per_min']:.3f} | {n['total_rmse_deg']:.3f} | "
              f"{n['inclination_rmse_deg']:.3f} |", flush=True)
        print(f"  ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
