"""The shipped filters on BROAD under each sensor profile (nmni_fusion.profiles), with VQF and offlineVQF in the same
run (writes benchmarks/results/profiles.json; the README lists these figures beside the neutral headline).

    .venv/bin/python benchmarks/bench_profiles.py [--data DIR] [--json benchmarks/results/profiles.json] [--smoke]

A profile carries one sensor's time alignment of gyro and accelerometer (the improved variants' ``output_lead``, the
smoother's ``gyr_advance`` / ``incl_advance``).  The headline figures use ``neutral`` (no alignment: what a sensor
nobody has measured gets); ``broad`` is BROAD's own IMU, measured on this data, so its figures are in-sample.
Figures: the mean over the trials of 6D total, 6D inclination and 9D total RMSE.  Data: BROAD (Laidig et al.
2021, CC BY 4.0).
"""

from __future__ import annotations

import time

import numpy as np

import _results

#: the filters and the profile kind their settings come from
FILTERS = {
    "nmni_madgwick_improved": ("causal", False),
    "nmni_mahony_improved": ("causal", False),
    "nmni_madgwick_smoother": ("smoother", True),
}
PROFILES_RUN = ("neutral", "broad")


def main(argv=None) -> int:
    a = _results.broad_args(__doc__, argv)
    trials = _results.broad_trials(a, "bench_profiles", 2, 6.0)
    if trials is None:
        return 0
    from nmni_fusion.batch import estimate, variant_kwargs
    from nmni_fusion.profiles import profile_params
    from ptu_reference.evaluation import broad, peers

    t0 = time.perf_counter()

    def mean(fn, mode, metric):
        return float(
            np.mean([broad.trial_metrics(fn(t, t.mag if mode == "9d" else None), t, mode)[metric] for t in trials])
        )

    figs = {
        "6d_total": ("6d", "total_rmse_deg"),
        "6d_incl": ("6d", "inclination_rmse_deg"),
        "9d_total": ("9d", "total_rmse_deg"),
    }
    peers_out = {}
    for peer, fn in (("vqf", peers.run_vqf), ("vqf_offline", peers.run_vqf_offline)):
        peers_out[peer] = {f: mean(lambda t, m, fn=fn: fn(t.gyr, t.acc, m, t.rate), *mm) for f, mm in figs.items()}
    rows = {}
    for name, (kind, offline) in FILTERS.items():
        peer = "vqf_offline" if offline else "vqf"
        for prof in PROFILES_RUN:

            def run(t, m, name=name, prof=prof, kind=kind):
                return estimate(t.gyr, t.acc, m, t.rate, **variant_kwargs(name), **profile_params(prof, t.rate, kind))

            r = {f: mean(run, *mm) for f, mm in figs.items()}
            rows[f"{name}@{prof}"] = {
                "filter": name,
                "profile": prof,
                "peer": peer,
                **r,
                **{f"{f}_ratio": r[f] / peers_out[peer][f] for f in figs},
            }
            print(
                f"{name} profile {prof}: "
                + ", ".join(f"{f} {r[f]:.3f} ({r[f] / peers_out[peer][f]:.2f} x {peer})" for f in figs)
            )
    seconds = round(time.perf_counter() - t0, 1)
    print(f"{len(trials)} trials, {seconds} s")
    _results.write(
        a,
        "bench_profiles.py",
        {"rows": rows, "peers": peers_out},
        trials=[t.name for t in trials],
        profiles={p: {k: profile_params(p, 1000.0 / 3.5, k) for k in ("causal", "smoother")} for p in PROFILES_RUN},
        seconds=seconds,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
