"""BROAD accuracy table of the nmni_fusion filters with VQF measured in the same run.

    .venv/bin/python -m ptu_reference.evaluation.broad_table [--data DIR] [--trials N] [--ablation] [--cv]

Lives in ptu_reference (it needs ``ptu_reference.evaluation.broad``, the loader + BROAD metrics, and ``vqf``): a lower
package (nmni_fusion) never imports a higher one.  Metric: q_err = q_est ⊗ q_ref⁻¹,
total / heading / inclination RMSE over ``movement`` samples with a valid reference, 6D after removing the
circular-mean heading offset; rest drift = |slope| of the heading error over the final rest (°/min).
Means over trials.  Data: Laidig et al. (2021), BROAD, Data 6(7):72, CC BY 4.0.

``--cv``: cross-validation of the improved variant's tuned values (6D).  Every configuration of ``CV_GRID``
(algorithm gain, acc low-pass τ and order, in-motion bias τ) is run on every trial once; the selection rule
is "lowest mean 6D total RMSE on the training trials" (a second table: lowest mean 6D inclination RMSE).  Printed: in-sample (selected and evaluated on all
trials), 2-fold (trials sorted by name, fold A = even positions, fold B = odd; select on one fold, report on
the other; the held-out figure is the mean over all trials, each scored with the configuration selected
without it) and leave-one-trial-out (each trial scored with the configuration selected on the other trials),
with VQF on the same trials in the same run.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time

from nmni_fusion.params import RECOMMENDED  # the shipped settings: one source

_B = RECOMMENDED["beta"]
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
    (f"improved NMNI-Madgwick, β={_B:g} (the shipped settings)", "madgwick", dict(nmni=True, **RECOMMENDED)),
    ("improved NMNI-Mahony, Kp=20", "mahony", dict(nmni=True, variant="improved", kp=20.0)),
    ("improved NMNI-Mahony (thesis Kp/Ki)", "mahony", dict(nmni=True, variant="improved")),
]
_IM = dict(nmni=True, **RECOMMENDED)
ABLATION = [
    (f"improved Madgwick β={_B:g} without acc low-pass", "madgwick", dict(_IM, acc_lowpass_tau=0.0)),
    (f"improved Madgwick β={_B:g}, first-order acc low-pass", "madgwick", dict(_IM, acc_lowpass_order=1)),
    (f"improved Madgwick β={_B:g}, no in-motion bias", "madgwick", dict(_IM, motion_bias_tau=0.0)),
    (
        f"improved Madgwick β={_B:g}, 1st order, no in-motion bias",
        "madgwick",
        dict(_IM, acc_lowpass_order=1, motion_bias_tau=0.0),
    ),
    (f"improved Madgwick β={_B:g}, per-axis gating", "madgwick", dict(_IM, joint_gating=False)),
    (
        f"improved Madgwick β={_B:g}, thesis N=100/n=10",
        "madgwick",
        dict(_IM, improved_bias_samples=0, improved_window=0),
    ),
    (f"improved Madgwick β={_B:g} + rest bias re-est. 5 s", "madgwick", dict(_IM, rest_bias_tau=5.0)),
    (
        "improved Mahony (thesis Kp/Ki), 1st order, no in-motion bias (old default)",
        "mahony",
        dict(nmni=True, variant="improved", acc_lowpass_order=1, motion_bias_tau=0.0),
    ),
]

#: Candidate values of the cross-validated improved-variant settings (6D): algorithm gain, acc low-pass τ (s)
#: and order, in-motion bias τ (s, 0 = off).  "full": every structural choice and gain (192 configurations);
#: "small": the structure fixed (2nd-order low-pass with VQF's τ = 3 s, in-motion bias on), only the gain
#: and the in-motion bias τ selected (18 configurations).  NB: the small grid was fixed after the full-grid
#: run had been seen, so it is not free of selection by the author either.
CV_GRIDS = {
    "full": (
        {"madgwick": ("beta", (0.01, 0.02, 0.05, 0.1)), "mahony": ("kp", (0.7, 5.0, 20.0, 100.0))},
        (2.0, 3.0, 4.0),
        (1, 2),
        (0.0, 75.0, 150.0, 300.0),
    ),
    "small": (
        {"madgwick": ("beta", (0.02, 0.05, 0.1)), "mahony": ("kp", (5.0, 20.0, 100.0))},
        (3.0,),
        (2,),
        (75.0, 150.0, 300.0),
    ),
}


def cv_grid(name="full"):
    gains, taus, orders, mbias = CV_GRIDS[name]
    out = []
    for alg, (gname, vals) in gains.items():
        for g, tau, order, mb in itertools.product(vals, taus, orders, mbias):
            out.append((alg, {gname: g, "acc_lowpass_tau": tau, "acc_lowpass_order": order, "motion_bias_tau": mb}))
    return out


def _fmt(m):
    return (
        f"{m['total_rmse_deg']:.3f} | {m['heading_rmse_deg']:.3f} | {m['inclination_rmse_deg']:.3f} | "
        f"{m['rest_drift_deg_per_min']:.3f}"
    )


def _label(alg, kw):
    return alg + " " + ", ".join(f"{k}={v:g}" for k, v in kw.items())


def _cv_report(trials, broad, grid, grid_name, res, vqf, crit) -> None:
    """Print the in-sample / 2-fold / leave-one-trial-out figures for one selection criterion."""
    n = len(trials)
    tot = [[m[crit] for m in r] for r in res]

    def select(train):
        return min(range(len(grid)), key=lambda c: sum(tot[c][t] for t in train) / len(train))

    order = sorted(range(n), key=lambda t: trials[t].name)
    folds = [order[0::2], order[1::2]]
    print(
        f"\nCross-validation (6D, improved variant, grid {grid_name!r}: {len(grid)} configurations, selection = lowest mean 6D "
        f"{crit[:-9]} RMSE on the training trials; VQF 2.1.2 defaults on the same trials, same run)"
    )
    print("| evaluation | trials | filter | 6D total | 6D heading | 6D incl. | 6D rest drift |")
    print("|---|---|---|---|---|---|---|")
    allt = list(range(n))
    best = select(allt)
    print(
        f"| in-sample (select on all, report on all) | {n} | {_label(*grid[best])} | "
        f"{_fmt(broad.mean_metrics(res[best]))} |"
    )
    print(f"| in-sample | {n} | VQF | {_fmt(broad.mean_metrics(vqf))} |")
    held = [None] * n
    for i, (train, test) in enumerate(((folds[0], folds[1]), (folds[1], folds[0]))):
        c = select(train)
        name = "A->B" if i == 0 else "B->A"
        print(
            f"| 2-fold {name}: in-sample on the training fold | {len(train)} | {_label(*grid[c])} | "
            f"{_fmt(broad.mean_metrics([res[c][t] for t in train]))} |"
        )
        print(
            f"| 2-fold {name}: held-out fold | {len(test)} | {_label(*grid[c])} | "
            f"{_fmt(broad.mean_metrics([res[c][t] for t in test]))} |"
        )
        print(
            f"| 2-fold {name}: held-out fold | {len(test)} | VQF | {_fmt(broad.mean_metrics([vqf[t] for t in test]))} |"
        )
        for t in test:
            held[t] = res[c][t]
    print(f"| 2-fold held-out, both folds | {n} | (selected per fold) | {_fmt(broad.mean_metrics(held))} |")
    loto = []
    picks = {}
    for t in allt:
        c = select([u for u in allt if u != t])
        picks[c] = picks.get(c, 0) + 1
        loto.append(res[c][t])
    print(f"| leave-one-trial-out held-out | {n} | (selected per trial) | {_fmt(broad.mean_metrics(loto))} |")
    print(f"| all | {n} | VQF | {_fmt(broad.mean_metrics(vqf))} |")
    print(
        "LOTO selections: "
        + "; ".join(f"{_label(*grid[c])} x{k}" for c, k in sorted(picks.items(), key=lambda x: -x[1]))
    )


def run_cv(trials, broad, estimate, run_vqf, grid_name="full") -> None:
    """Select on training trials by mean 6D total RMSE, report on held-out trials (see module doc)."""
    grid = cv_grid(grid_name)
    t0 = time.perf_counter()
    vqf = [broad.trial_metrics(run_vqf(tr.gyr, tr.acc, None, rate=tr.rate), tr, "6d") for tr in trials]
    res = []  # res[c][t] = metrics dict of configuration c on trial t
    for c, (alg, kw) in enumerate(grid):
        res.append(
            [
                broad.trial_metrics(
                    estimate(tr.gyr, tr.acc, None, rate=tr.rate, algorithm=alg, nmni=True, variant="improved", **kw),
                    tr,
                    "6d",
                )
                for tr in trials
            ]
        )
        if c % 24 == 23:
            print(f"  cv grid {c + 1}/{len(grid)} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    for crit in ("total_rmse_deg", "inclination_rmse_deg"):
        _cv_report(trials, broad, grid, grid_name, res, vqf, crit)
    print(f"  (cv {time.perf_counter() - t0:.0f} s)", file=sys.stderr)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="broad_table", description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=None, help="BROAD folder (default <repo>/../shared/data/broad)")
    ap.add_argument("--trials", type=int, default=0, help="use only the first N trials (0 = all)")
    ap.add_argument("--ablation", action="store_true", help="also the improved-variant ablation rows")
    ap.add_argument(
        "--cv",
        action="store_true",
        help="also cross-validate the improved variant's tuned values (2-fold and leave-one-trial-out, 6D)",
    )
    ap.add_argument("--cv-grid", choices=sorted(CV_GRIDS), default="full", help="candidate set for --cv")
    ap.add_argument("--cv-only", action="store_true", help="only the cross-validation (no main table)")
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
        trials = trials[: a.trials]
    if a.cv_only:
        run_cv(trials, broad, estimate, run_vqf, a.cv_grid)
        return 0
    rows = ROWS + (ABLATION if a.ablation else [])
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
        print(
            f"| {label} | {s['total_rmse_deg']:.3f} | {s['heading_rmse_deg']:.3f} | "
            f"{s['inclination_rmse_deg']:.3f} | {s['rest_drift_deg_per_min']:.3f} | {n['total_rmse_deg']:.3f} | "
            f"{n['inclination_rmse_deg']:.3f} |",
            flush=True,
        )
        print(f"  ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    if a.cv:
        run_cv(trials, broad, estimate, run_vqf, a.cv_grid)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
