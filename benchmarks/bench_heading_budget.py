"""Where the 6D error on BROAD comes from: the heading that the gyro alone allows, against VQF and the improved
variants in the same run (writes benchmarks/results/heading_budget.json).

    .venv/bin/python benchmarks/bench_heading_budget.py [--data DIR] [--json benchmarks/results/heading_budget.json]
        [--smoke]

In 6D nothing observes the heading, so its error is what the gyro integrates.  This benchmark measures how much of
the 6D total RMSE that is, per trial:

* ``vqf`` and the two improved variants (neutral defaults, as in broad.json): 6D total, heading and inclination RMSE;
* ``integration``: strapdown integration of the gyro from the reference's first valid orientation (the orientation
  at sample k takes in the rate of sample k, as a filter's output does), with the bias
  known as well as the data allow (the mean gyro over the first rest, 0.3 s in from each end) and the rate set to
  zero wherever BROAD's ``movement`` flag says rest.  Its heading RMSE (same metric, constant offset removed) is the
  heading error of a filter whose bias is exact and constant;
* ``rest_bias_change``: the largest per-axis change of the mean gyro between the first and the last rest (°/s), so
  that the bias can be seen to be constant within a trial;
* ``scale_calibration``: a common per-axis gyro scale correction ``ω / (1 + s)``, ``s`` on the grid :data:`SCALE_GRID`
  (% per axis), chosen for each trial on the other trials by VQF's mean 6D total RMSE and scored on the held-out
  trial (leave-one-trial-out), against VQF on the raw gyro.  It tells whether a fixed gyro calibration of BROAD's
  IMU would carry to trials it was not chosen on.

Data: BROAD (Laidig, Caruso, Cereatti and Seel, 2021, Data 6(7):72, CC BY 4.0).
"""

from __future__ import annotations

import itertools
import time

import numpy as np

import _results

#: per-axis gyro scale corrections tried (% of the reading); the grid's step and span
SCALE_STEP = 0.2
SCALE_SPAN = 3  # steps each side of 0
SCALE_GRID = tuple(SCALE_STEP * k for k in range(-SCALE_SPAN, SCALE_SPAN + 1))
FILTERS = ("nmni_madgwick_improved", "nmni_mahony_improved")
#: seconds trimmed at each end of a rest before its gyro mean is taken (the movement flag's edges)
REST_TRIM = 0.3


def rest_segments(movement: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` index ranges where ``movement`` is False."""
    rest = np.r_[0, (~np.asarray(movement, dtype=bool)).astype(np.int8), 0]
    d = np.diff(rest)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


def rest_mean(gyr: np.ndarray, seg: tuple[int, int], rate: float) -> np.ndarray | None:
    """Mean gyro over a rest segment without its first and last :data:`REST_TRIM` s (None if too short)."""
    k = int(round(REST_TRIM * rate))
    a, b = seg[0] + k, seg[1] - k
    if b - a < max(2, int(rate)):
        return None
    return gyr[a:b].mean(axis=0)


def rest_means(trial) -> list[np.ndarray]:
    """The gyro means (:func:`rest_mean`) of the trial's rests that are long enough, in time order."""
    means = (rest_mean(trial.gyr, s, trial.rate) for s in rest_segments(trial.movement))
    return [m for m in means if m is not None]


def integration_estimate(trial) -> tuple[np.ndarray, np.ndarray]:
    """Strapdown integration with the first rest's gyro mean as the bias, the rate zeroed at rest; returns the
    orientations and the bias used (rad/s)."""
    from imu_driver.common.quaternion import quat_integrate

    means = rest_means(trial)
    if not means:
        raise ValueError(f"{trial.name}: no rest of at least 1 s to take the bias from")
    bias = means[0]
    w = trial.gyr - bias
    w[~trial.movement] = 0.0
    valid = np.flatnonzero(np.all(np.isfinite(trial.quat), axis=1))
    if valid.size == 0:
        raise ValueError(f"{trial.name}: no valid reference orientation")
    i0 = int(valid[0])
    q = np.empty((trial.n, 4))
    # q[k] takes in the rate of sample k, as a filter's output at sample k does (quat_integrate's q[k] stops at k-1)
    q[i0:] = quat_integrate(trial.quat[i0], np.r_[w[i0 + 1 :], np.zeros((1, 3))], 1.0 / trial.rate)
    q[:i0] = q[i0]
    return q, bias


def rest_bias_change(trial) -> float:
    """Largest per-axis difference (°/s) between the gyro means of the first and the last rest (NaN if one rest)."""
    means = rest_means(trial)
    if len(means) < 2:
        return float("nan")
    return float(np.degrees(np.max(np.abs(means[-1] - means[0]))))


def _metrics(q, trial) -> dict:
    from ptu_reference.evaluation import broad

    m = broad.trial_metrics(q, trial, "6d")
    return {k: float(m[k]) for k in ("total_rmse_deg", "heading_rmse_deg", "inclination_rmse_deg")}


def main(argv=None) -> int:
    a = _results.broad_args(__doc__, argv)
    trials = _results.broad_trials(a, "bench_heading_budget", 2, 6.0)
    if trials is None:
        return 0
    from nmni_fusion.batch import estimate, variant_kwargs
    from ptu_reference.evaluation import peers

    grid = [(0.0, 0.0, 0.0)] if a.smoke else list(itertools.product(SCALE_GRID, repeat=3))
    t0 = time.perf_counter()
    per_trial = {}
    for t in trials:
        row = {"vqf": _metrics(peers.run_vqf(t.gyr, t.acc, None, t.rate), t)}
        for name in FILTERS:
            row[name] = _metrics(estimate(t.gyr, t.acc, None, t.rate, **variant_kwargs(name)), t)
        q_int, bias = integration_estimate(t)
        row["integration"] = _metrics(q_int, t)
        row["integration_bias_dps"] = [float(v) for v in np.degrees(bias)]
        change = rest_bias_change(t)
        row["rest_bias_change_dps"] = change if np.isfinite(change) else None  # None: one rest only
        per_trial[t.name] = row
        print(
            f"{t.name}: 6D heading VQF {row['vqf']['heading_rmse_deg']:.2f}, integration "
            f"{row['integration']['heading_rmse_deg']:.2f}, improved Madgwick "
            f"{row['nmni_madgwick_improved']['heading_rmse_deg']:.2f} deg",
            flush=True,
        )
    # the scale calibration: VQF's 6D total of every trial at every grid point
    err = np.array(
        [
            [
                _metrics(peers.run_vqf(t.gyr / (1.0 + np.asarray(s) / 100.0), t.acc, None, t.rate), t)["total_rmse_deg"]
                for t in trials
            ]
            for s in grid
        ]
    )
    raw = int(grid.index((0.0, 0.0, 0.0)))
    loto, picks = [], []
    for k in range(len(trials)):
        others = [j for j in range(len(trials)) if j != k]
        sel = int(np.argmin(err[:, others].mean(axis=1))) if others else raw
        loto.append(float(err[sel, k]))
        picks.append([round(v, 3) for v in grid[sel]])
    best = int(np.argmin(err.mean(axis=1)))

    def mean(key, metric):
        return float(np.mean([r[key][metric] for r in per_trial.values()]))

    keys = ("vqf", *FILTERS, "integration")
    means = {k: {m: mean(k, m) for m in ("total_rmse_deg", "heading_rmse_deg", "inclination_rmse_deg")} for k in keys}
    changes = [r["rest_bias_change_dps"] for r in per_trial.values() if r["rest_bias_change_dps"] is not None]
    gap = [abs(r["vqf"]["heading_rmse_deg"] - r["integration"]["heading_rmse_deg"]) for r in per_trial.values()]
    scale = {
        "grid_percent": list(SCALE_GRID) if not a.smoke else [0.0],
        "vqf_raw_deg": float(err[raw].mean()),
        "in_sample_best_percent": [round(v, 3) for v in grid[best]],
        "in_sample_best_deg": float(err[best].mean()),
        "loto_deg": float(np.mean(loto)),
        "loto_ratio_to_raw": float(np.mean(loto) / err[raw].mean()),
        "picks_percent": dict(zip(per_trial, picks)),
    }
    seconds = round(time.perf_counter() - t0, 1)
    for k in keys:
        m = means[k]
        print(
            f"{k}: 6D total {m['total_rmse_deg']:.3f}, heading {m['heading_rmse_deg']:.3f}, "
            f"inclination {m['inclination_rmse_deg']:.3f} deg"
        )
    print(f"|VQF heading - integration heading|: max {max(gap):.3f}, mean {np.mean(gap):.3f} deg")
    print(
        f"gyro scale calibration (VQF 6D total): raw {scale['vqf_raw_deg']:.3f}, in-sample best "
        f"{scale['in_sample_best_percent']} % {scale['in_sample_best_deg']:.3f}, leave-one-trial-out "
        f"{scale['loto_deg']:.3f} deg ({scale['loto_ratio_to_raw']:.2f} x raw)"
    )
    print(f"{len(trials)} trials, {seconds} s")
    _results.write(
        a,
        "bench_heading_budget.py",
        {
            "per_trial": per_trial,
            "means": means,
            "heading_gap_vqf_vs_integration_deg": {"max": float(max(gap)), "mean": float(np.mean(gap))},
            "rest_bias_change_max_dps": max(changes) if changes else None,
            "heading_share_of_total": {
                k: means[k]["heading_rmse_deg"] / means[k]["total_rmse_deg"] for k in ("vqf", *FILTERS)
            },
            "scale_calibration": scale,
        },
        trials=[t.name for t in trials],
        rest_trim_s=REST_TRIM,
        seconds=seconds,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
