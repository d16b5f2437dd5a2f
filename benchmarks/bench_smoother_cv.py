"""Cross-validation of the improved variants' and the smoother's settings on BROAD, with VQF and offlineVQF in the same run (prints tables).

    .venv/bin/python benchmarks/bench_smoother_cv.py [--data DIR] [--part causal,smoother,incl,lead,hardiron,mag,clean]

* ``causal``: the causal improved defaults.  6D Madgwick: motion_bias_tau × motion_confirm_samples; 9D Mahony:
  mag_tau × magnetic-disturbance rejection (off, or on with mag_norm_th).  Selection by mean total RMSE under the
  issue's robustness rule: only configurations with no trials.json group of the training trials more than 10 %
  worse than VQF are eligible (if none is, the one with the smallest worst-group ratio).  In LOTO a group with a
  single trial (tapping, vibration here) is absent from the training set of its own trial, so the rule cannot
  protect it there.
* ``smoother``: nmni_madgwick_smoother (``nmni_fusion.smoother``) over the grid gyr_advance × β; selection by
  mean 6D inclination RMSE, 6D total RMSE and 9D total RMSE on the training trials, and jointly (one default for
  both modes: the mean of a trial's 6D and 9D total RMSE), the joint selections scored on each metric.
* ``incl``: the offline smoother's inclination refinement (``nmni_fusion.smoother`` step 6) over incl_tau ×
  incl_advance × bias_tau, or off, on the fused passes of the shipped gyr_advance/β; selection by mean 6D
  inclination, 6D total and 9D total RMSE, unconstrained and constrained by offlineVQF per group (the smoother's
  peer), and jointly (6D inclination selected, the same selections scored on 9D total).
* ``lead``: the causal improved variants' ``output_lead`` (0 … 1 sample of the trial's rate, passed in seconds),
  Madgwick 6D and Mahony 9D.
* ``hardiron``: improved NMNI-Mahony/Madgwick 9D with the hard-iron tracker (``nmni_fusion.hardiron``) off, or on
  over mag_hard_iron_vert_th × mag_hard_iron_confirm_time, for mag_tau 12/16/20 s; selection by mean 9D total
  RMSE, unconstrained and constrained.
* ``mag``: improved NMNI-Madgwick/Mahony 9D with the magnetic-disturbance rejection (``nmni_fusion.magdist``)
  over mag_tau × mag_norm_th × mag_current_tau, plus rejection off; selection by mean 9D total RMSE.
* ``clean``: improved NMNI-Mahony/Madgwick 9D with the clean-field heading gain (``mag_tau_clean`` ×
  ``mag_clean_band`` × ``mag_clean_time``, mag_tau 20 s) or without it (a single mag_tau 12/16/20 s); constrained
  and unconstrained selection by mean 9D total RMSE, and jointly constrained (Mahony's mean, both filters
  within the rule: the parameters are one default for both); and the offline smoother with mag_tau_clean
  0/12/16 s.

2-fold: trials sorted by name, fold A = even positions, B = odd; each trial is scored with the configuration
selected on the other fold.  Leave-one-trial-out (LOTO): each trial scored with the configuration selected on
the other 15.  Held-out figure = mean over all trials of those scores.  Per-group held-out (LOTO) figures are
printed next to VQF/offlineVQF for the same trials.  Data: BROAD (Laidig et al. 2021, CC BY 4.0).
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time

import numpy as np

import _results


def _select(a, idx, groups=None, peer=None, bound=1.10, also=None):
    """Index of the configuration with the lowest mean over the trials ``idx``.  With ``groups`` (list of
    trial-index arrays) and ``peer`` (per-trial peer figures): only configurations whose every group (restricted to
    ``idx``) is within ``bound`` x the peer's figure are eligible; if none is, the one with the smallest worst-group
    ratio.  ``also``: a second filter's figures for the same configurations (same shape as ``a``) that must meet
    the same rule (a default shared by two filters)."""
    if groups is None:
        return int(np.argmin(a[:, idx].mean(1)))
    sel = set(int(i) for i in idx)
    worst = np.zeros(a.shape[0])
    for g in groups:
        gi = [i for i in g if i in sel]
        if gi:
            for b in (a,) if also is None else (a, also):
                worst = np.maximum(worst, b[:, gi].mean(1) / np.mean(peer[gi]))
    ok = worst <= bound
    if not ok.any():
        return int(np.argmin(worst))
    m = np.where(ok, a[:, idx].mean(1), np.inf)
    return int(np.argmin(m))


def cv(per: dict, groups=None, peer=None, also: dict | None = None) -> dict:
    """In-sample, 2-fold and leave-one-trial-out selection (see the module docstring); with ``groups``/``peer`` the
    selection is constrained (:func:`_select`: no training group more than 10 % worse than the peer); ``also``
    (a second filter's figures, same keys) must meet the same constraint (joint selection of a shared default)."""
    cfgs = list(per)
    a = np.array([per[c] for c in cfgs], dtype=float)
    n = a.shape[1]
    peer = None if peer is None else np.asarray(peer, dtype=float)
    b = None if also is None else np.array([also[c] for c in cfgs], dtype=float)

    ins = _select(a, np.arange(n), groups, peer, also=b)
    folds = [np.arange(0, n, 2), np.arange(1, n, 2)]
    ho2 = np.empty(n)
    sel2 = []
    for i, tr in enumerate(folds):
        c = _select(a, tr, groups, peer, also=b)
        ho2[folds[1 - i]] = a[c, folds[1 - i]]
        sel2.append(cfgs[c])
    ho1 = np.empty(n)
    sel1 = []
    for j in range(n):
        m = np.ones(n, bool)
        m[j] = False
        c = _select(a, np.nonzero(m)[0], groups, peer, also=b)
        ho1[j] = a[c, j]
        sel1.append(cfgs[c])
    return {
        "in_sample": (cfgs[ins], float(a[ins].mean())),
        "two_fold": (float(ho2.mean()), sel2),
        "loto": (float(ho1.mean()), sel1),
        "loto_per_trial": ho1,
    }


def main(argv=None) -> int:
    from ptu_reference.evaluation import peers
    from ptu_reference.evaluation.broad import default_data_dir, load_groups, load_trials, trial_metrics
    from nmni_fusion.batch import estimate

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=default_data_dir())
    ap.add_argument("--part", default="causal,smoother,lead")
    _results.add_options(ap)
    ns = ap.parse_args(argv)
    try:
        trials = load_trials(ns.data)
    except ValueError as e:
        print(f"bench_smoother_cv: error: {e}", file=sys.stderr)
        return 2
    if ns.smoke:  # two trials, 30 s each, one part: only checks that the study runs
        trials = [t.head(30.0) for t in trials[:2]]
        ns.part = "lead"
    order, _ = load_groups(ns.data)
    names = [t.name for t in trials]
    t0 = time.time()

    peer = {}
    for p, f in (("vqf", peers.run_vqf), ("vqf_offline", peers.run_vqf_offline)):
        for mode in ("6d", "9d"):
            ms = [trial_metrics(f(t.gyr, t.acc, t.mag if mode == "9d" else None, t.rate), t, mode) for t in trials]
            peer[(p, mode)] = ms

    def groups_table(title, held, metric, mode):
        print(f"\n{title}\n\n| group | trials | held-out (LOTO) | VQF | offlineVQF |\n|---|---:|---:|---:|---:|")
        for g in order:
            idx = [i for i, t in enumerate(trials) if g in t.groups]
            if not idx:
                continue
            v = np.mean([peer[("vqf", mode)][i][metric] for i in idx])
            o = np.mean([peer[("vqf_offline", mode)][i][metric] for i in idx])
            print(f"| {g} | {len(idx)} | {np.mean(held[idx]):.3f} | {v:.3f} | {o:.3f} |")

    out = {}

    def report(label, per, metric, mode, constrained=False, also=None, rule_peer="vqf", groups=None, key=None):
        """CV table of ``per`` (see :func:`cv`); ``groups``: also the per-group table of the LOTO held-out figures
        under this title; ``key``: record the LOTO held-out mean in the summary JSON."""
        gidx = [[i for i, t in enumerate(trials) if g in t.groups] for g in order] if constrained else None
        r = cv(per, gidx, [m[metric] for m in peer[(rule_peer, mode)]] if constrained else None, also=also)
        v = np.mean([m[metric] for m in peer[("vqf", mode)]])
        o = np.mean([m[metric] for m in peer[("vqf_offline", mode)]])
        print(f"\n### {label}: {mode} {metric}\n")
        print("| selection | figure [°] | selected |\n|---|---:|---|")
        print(f"| in-sample | {r['in_sample'][1]:.3f} | {r['in_sample'][0]} |")
        print(f"| 2-fold held-out | {r['two_fold'][0]:.3f} | {' / '.join(r['two_fold'][1])} |")
        picks = r["loto"][1]  # by count, ties in fold order (a set's order changes with PYTHONHASHSEED)
        sel = sorted(set(picks), key=lambda c: (-picks.count(c), picks.index(c)))
        counts = ", ".join(f"{c} ({picks.count(c)}x)" for c in sel)
        print(f"| LOTO held-out | {r['loto'][0]:.3f} | {counts} |")
        print(f"| VQF (same run) | {v:.3f} | |\n| offlineVQF (same run) | {o:.3f} | |")
        if groups:
            groups_table(groups, r["loto_per_trial"], metric, mode)
        if key:
            out[key] = r["loto"][0]
        return r

    def means_table(cols):
        """``{column title: {configuration: per-trial figures}}`` (the same configurations): their means."""
        print("\n| configuration | " + " | ".join(cols) + " |\n|---|" + "---:|" * len(cols))
        for c in next(iter(cols.values())):
            print(f"| {c} | " + " | ".join(f"{np.mean(v[c]):.3f}" for v in cols.values()) + " |")

    parts = [p.strip() for p in ns.part.split(",") if p.strip()]
    if "smoother" in parts:
        kw = dict(algorithm="madgwick", nmni=True, variant="improved", offline=True)
        grid = list(itertools.product((0.0, 0.25, 0.5, 0.75, 1.0, 1.25), (0.02, 0.05, 0.1)))
        res = {}
        for a, b in grid:
            cfg = f"gyr_advance={a:g}, beta={b:g}"
            for mode in ("6d", "9d"):
                res[(cfg, mode)] = [
                    trial_metrics(
                        estimate(t.gyr, t.acc, t.mag if mode == "9d" else None, t.rate, gyr_advance=a, beta=b, **kw),
                        t,
                        mode,
                    )
                    for t in trials
                ]
        print(f"## smoother CV ({len(grid)} configurations, {len(trials)} trials)")
        for mode, metric in (("6d", "inclination_rmse_deg"), ("6d", "total_rmse_deg"), ("9d", "total_rmse_deg")):
            per = {c: [m[metric] for m in res[(c, md)]] for (c, md) in res if md == mode}
            report(
                "nmni_madgwick_smoother",
                per,
                metric,
                mode,
                groups=f"per group, {mode} {metric}",
                key=f"smoother/{mode}/{metric}",
            )
        # SmootherParams and the variant's β are one default for 6D and 9D: the mean of the two total RMSEs of a
        # trial (with the inclination refinement the passes set the heading; 6D inclination hardly depends on them)
        joint = {
            c: [0.5 * (a6["total_rmse_deg"] + a9["total_rmse_deg"]) for a6, a9 in zip(res[(c, "6d")], res[(c, "9d")])]
            for (c, md) in res
            if md == "6d"
        }
        r = report("nmni_madgwick_smoother, joint (mean of 6D and 9D total per trial)", joint, "total_rmse_deg", "6d")
        for mode, metric in (("6d", "inclination_rmse_deg"), ("6d", "total_rmse_deg"), ("9d", "total_rmse_deg")):
            ho = np.array([[m[metric] for m in res[(c, mode)]][j] for j, c in enumerate(r["loto"][1])])
            print(f"\njoint selections scored on {mode} {metric} (LOTO): {ho.mean():.3f}")
            groups_table(f"per group, smoother {mode} {metric} (joint selection, LOTO)", ho, metric, mode)
            out[f"smoother/joint/{mode}/{metric}"] = float(ho.mean())
        means_table(
            {
                title: {c: [m[metric] for m in res[(c, mode)]] for c in joint}
                for title, mode, metric in (
                    ("6D inclination", "6d", "inclination_rmse_deg"),
                    ("6D total", "6d", "total_rmse_deg"),
                    ("9D total", "9d", "total_rmse_deg"),
                )
            }
        )
    if "incl" in parts:
        # the smoother's inclination refinement (step 6): the passes (shipped gyr_advance, beta) once per trial,
        # then incl_tau × incl_advance × bias_tau on their fused estimate (incl_tau 0 = the fused passes)
        from nmni_fusion.smoother import refine_inclination, smooth_full

        grid = [(0.0, 0.75, 30.0)] + list(
            itertools.product((2.0, 3.0, 4.0, 6.0), (0.5, 0.75, 1.0), (10.0, 30.0, 100.0))
        )
        res = {}
        for mode in ("6d", "9d"):
            for t in trials:
                full = smooth_full(
                    t.gyr,
                    t.acc,
                    t.mag if mode == "9d" else None,
                    t.rate,
                    "madgwick",
                    True,
                    variant="improved",
                    beta=0.02,
                    incl_tau=0.0,
                )
                for it, ia, bt in grid:
                    cfg = (
                        "off (fused passes)" if it == 0.0 else f"incl_tau={it:g}, incl_advance={ia:g}, bias_tau={bt:g}"
                    )
                    q = refine_inclination(
                        t.gyr, t.acc, full["q_fused"], t.rate, incl_tau=it, incl_advance=ia, bias_tau=bt
                    )
                    res.setdefault((cfg, mode), []).append(trial_metrics(q, t, mode))
        print(f"\n## smoother inclination refinement CV ({len(grid)} configurations, {len(trials)} trials)")
        per = {}
        for mode, metric in (("6d", "inclination_rmse_deg"), ("6d", "total_rmse_deg"), ("9d", "total_rmse_deg")):
            per[(mode, metric)] = {c: [m[metric] for m in res[(c, md)]] for (c, md) in res if md == mode}
            for constrained in (False, True):
                tag = "constrained by offlineVQF" if constrained else "unconstrained"
                report(
                    f"nmni_madgwick_smoother, inclination refinement ({tag})",
                    per[(mode, metric)],
                    metric,
                    mode,
                    constrained=constrained,
                    rule_peer="vqf_offline",
                    groups=f"per group, smoother {mode} {metric} (refinement CV, {tag})",
                    key=f"incl/{mode}/{metric}/{'constrained' if constrained else 'unconstrained'}",
                )
        # SmootherParams is one default for both modes: the 6D-inclination selection (constrained by offlineVQF)
        # scored on 9D total too
        r = report(
            "nmni_madgwick_smoother, inclination refinement (6D inclination selection, constrained by offlineVQF)",
            per[("6d", "inclination_rmse_deg")],
            "inclination_rmse_deg",
            "6d",
            constrained=True,
            rule_peer="vqf_offline",
        )
        out["incl/joint/6d"] = r["loto"][0]
        ho = np.array([per[("9d", "total_rmse_deg")][c][j] for j, c in enumerate(r["loto"][1])])
        print(f"\n9D total with the 6D-selected settings (LOTO): {ho.mean():.3f}")
        groups_table("per group, smoother 9d total (the 6D-selected settings, LOTO)", ho, "total_rmse_deg", "9d")
        out["incl/joint/9d"] = float(ho.mean())
        means_table(
            {
                "6D inclination": per[("6d", "inclination_rmse_deg")],
                "6D total": per[("6d", "total_rmse_deg")],
                "9D total": per[("9d", "total_rmse_deg")],
            }
        )
    if "lead" in parts:
        print("\n## output lead CV (improved variants, causal)")
        for alg, base, mode, metrics in (
            ("madgwick", dict(beta=0.02), "6d", ("total_rmse_deg", "inclination_rmse_deg")),
            ("mahony", {}, "9d", ("total_rmse_deg",)),
        ):
            res = {
                f"output_lead={k:g} samples": [
                    trial_metrics(
                        estimate(
                            t.gyr,
                            t.acc,
                            t.mag if mode == "9d" else None,
                            t.rate,
                            algorithm=alg,
                            nmni=True,
                            variant="improved",
                            output_lead=k / t.rate,
                            **base,
                        ),
                        t,
                        mode,
                    )
                    for t in trials
                ]
                for k in (0.0, 0.25, 0.5, 0.75, 1.0)
            }
            for metric in metrics:
                report(
                    f"improved NMNI-{alg} {mode} output lead",
                    {c: [m[metric] for m in v] for c, v in res.items()},
                    metric,
                    mode,
                    groups=f"per group, {alg} {mode} {metric}",
                    key=f"lead/{alg}/{mode}/{metric}",
                )
    if "causal" in parts:
        # the causal improved defaults, constrained selection: the lowest mean total RMSE among the configurations
        # whose every trials.json group of the training trials is within 1.10 x VQF (the robustness rule)
        print("\n## causal improved defaults (constrained CV: no training group > 1.10 x VQF)")
        per6 = {}
        for mbt, conf in itertools.product((75.0, 150.0, 300.0), (1, 2, 3)):
            cfg = f"motion_bias_tau={mbt:g}, motion_confirm_samples={conf}"
            ms = [
                trial_metrics(
                    estimate(
                        t.gyr,
                        t.acc,
                        None,
                        t.rate,
                        algorithm="madgwick",
                        nmni=True,
                        variant="improved",
                        beta=0.02,
                        motion_bias_tau=mbt,
                        motion_confirm_samples=conf,
                    ),
                    t,
                    "6d",
                )
                for t in trials
            ]
            per6[cfg] = ms
        for metric in ("total_rmse_deg", "inclination_rmse_deg", "rest_drift_deg_per_min"):
            report(
                "improved NMNI-madgwick 6D",
                {c: [m[metric] for m in v] for c, v in per6.items()},
                metric,
                "6d",
                constrained=(metric == "total_rmse_deg"),
                groups=f"per group, madgwick 6d {metric}",
                key=f"causal/madgwick/6d/{metric}",
            )
        per9 = {}
        for tau in (12.0, 14.0, 16.0, 20.0):
            per9[f"rejection off, mag_tau={tau:g}"] = [
                trial_metrics(
                    estimate(
                        t.gyr,
                        t.acc,
                        t.mag,
                        t.rate,
                        algorithm="mahony",
                        nmni=True,
                        variant="improved",
                        mag_tau=tau,
                        mag_dist_rejection=False,
                    ),
                    t,
                    "9d",
                )["total_rmse_deg"]
                for t in trials
            ]
            for nth in (0.1, 0.15, 0.2):
                per9[f"rejection on, mag_tau={tau:g}, norm_th={nth:g}"] = [
                    trial_metrics(
                        estimate(
                            t.gyr,
                            t.acc,
                            t.mag,
                            t.rate,
                            algorithm="mahony",
                            nmni=True,
                            variant="improved",
                            mag_tau=tau,
                            mag_dist_rejection=True,
                            mag_norm_th=nth,
                        ),
                        t,
                        "9d",
                    )["total_rmse_deg"]
                    for t in trials
                ]
        report(
            "improved NMNI-mahony 9D",
            per9,
            "total_rmse_deg",
            "9d",
            constrained=True,
            groups="per group, mahony 9d total_rmse_deg",
            key="causal/mahony/9d/total_rmse_deg",
        )
        report(
            "improved NMNI-mahony 9D (unconstrained selection, for comparison)",
            per9,
            "total_rmse_deg",
            "9d",
            groups="per group, mahony 9d total_rmse_deg (unconstrained)",
            key="causal/mahony/9d/total_rmse_deg/unconstrained",
        )
        off = {c: v for c, v in per9.items() if c.startswith("rejection off")}
        report(
            "improved NMNI-mahony 9D, rejection off (for comparison)",
            off,
            "total_rmse_deg",
            "9d",
            groups="per group, mahony 9d total_rmse_deg (rejection off)",
            key="causal/mahony/9d/total_rmse_deg/rejection_off",
        )
    if "hardiron" in parts:
        # the hard-iron tracker (nmni_fusion.hardiron): off vs on over its two band/confirmation settings, for
        # the heading time constants the causal part considers
        print("\n## hard-iron tracking CV (9D total RMSE)")
        for alg, base in (("mahony", {}), ("madgwick", dict(beta=0.02))):
            per = {}
            for tau in (12.0, 16.0, 20.0):
                per[f"off, mag_tau={tau:g}"] = [
                    trial_metrics(
                        estimate(
                            t.gyr,
                            t.acc,
                            t.mag,
                            t.rate,
                            algorithm=alg,
                            nmni=True,
                            variant="improved",
                            mag_tau=tau,
                            mag_hard_iron=False,
                            **base,
                        ),
                        t,
                        "9d",
                    )["total_rmse_deg"]
                    for t in trials
                ]
                for vth, ct in itertools.product((0.07, 0.09, 0.12), (1.0, 2.0)):
                    per[f"on, mag_tau={tau:g}, vert_th={vth:g}, confirm={ct:g}"] = [
                        trial_metrics(
                            estimate(
                                t.gyr,
                                t.acc,
                                t.mag,
                                t.rate,
                                algorithm=alg,
                                nmni=True,
                                variant="improved",
                                mag_tau=tau,
                                mag_hard_iron=True,
                                mag_hard_iron_vert_th=vth,
                                mag_hard_iron_confirm_time=ct,
                                **base,
                            ),
                            t,
                            "9d",
                        )["total_rmse_deg"]
                        for t in trials
                    ]
            report(
                f"improved NMNI-{alg} 9D, hard-iron tracking",
                per,
                "total_rmse_deg",
                "9d",
                groups=f"per group, {alg} 9d total (hard-iron CV)",
                key=f"hardiron/{alg}",
            )
            report(
                f"improved NMNI-{alg} 9D, hard-iron tracking (constrained)",
                per,
                "total_rmse_deg",
                "9d",
                constrained=True,
                groups=f"per group, {alg} 9d total (hard-iron CV, constrained)",
                key=f"hardiron/{alg}/constrained",
            )
            # every configuration's in-sample mean, for the record
            means_table({"mean 9D total [°]": per})
    if "mag" in parts:
        print("\n## magnetic-disturbance rejection CV (9D total RMSE)")
        for alg, base in (("madgwick", dict(beta=0.02)), ("mahony", {})):
            per = {}
            for tau in (9.0, 20.0):
                per[f"off, mag_tau={tau:g}"] = [
                    trial_metrics(
                        estimate(
                            t.gyr,
                            t.acc,
                            t.mag,
                            t.rate,
                            algorithm=alg,
                            nmni=True,
                            variant="improved",
                            mag_tau=tau,
                            mag_dist_rejection=False,
                            **base,
                        ),
                        t,
                        "9d",
                    )["total_rmse_deg"]
                    for t in trials
                ]
                for nth, ct in itertools.product((0.1, 0.2), (0.0, 0.05)):
                    per[f"on, mag_tau={tau:g}, norm_th={nth:g}, current_tau={ct:g}"] = [
                        trial_metrics(
                            estimate(
                                t.gyr,
                                t.acc,
                                t.mag,
                                t.rate,
                                algorithm=alg,
                                nmni=True,
                                variant="improved",
                                mag_tau=tau,
                                mag_dist_rejection=True,
                                mag_norm_th=nth,
                                mag_current_tau=ct,
                                **base,
                            ),
                            t,
                            "9d",
                        )["total_rmse_deg"]
                        for t in trials
                    ]
            report(
                f"improved NMNI-{alg} 9D + rejection",
                per,
                "total_rmse_deg",
                "9d",
                groups=f"per group, {alg} 9d total",
                key=f"mag/{alg}",
            )
    if "clean" in parts:
        # the clean-field heading gain: mag_tau (disturbed or recently disturbed field) stays at 20 s; a field that
        # has stayed clean is followed at mag_tau_clean.  "off" rows are the single mag_tau of before.
        print("\n## clean-field heading gain CV (9D total RMSE)")
        both = {}
        for alg, base in (("mahony", {}), ("madgwick", dict(beta=0.02))):
            per = both[alg] = {}

            def run9(**kw):
                return [
                    trial_metrics(
                        estimate(
                            t.gyr, t.acc, t.mag, t.rate, algorithm=alg, nmni=True, variant="improved", **base, **kw
                        ),
                        t,
                        "9d",
                    )["total_rmse_deg"]
                    for t in trials
                ]

            for tau in (12.0, 16.0, 20.0):
                per[f"off, mag_tau={tau:g}"] = run9(mag_tau=tau, mag_tau_clean=0.0)
            for tc, bf, ct in itertools.product((8.0, 9.0, 10.0, 12.0, 14.0), (0.5, 0.7, 1.0), (30.0, 120.0)):
                per[f"mag_tau_clean={tc:g}, band={bf:g}, clean_time={ct:g}"] = run9(
                    mag_tau=20.0, mag_tau_clean=tc, mag_clean_band=bf, mag_clean_time=ct
                )
            for constrained in (True, False):
                tag = "constrained" if constrained else "unconstrained"
                report(
                    f"improved NMNI-{alg} 9D, clean-field gain ({tag})",
                    per,
                    "total_rmse_deg",
                    "9d",
                    constrained=constrained,
                    groups=f"per group, {alg} 9d total (clean-field CV, {tag})",
                    key=f"clean/{alg}/{tag}",
                )
            means_table({"mean 9D total [°]": per})
        # ImprovedParams is one default for both filters: Mahony's mean (the 9D recommendation) under the rule
        # for both (no training group of either filter more than 10 % worse than VQF)
        r = report(
            "improved NMNI-mahony 9D, clean-field gain (jointly constrained: Mahony and Madgwick within the rule)",
            both["mahony"],
            "total_rmse_deg",
            "9d",
            constrained=True,
            also=both["madgwick"],
            groups="per group, mahony 9d total (clean-field CV, jointly constrained)",
            key="clean/mahony/joint",
        )
        # the same per-fold selections applied to Madgwick (the shared default serves both filters)
        ins = r["in_sample"][0]
        ho = np.array([both["madgwick"][c][j] for j, c in enumerate(r["loto"][1])])
        print(
            f"\nmadgwick 9D with the jointly selected settings: in-sample ({ins}) "
            f"{np.mean(both['madgwick'][ins]):.3f}, LOTO held-out {ho.mean():.3f}"
        )
        groups_table("per group, madgwick 9d total (the jointly selected settings, LOTO)", ho, "total_rmse_deg", "9d")
        out["clean/madgwick/joint"] = float(ho.mean())
        # the offline smoother (two passes of the improved Madgwick): the clean-field gain off / on
        per = {
            f"mag_tau_clean={tc:g}": [
                trial_metrics(
                    estimate(
                        t.gyr,
                        t.acc,
                        t.mag,
                        t.rate,
                        algorithm="madgwick",
                        nmni=True,
                        variant="improved",
                        offline=True,
                        beta=0.02,
                        mag_tau_clean=tc,
                    ),
                    t,
                    "9d",
                )["total_rmse_deg"]
                for t in trials
            ]
            for tc in (0.0, 12.0, 16.0)
        }
        report(
            "nmni_madgwick_smoother 9D, clean-field gain",
            per,
            "total_rmse_deg",
            "9d",
            groups="per group, smoother 9d total (clean-field CV)",
            key="clean/smoother",
        )
    print(f"\n{len(names)} trials, {time.time() - t0:.0f} s")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
