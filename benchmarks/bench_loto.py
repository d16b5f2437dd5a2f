"""Accuracy on trials the settings were not chosen on: the leave-one-trial-out (LOTO) estimate on BROAD, against VQF
on the same trials in the same run (writes benchmarks/results/loto.json).

    .venv/bin/python benchmarks/bench_loto.py [--data DIR] [--json benchmarks/results/loto.json] [--smoke]

The shipped settings (``nmni_fusion.params.RECOMMENDED``: improved NMNI-Madgwick, β 0.1; improved NMNI-Mahony,
thesis Kp/Ki) were chosen among neighbouring values, partly on BROAD.  Their figure on BROAD is therefore an
in-sample figure.  This benchmark measures what a trial that took no part in the choice would see: every
configuration of :func:`configs` (the shipped values and their neighbours, :data:`SPREAD`: the gain, the
strapdown-frame acc low-pass τ and, in 9D, the heading time constant) runs on every trial; for each trial, the configuration with the lowest mean
figure on the other 15 is selected and scored on the held-out trial.  The LOTO figure is the mean of those held-out
scores; its ratio to VQF's mean (defaults, the same trials) is the estimate of the ratio on data you do not have.
Figures: 6D total RMSE (constant heading offset removed) and 9D total RMSE.  Data: BROAD (Laidig et al. 2021,
CC BY 4.0).

The headline figures use the neutral defaults (no output lead).  Beside them, labelled, the same estimate under the
sensor profile of BROAD's IMU (``nmni_fusion.profiles``, ``broad``): its causal output lead is chosen in each fold
too, among :data:`PROFILE_LEADS` (samples at the trial's rate; 0 is the neutral default), jointly with the gains,
so the profile's value is cross-validated rather than taken from all 16 trials.
"""

from __future__ import annotations

import itertools
import time

import numpy as np

import _results

#: each tuned setting: the shipped value and its neighbours (x 2/3 and x 3/2, the gains x 1/2 and x 2)
SPREAD = {
    "beta": (0.5, 1.0, 2.0),
    "kp": (0.5, 1.0, 2.0),
    "acc_lowpass_tau": (2 / 3, 1.0, 1.5),
    "mag_tau": (0.5, 1.0, 2.0),
}


def shipped() -> dict[str, dict]:
    """The shipped values of the tuned settings, from their one source (params.RECOMMENDED and the specs)."""
    from nmni_fusion.params import RECOMMENDED, ImprovedParams, MahonyParams

    imp = ImprovedParams()
    common = dict(acc_lowpass_tau=imp.acc_lowpass_tau, mag_tau=imp.mag_tau)
    return {
        "nmni_madgwick_improved": dict(beta=RECOMMENDED["beta"], **common),
        "nmni_mahony_improved": dict(kp=_variant_kw("nmni_mahony_improved").get("kp", MahonyParams().kp), **common),
    }


def _variant_kw(name: str) -> dict:
    from nmni_fusion.batch import variant_kwargs

    return variant_kwargs(name)


#: the sensor profile whose timing is cross-validated beside the neutral defaults, and its output-lead candidates
#: (samples at the trial's rate; 0 = the neutral default, whose runs are reused)
PROFILE = "broad"
PROFILE_LEADS = (0.0, 0.25, 0.5, 0.75, 1.0)

#: filter -> fixed keyword arguments
FIXED = {
    "nmni_madgwick_improved": dict(algorithm="madgwick", nmni=True, variant="improved"),
    "nmni_mahony_improved": dict(algorithm="mahony", nmni=True, variant="improved"),
}
FIGURE = {"6d": "total_rmse_deg", "9d": "total_rmse_deg"}


def configs(name: str, mode: str, smoke: bool = False) -> list[dict]:
    """Every combination of the tuned settings' candidates (9D also mag_tau); a smoke run takes two."""
    ship = shipped()[name]
    names = [k for k in ship if mode == "9d" or k != "mag_tau"]
    grid = {k: tuple(round(ship[k] * f, 6) for f in SPREAD[k]) for k in names}
    if smoke:
        grid = {k: v[:2] if i == 0 else v[1:2] for i, (k, v) in enumerate(grid.items())}
    return [dict(zip(names, vals)) for vals in itertools.product(*(grid[k] for k in names))]


def loto(table: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """``table[c, t]`` = figure of configuration c on trial t: per trial, the held-out score of the configuration
    with the lowest mean on the other trials, and that configuration's index."""
    n = table.shape[1]
    held, picks = np.empty(n), []
    for t in range(n):
        others = [u for u in range(n) if u != t]
        c = int(np.argmin(table[:, others].mean(axis=1)))
        held[t] = table[c, t]
        picks.append(c)
    return held, picks


def main(argv=None) -> int:
    a = _results.broad_args(__doc__, argv)
    trials = _results.broad_trials(a, "bench_loto", 3, 8.0)
    if trials is None:
        return 0
    from nmni_fusion.batch import estimate
    from nmni_fusion.profiles import PROFILES
    from ptu_reference.evaluation import broad, peers

    t0 = time.perf_counter()
    figures: dict = {}
    for mode in ("6d", "9d"):
        metric = FIGURE[mode]

        def mag(t):
            return t.mag if mode == "9d" else None

        vqf = np.array(
            [broad.trial_metrics(peers.run_vqf(t.gyr, t.acc, mag(t), t.rate), t, mode)[metric] for t in trials]
        )
        for name, fixed in FIXED.items():
            cfgs = configs(name, mode, a.smoke)

            def run(cfgs, lead=0.0):
                return [
                    [
                        broad.trial_metrics(
                            estimate(
                                t.gyr,
                                t.acc,
                                mag(t),
                                t.rate,
                                **fixed,
                                **kw,
                                **({"output_lead": lead / t.rate} if lead else {}),
                            ),
                            t,
                            mode,
                        )[metric]
                        for t in trials
                    ]
                    for kw in cfgs
                ]

            table = np.array(run(cfgs))
            ship = {k: v for k, v in shipped()[name].items() if k in cfgs[0]}
            figures.setdefault(mode, {})[name] = _row(name, mode, table, cfgs, ship, vqf)
            # the same under the sensor profile, its output lead chosen per fold among PROFILE_LEADS
            leads = PROFILE_LEADS[::3] if a.smoke else PROFILE_LEADS
            pcfgs = [dict(kw, lead_samples=lead) for lead in leads for kw in cfgs]
            ptable = np.vstack([table if lead == 0.0 else np.array(run(cfgs, lead)) for lead in leads])
            pship = dict(ship, lead_samples=PROFILES[PROFILE].causal["output_lead"])
            figures.setdefault(f"{mode}_profile_{PROFILE}", {})[name] = _row(name, mode, ptable, pcfgs, pship, vqf)
    seconds = round(time.perf_counter() - t0, 1)
    print(f"{len(trials)} trials, {seconds} s")
    _results.write(
        a,
        "bench_loto.py",
        figures,
        trials=[t.name for t in trials],
        spread=SPREAD,
        shipped=shipped(),
        fixed=FIXED,
        profile=PROFILE,
        profile_leads_samples=list(PROFILE_LEADS),
        vqf_version=_vqf_version(),
        seconds=seconds,
    )
    return 0


def _row(name, mode, table, cfgs, ship, vqf) -> dict:
    """One result row: the LOTO estimate of ``table`` (configurations x trials), the shipped configuration's
    in-sample figure, and which configuration each fold picked; printed as one line."""
    held, picks = loto(table)
    i_ship = cfgs.index(ship) if ship in cfgs else None
    row = {
        "configurations": len(cfgs),
        "loto_deg": float(held.mean()),
        "loto_ratio_to_vqf": float(held.mean() / vqf.mean()),
        "vqf_deg": float(vqf.mean()),
        "shipped_deg": None if i_ship is None else float(table[i_ship].mean()),
        "shipped_ratio_to_vqf": None if i_ship is None else float(table[i_ship].mean() / vqf.mean()),
        "picks": {", ".join(f"{k}={v:g}" for k, v in cfgs[c].items()): picks.count(c) for c in sorted(set(picks))},
    }
    label = mode if "lead_samples" not in cfgs[0] else f"{mode} profile {PROFILE}"
    print(
        f"{label} {name}: LOTO {row['loto_deg']:.3f} deg = {row['loto_ratio_to_vqf']:.3f} x VQF "
        f"({row['vqf_deg']:.3f}); shipped settings in-sample "
        + ("-" if i_ship is None else f"{row['shipped_deg']:.3f} = {row['shipped_ratio_to_vqf']:.3f} x VQF")
        + f"; {len(cfgs)} configurations; picks: {row['picks']}"
    )
    return row


def _vqf_version() -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("vqf")
    except PackageNotFoundError:
        return None


if __name__ == "__main__":
    raise SystemExit(main())
