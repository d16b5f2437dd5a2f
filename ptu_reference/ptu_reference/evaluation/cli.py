"""``ptu-bench``: BROAD benchmark, parameter tuning, BROAD -> MCAP conversion, batch throughput.

Every failure is one line ``ptu-bench: error: ...`` on stderr and exit status 2 (never a traceback).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

PROG = "ptu-bench"


class CliError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage dump
        sys.stderr.write(f"{self.prog}: error: {message} (see --help)\n")
        sys.exit(2)


def _csv(s: str | None) -> list[str]:
    return [x.strip() for x in (s or "").split(",") if x.strip()]


def _modes(s: str) -> list[str]:
    from ptu_reference.evaluation.runner import MODES

    ms = [m.lower() for m in _csv(s)] or list(MODES)
    for m in ms:
        if m not in MODES:
            raise CliError(f"unknown mode {m!r}; allowed: {', '.join(MODES)}")
    return ms


def _trial_paths(data: str, names: list[str]) -> tuple[list[str], dict, list[str]]:
    """Validated trial paths (each opened once, so a non-BROAD file fails here) + groups + group order."""
    from ptu_reference.evaluation.broad import list_trials, load_groups, load_trial, select_trials

    if os.path.isfile(data):
        paths, folder = [os.path.abspath(data)], os.path.dirname(os.path.abspath(data))
    else:
        paths, folder = list_trials(data), data
    order, groups = load_groups(folder)
    paths = select_trials(paths, names, folder)
    tgroups = {}
    for p in paths:
        t = load_trial(p, groups)
        tgroups[t.name] = t.groups
    return paths, tgroups, order


def _common(p):
    from ptu_reference.evaluation.broad import default_data_dir

    p.add_argument("--data", default=default_data_dir(), help="BROAD folder (or one .hdf5 trial); default: %(default)s")
    p.add_argument("--trials", default="", help="comma-separated trial names (default: all in the folder)")
    p.add_argument(
        "--head", type=float, default=None, metavar="S", help="use only the first S seconds of every trial (quick runs)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _jobs(n: int | None) -> int:
    if n is None or n <= 0:
        return os.cpu_count() or 1
    return n


def _dask(a):
    """Dask settings of ``--dask`` / ``--scheduler`` (None: the --jobs path); see imu_driver.common.dask_map."""
    from imu_driver.common.dask_map import dask_settings

    return dask_settings(a)


def _set_params(items: list[str], algos) -> dict[str, dict]:
    """``["nmni_madgwick.beta=0.008"]`` -> ``{"nmni_madgwick": {"beta": 0.008}}`` (validated on a tiny run)."""
    import numpy as np

    from imu_driver.common.params import parse_value

    by = {a.name: a for a in algos}
    out: dict[str, dict] = {}
    for item in items or []:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            raise CliError(f"bad --set {item!r}; expected ALGO.NAME=VALUE")
        lhs, v = item.split("=", 1)
        algo, name = lhs.split(".", 1)
        if algo not in by:
            raise CliError(f"--set {item!r}: algorithm {algo!r} is not selected (--algos)")
        out.setdefault(algo, {})[name] = parse_value(v)
    for algo, kw in out.items():  # fail fast, one line, before the long run
        z = np.zeros((4, 3))
        z[:, 2] = 9.81
        try:
            by[algo].run(z, z, z + 1.0, 100.0, by[algo].modes[0], **kw)
        except TypeError as e:
            raise CliError(f"--set for {algo}: {e}") from None
    return out


def cmd_broad(a) -> int:
    from ptu_reference.evaluation.report import group_matrix, group_tables, summary_table
    from ptu_reference.evaluation.runner import json_results, resolve_algorithms, run_benchmark

    algos = resolve_algorithms(_csv(a.algos))
    modes = _modes(a.mode)
    params = _set_params(a.set, algos)
    paths, tgroups, order = _trial_paths(a.data, _csv(a.trials))
    results, errors, skipped = run_benchmark(
        paths,
        algos,
        modes,
        jobs=_jobs(a.jobs),
        dask=_dask(a),
        keep_errors=bool(a.plots or a.report),
        progress=not a.no_progress,
        head=a.head,
        params=params,
    )
    print(f"## BROAD benchmark: {len(paths)} trial(s), {len(results)} algorithm/mode run(s)\n")
    print(
        "Mean over trials (6D: constant heading offset removed; rest drift: |LSQ slope| of heading error "
        "after the last movement).\n"
    )
    print(summary_table(results))
    if skipped:
        print("Not run (mode not supported): " + ", ".join(skipped) + "\n")
    print("### Total RMSE [°] per group (mean over the group's trials)\n")
    print(group_matrix(results, tgroups, order))
    print("### Per-group means\n")
    print(group_tables(results, tgroups, order))
    if a.json:
        os.makedirs(os.path.dirname(os.path.abspath(a.json)), exist_ok=True)
        with open(a.json, "w") as f:
            json.dump(json_results(results), f, indent=1, allow_nan=False)
        print(f"JSON written to {a.json}")
    if a.plots:
        from ptu_reference.evaluation.plots import write_plots

        print(f"{len(write_plots(results, errors, tgroups, a.plots, order))} plot(s) written to {a.plots}")
    if a.report:
        from ptu_reference.evaluation.report_doc import write_report

        rep = write_report(a.report, results, errors, tgroups, order)
        print(f"report written to {rep['path']} ({rep['figures']} figures)")
    return 0


def cmd_tune(a) -> int:
    from ptu_reference.evaluation.runner import resolve_algorithms
    from ptu_reference.evaluation.tune import default_grid, grid_points, grid_search, node_yaml, parse_grid

    alg = resolve_algorithms([a.algo])[0]
    mode = _modes(a.mode)
    if len(mode) != 1:
        raise CliError("tune takes exactly one --mode (6d or 9d)")
    mode = mode[0]
    grid = parse_grid(a.grid) or default_grid(alg)
    points = grid_points(grid, alg)
    if a.yaml and alg.kind != "project":
        raise CliError(f"--yaml needs a project filter; {alg.name} is a peer")
    paths, _, _ = _trial_paths(a.data, _csv(a.trials))
    rows = grid_search(
        alg, paths, mode, points, jobs=_jobs(a.jobs), dask=_dask(a), head=a.head, progress=not a.no_progress
    )
    best = rows[0]
    names = list(grid)
    print(f"## Grid search {alg.name}/{mode}: {len(points)} parameter set(s) x {len(paths)} trial(s)\n")
    print("| rank | " + " | ".join(names) + " | total RMSE [°] | heading [°] | inclination [°] | drift [°/min] |")
    print("|---:|" + "---:|" * len(names) + "---:|---:|---:|---:|")
    for r, row in enumerate(rows[: a.top], 1):
        m = row["mean"]
        print(
            f"| {r} | "
            + " | ".join(
                f"{row['params'][n]:g}" if isinstance(row['params'][n], float) else str(row['params'][n]) for n in names
            )
            + f" | {m['total_rmse_deg']:.3f} | {m['heading_rmse_deg']:.3f} | {m['inclination_rmse_deg']:.3f}"
            f" | {m['rest_drift_deg_per_min']:.3f} |"
        )
    print(
        f"\nTAGP ({alg.name}/{mode}): "
        + ", ".join(f"{k}={v}" for k, v in best["params"].items())
        + f"  (mean total RMSE {best['mean']['total_rmse_deg']:.3f}°)"
    )
    if a.json:
        with open(a.json, "w") as f:
            json.dump(
                {
                    "algorithm": alg.name,
                    "mode": mode,
                    "tagp": best["params"],
                    "rows": [{"params": r["params"], "mean": r["mean"]} for r in rows],
                },
                f,
                indent=1,
                default=float,
            )
        print(f"JSON written to {a.json}")
    if a.yaml:
        with open(a.yaml, "w") as f:
            f.write(node_yaml(alg, best["params"], a.node_name, mode))
        print(f"parameter file for {a.node_name} written to {a.yaml}")
    return 0


def cmd_convert(a) -> int:
    from ptu_reference.evaluation.broad import BroadError, load_trial
    from ptu_reference.evaluation.convert import convert_trial

    src = a.trial
    if not os.path.isfile(src):
        cand = os.path.join(a.data, src if src.endswith(".hdf5") else src + ".hdf5")
        if not os.path.isfile(cand):
            raise BroadError(f"trial not found: {src} (nor {cand})")
        src = cand
    t = load_trial(src)
    if a.head:
        t = t.head(a.head)
    if os.path.exists(a.out):
        raise CliError(f"{a.out} exists already, not overwriting")
    r = convert_trial(t, a.out, frame_id=a.frame_id, start=a.start)
    print(
        f"{t.name}: {r.imu} imu/data_raw + {r.mag} imu/mag + {r.reference} reference/orientation messages "
        f"({r.reference_skipped_nan} NaN references skipped), {r.duration:.1f} s at {t.rate:.3f} Hz -> {a.out}"
    )
    return 0


def cmd_throughput(a) -> int:
    from ptu_reference.evaluation.throughput import run_throughput

    print(run_throughput(data=a.data, trial=a.trial_name, seconds=a.seconds, repeat=a.repeat, algos=_csv(a.algos)))
    return 0


def cmd_list(a) -> int:
    from ptu_reference.evaluation.runner import registry

    print("| algorithm | kind | modes | description |")
    print("|---|---|---|---|")
    for alg in registry().values():
        print(f"| {alg.name} | {alg.kind} | {', '.join(alg.modes)} | {alg.description} |")
    return 0


def _json_safe(v):
    """``v`` with every non-finite float as ``None`` (results files are strict JSON)."""
    import math

    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def robustness_document(matrix: dict, settings: dict) -> dict:
    """The results file of ``ptu-bench robustness`` in the layout of the benchmarks' results files
    (benchmarks/_results.py): benchmark, written (UTC), machine, settings, figures (= the matrix)."""
    import datetime
    import platform

    return _json_safe(
        {
            "benchmark": "ptu-bench robustness",
            "written": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()},
            "settings": settings,
            "figures": matrix,
        }
    )


def cmd_robustness(a) -> int:
    """Every named variant against VQF over the robustness conditions (ptu_reference.evaluation.robustness).
    Progress on stderr (one line per condition and variant); a run that raises is listed at once, recorded in the
    JSON (``figures.errors``) and makes the exit status 2 after the tables and the JSON are written."""
    import time
    from importlib.metadata import PackageNotFoundError, version

    from nmni_fusion.batch import VARIANTS
    from ptu_reference.evaluation import robustness as R
    from ptu_reference.evaluation.broad import list_trials, load_trials

    names = _csv(a.variants)
    known = [v[0] for v in VARIANTS]
    for n in names:
        if n not in known:
            raise CliError(f"unknown variant {n!r}; known: {', '.join(known)}")
    variants = [(n, kw) for n, kw, _, _ in VARIANTS if not names or n in names]
    modes = _modes(a.mode)
    try:
        vqf_version = version("vqf")
    except PackageNotFoundError:
        raise CliError("robustness: vqf (the peer every figure is a ratio to) is not installed") from None

    def log(line: str) -> None:
        if not a.no_progress:
            sys.stderr.write(f"robustness: {line}\n")
            sys.stderr.flush()

    trials = []
    if not a.no_broad:
        list_trials(a.data)  # one-line error for a missing folder
        trials = load_trials(a.data, _csv(a.trials) or None)
        if a.head:
            trials = [t.head(a.head) for t in trials]
    t0 = time.perf_counter()
    skipped: list[str] = []
    conds = R.conditions(trials, smoke=a.smoke, log=log, skipped=skipped)
    doc = R.run_matrix(variants, conds, modes=modes, log=log)
    seconds = round(time.perf_counter() - t0, 1)
    used = [t.name for t in trials[: R.SMOKE["trials"]]] if a.smoke else [t.name for t in trials]
    settings = {
        "smoke": bool(a.smoke),
        "trials": used,
        "trial_head_s": min([h for h in (a.head, R.SMOKE["head_s"] if a.smoke else None) if h], default=None),
        "broad_in_motion": dict(R.IN_MOTION),
        "mountings": "3 (identity, first pitch ±90°, last of the 24)" if a.smoke else "the 24 axis-aligned ones",
        "seeds": list(R.SEEDS[:1] if a.smoke else R.SEEDS),
        "scene_seconds": R.SMOKE["scene_s"] if a.smoke else R.SCENE_SECONDS,
        "scenes": R.SCENES,
        "modes": modes,
        "variants": {n: kw for n, kw in variants},
        "vqf_version": vqf_version,
        "skipped": skipped,
        "seconds": seconds,
    }
    for fig in R.FIGURES:
        print(R.ratio_table(doc, fig))
        print()
        print(R.goal_sentence(doc, fig))
        print()
    for line in R.failure_lines(doc):
        print(line)
    print(f"{sum(len(t) for t in conds.values())} condition runs per variant, {seconds} s")
    if a.json:
        os.makedirs(os.path.dirname(os.path.abspath(a.json)), exist_ok=True)
        tmp = f"{a.json}.tmp{os.getpid()}"
        with open(tmp, "w") as f:
            json.dump(robustness_document(doc, settings), f, indent=1, allow_nan=False)
            f.write("\n")
        os.replace(tmp, a.json)
        print(f"JSON written to {a.json}")
    n_err = sum(len(b) for fv in doc["errors"].values() for b in fv.values())
    if n_err:
        sys.stderr.write(
            f"{PROG}: error: robustness: {n_err} run(s) raised (listed above; figures.errors in the JSON)\n"
        )
        return 2
    return 0


def build_parser() -> argparse.ArgumentParser:
    from ptu_reference.evaluation.report_doc import report_path

    p = _Parser(prog=PROG, description="IMU suite evaluation harness (BROAD benchmark, tuning, bags, speed)")
    sub = p.add_subparsers(dest="cmd", metavar="{broad,tune,convert,throughput,robustness,list}", parser_class=_Parser)
    sub.required = True

    ls = sub.add_parser("list", help="the available algorithms (project filters and installed peers)")
    ls.set_defaults(fn=cmd_list)

    b = sub.add_parser("broad", help="BROAD benchmark of the project filters and the peers")
    _common(b)
    b.add_argument("--algos", default="", help="comma-separated algorithm names (default: all available)")
    b.add_argument("--mode", default="6d,9d", help="comma-separated modes: 6d, 9d (default: both)")
    b.add_argument("--json", default=None, metavar="FILE", help="write results JSON here")
    b.add_argument("--plots", default=None, metavar="DIR", help="write PNG plots here")
    b.add_argument(
        "--report",
        default=None,
        metavar="FILE",
        type=report_path,
        help="write one report with the tables and figures (.html self-contained, or .md)",
    )
    b.add_argument("--jobs", type=int, default=1, metavar="N", help="parallel worker processes (0 = all cores)")
    b.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="ALGO.NAME=VALUE",
        help="override one filter parameter, e.g. nmni_madgwick.beta=0.008 (repeatable)",
    )
    b.set_defaults(fn=cmd_broad)

    from imu_driver.common.dask_map import add_dask_options

    add_dask_options(b)
    t = sub.add_parser("tune", help="grid search -> TAGP (lowest mean total RMSE) + node parameter YAML")
    _common(t)
    t.add_argument("--algo", required=True, help="algorithm name (see `ptu-bench broad --algos`)")
    t.add_argument("--mode", default="6d", help="6d or 9d (default 6d)")
    t.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=VALUES",
        help="NAME=v1,v2,... or NAME=lo:hi:n[:log]; repeat per parameter (default: built-in grid)",
    )
    t.add_argument("--jobs", type=int, default=0, metavar="N", help="worker processes (default 0 = all cores)")
    t.add_argument("--top", type=int, default=10, help="rows of the ranking to print")
    t.add_argument("--yaml", default=None, metavar="FILE", help="write the TAGP as a FusionNode parameter file")
    t.add_argument("--node-name", default="fusion", help="node name key of the YAML (default: fusion)")
    t.add_argument("--json", default=None, metavar="FILE", help="write the ranking JSON here")
    add_dask_options(t)
    t.set_defaults(fn=cmd_tune)

    c = sub.add_parser("convert", help="BROAD trial -> MCAP rosbag2 (imu/data_raw, imu/mag, reference)")
    from ptu_reference.evaluation.broad import default_data_dir

    c.add_argument("trial", help="trial .hdf5 path or trial name inside --data")
    c.add_argument("out", help="output bag directory (must not exist)")
    c.add_argument("--data", default=default_data_dir(), help="BROAD folder for trial names")
    c.add_argument("--head", type=float, default=None, metavar="S", help="only the first S seconds")
    c.add_argument("--frame-id", default="imu_link", help="header frame_id of the IMU messages")
    c.add_argument("--start", type=float, default=1000.0, help="stamp of the first sample [s]")
    c.set_defaults(fn=cmd_convert)

    h = sub.add_parser("throughput", help="batch samples/s of every filter vs VQF in the same run")
    h.add_argument("--data", default=default_data_dir())
    h.add_argument("--trial-name", default=None, help="trial used as input (default: the first)")
    h.add_argument("--seconds", type=float, default=None, help="input length (default: the whole trial)")
    h.add_argument("--repeat", type=int, default=3, help="best of N timings")
    h.add_argument("--algos", default="", help="comma-separated algorithm names (default: all)")
    h.set_defaults(fn=cmd_throughput)

    r = sub.add_parser(
        "robustness",
        help="every named variant vs VQF: started in motion, every mounting, "
        "synthetic rates / held samples / jitter / vertical mounting",
    )
    _common(r)
    r.add_argument("--variants", default="", help="comma-separated variant names (default: all)")
    r.add_argument("--mode", default="6d,9d", help="comma-separated modes: 6d, 9d (default: both)")
    r.add_argument("--smoke", action="store_true", help="a short run (2 trials, 3 mountings, 1 seed, short scenes)")
    r.add_argument("--no-broad", action="store_true", help="only the synthetic scenes (no BROAD data needed)")
    r.add_argument(
        "--json", default=None, metavar="FILE", help="write the results JSON here (benchmarks/results/robustness.json)"
    )
    r.set_defaults(fn=cmd_robustness)
    from ptu_reference.ptu.procedures import add_parsers as _ptu_procedures  # calibrate-lut, static, dynamic

    _ptu_procedures(sub)
    from ptu_reference.ptu.procedures import add_chamber_parser

    add_chamber_parser(sub)
    from ptu_reference.thesis.cli import add_parser as add_thesis  # ptu-bench thesis

    add_thesis(sub)
    return p


def main(argv=None) -> int:
    from ptu_reference.evaluation.broad import BroadError

    parser = build_parser()
    a = parser.parse_args(argv)
    try:
        return int(a.fn(a) or 0)
    except BrokenPipeError:  # e.g. `ptu-bench broad | head`
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return 0
    except (CliError, BroadError, ValueError, RuntimeError, OSError) as e:
        msg = " ".join(str(e).split()) or e.__class__.__name__
        sys.stderr.write(f"{PROG}: error: {msg}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"{PROG}: error: interrupted\n")
        return 130


if __name__ == "__main__":
    sys.exit(main())
