"""Tables that tools/gen_docs.py renders into the docs from the results files the benchmarks write (and from the
source tree itself, for the layout).  Each function takes the paths named in its marker and returns Markdown."""

from __future__ import annotations

import json
import math
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("imu_driver", "nmni_fusion", "oacp_inclinometer", "redundancy_monitor", "ptu_reference")


def _lines(paths) -> int:
    return sum(len(p.read_text().splitlines()) for p in paths)


def line_counts() -> str:
    """Lines of product code (installed modules), of tests and of benchmarks, per package and subpackage."""
    rows = ["| package / subpackage | product lines | test lines |", "|---|---:|---:|"]
    total = 0
    for pkg in PACKAGES:
        src = ROOT / pkg / pkg
        files = sorted(src.rglob("*.py"))
        n = _lines(files)
        total += n
        tests = _lines(sorted((ROOT / pkg / "test").rglob("*.py"))) if (ROOT / pkg / "test").is_dir() else 0
        rows.append(f"| `{pkg}` | {n} | {tests} |")
        subs = sorted(d for d in src.iterdir() if d.is_dir() and (d / "__init__.py").exists())
        for d in subs:
            rows.append(f"| &nbsp;&nbsp;`{pkg}.{d.name}` | {_lines(sorted(d.rglob('*.py')))} | |")
        top = [f for f in src.glob("*.py")]
        if subs:
            rows.append(f"| &nbsp;&nbsp;`{pkg}` (top-level modules) | {_lines(top)} | |")
    rows.append(
        f"| **all five packages** | **{total}** | {_lines(sorted((ROOT / 'test').rglob('*.py')))} (workspace `test/`) |"
    )
    rows.append(f"| `benchmarks/` (not installed) | {_lines(sorted((ROOT / 'benchmarks').glob('*.py')))} | |")
    return "\n".join(rows)


def broad_means(path: str) -> dict:
    """``{algorithm/mode: {metric: mean over trials}}`` of a ``ptu-bench broad --json`` file."""
    from ptu_reference.evaluation.broad import mean_metrics

    data = json.loads((ROOT / path).read_text())["results"]
    out = {}
    for key, trials in data.items():
        out[key] = {**mean_metrics(list(trials.values())), "trials": len(trials)}
    return out


def _fmt(v: float, spec: str = ".3f") -> str:
    return "–" if v is None or not math.isfinite(v) else format(v, spec)


def broad_headline(path: str, *keys: str) -> str:
    """Mean total and inclination RMSE of the named algorithm keys (``name/6d`` ...) with the ratio to the peer of the
    same run: VQF online for a causal filter, offlineVQF for the (non-causal) smoother."""
    means = broad_means(path)
    rows = [
        "| filter | mode | total RMSE [°] | × peer | inclination RMSE [°] | × peer | peer (same run) | trials |",
        "|---|---|---:|---:|---:|---:|---|---:|",
    ]
    for key in keys:
        if key not in means:
            continue
        name, mode = key.split("/")
        # a non-causal filter is measured against the non-causal peer (offlineVQF), a causal one against VQF online
        offline = "smoother" in name
        peer = means.get(f"vqf_offline/{mode}" if offline else f"vqf/{mode}", {})
        m = means[key]
        tot, inc = m.get("total_rmse_deg"), m.get("inclination_rmse_deg")
        rt = tot / peer["total_rmse_deg"] if peer.get("total_rmse_deg") else float("nan")
        ri = inc / peer["inclination_rmse_deg"] if peer.get("inclination_rmse_deg") else float("nan")
        rows.append(
            f"| `{name}` | {mode.upper()} | {_fmt(tot)} | {_fmt(rt, '.2f')} | {_fmt(inc)} | {_fmt(ri, '.2f')} | "
            f"{'offlineVQF' if offline else 'VQF'} | {m['trials']} |"
        )
    return "\n".join(rows)


def broad_all(path: str) -> str:
    """Every algorithm/mode of a ``ptu-bench broad --json`` file: the mean of each metric over the trials."""
    means = broad_means(path)
    metrics = ("total_rmse_deg", "heading_rmse_deg", "inclination_rmse_deg", "rest_drift_deg_per_min")
    rows = [
        "| algorithm/mode | total [°] | heading [°] | inclination [°] | rest drift [°/min] | trials |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for key in sorted(means):
        m = means[key]
        rows.append(f"| `{key}` | " + " | ".join(_fmt(m.get(k)) for k in metrics) + f" | {m['trials']} |")
    return "\n".join(rows)


def _flat(prefix: str, v, out: list) -> None:
    if isinstance(v, dict):
        for k, x in v.items():
            _flat(f"{prefix}.{k}" if prefix else str(k), x, out)
    else:
        out.append((prefix, v))


def bench_figures(path: str, *only: str) -> str:
    """A results file of a benchmark (``benchmarks/_results.py`` layout) as a table: one row per figure
    (dotted name, value), optionally only the rows whose name starts with one of ``only``; the settings and the
    machine below it."""
    doc = json.loads((ROOT / path).read_text())
    rows: list = []
    _flat("", doc["figures"], rows)
    if only:
        rows = [r for r in rows if r[0].startswith(only)]
    out = [
        f"`{doc['benchmark']}`, written {doc['written']} on {doc['machine']['cpus']} CPUs:",
        "",
        "| figure | value |",
        "|---|---:|",
    ]
    for name, v in rows:
        if isinstance(v, list):
            continue  # per-item series stay in the results file
        if isinstance(v, float):
            v = f"{v:.4g}"
        out.append(f"| {name} | {v} |")
    settings = ", ".join(f"{k} = {v}" for k, v in doc.get("settings", {}).items())
    if settings:
        out += ["", f"Settings: {settings}."]
    return "\n".join(out)


def thesis_summary(path: str) -> str:
    """One line on the thesis reproduction: how many rows agree under the thesis' conditions and numeric checks."""
    rows = json.loads((ROOT / path).read_text())["rows"]
    agree = sum(1 for r in rows if r.get("agrees"))
    differ = sum(1 for r in rows if r.get("conditions_differ"))
    return (
        f"Thesis reproduction (`ptu-bench thesis`): **{agree} of {len(rows)}** rows agree with the thesis' figures "
        f"under its own conditions and numeric criteria; {differ} row(s) run under conditions that differ and "
        f"count as not agreeing. Row by row: [docs/thesis.md](docs/thesis.md)."
    )


def node_defaults() -> str:
    """The settings the fusion node ships with (``nmni_fusion.params.RECOMMENDED``) against the specs' defaults."""
    from nmni_fusion.params import FILTER_SPECS, RECOMMENDED

    spec_default = {i.name: i.default for s in FILTER_SPECS for i in s.infos()}
    rows = ["| parameter | `nmni-fusion` ships | the specs' default (batch API, thesis) |", "|---|---|---|"]
    for k, v in RECOMMENDED.items():
        rows.append(f"| `{k}` | `{v}` | `{spec_default[k]}` |")
    return "\n".join(rows) + "\n"


def _robustness(path: str) -> dict:
    """A ``ptu-bench robustness --json`` file; a smoke run's figures mean nothing and are refused."""
    doc = json.loads((ROOT / path).read_text())
    if doc.get("settings", {}).get("smoke"):
        raise ValueError(f"{path} is a --smoke run; write it with a full `ptu-bench robustness --json {path}`")
    return doc


def robustness_ratios(path: str, figure: str) -> str:
    """The ratio-to-VQF table of one figure of the robustness matrix (one row per variant, one column per
    condition; VQF's own figure in degrees) and one sentence naming the conditions where the improved variants
    meet the goal (≤ 1.1 × VQF) and those where they do not."""
    from ptu_reference.evaluation import robustness as R

    m = _robustness(path)["figures"]
    return R.ratio_table(m, figure) + "\n\n" + R.goal_sentence(m, figure)


def robustness_run(path: str) -> str:
    """How the robustness matrix was run (trials, seeds, VQF version, time) and what failed in it."""
    doc = _robustness(path)
    s, m = doc["settings"], doc["figures"]
    runs = sum(m["runs"].values())
    out = [
        f"`{doc['benchmark']}`, written {doc['written']} on {doc['machine']['cpus']} CPUs, one process: "
        f"{s['seconds']:.0f} s for {runs} condition runs × {len(m['variants'])} filters (VQF {s['vqf_version']} "
        f"and {len(m['variants']) - 1} variants; 6D and 9D each). BROAD trials ({len(s['trials'])}): "
        + ", ".join(f"`{t}`" for t in s["trials"])
        + f"; mountings: {s['mountings']}; synthetic scenes: {s['scene_seconds']:g} s each, seeds "
        + ", ".join(str(x) for x in s["seeds"])
        + ". Trials per condition: "
        + ", ".join(f"`{c}` {n}" for c, n in m["runs"].items())
        + "."
    ]
    from ptu_reference.evaluation import robustness as R

    bad = R.failure_lines(m)
    skipped = s.get("skipped") or []
    out.append("")
    if bad or skipped:
        out += [f"* {line}" for line in bad] + [f"* skipped {line}" for line in skipped]
    else:
        out.append("No output went non-finite or froze, no run raised and no trial was skipped.")
    return "\n".join(out)


def robustness_mounting_spread(path: str) -> str:
    """Per filter: how much each figure changes over the axis-aligned mountings of one BROAD trial (max − min over
    the mountings, worst trial)."""
    m = _robustness(path)["figures"]
    figs = m["metrics"]
    rows = [
        "| filter | " + " | ".join(f"{f} spread [°]" for f in figs) + " | worst trial (6d_incl, spread ≥ 0.05°) |",
        "|---|" + "---:|" * len(figs) + "---|",
    ]
    for v in m["variants"]:
        sp = m["mounting_spread"].get(v) or {}
        if not sp:
            continue
        cells = [_fmt(sp[f]["deg"], ".3f") if sp.get(f) else "–" for f in figs]
        worst = sp.get("6d_incl") or {}
        shown = worst.get("trial") if (worst.get("deg") or 0.0) >= 0.05 else None  # no worst trial of a tie
        rows.append(f"| `{v}` | " + " | ".join(cells) + f" | {shown or '–'} |")
    return "\n".join(rows)


def robustness_condition(path: str, condition: str, *variants: str) -> str:
    """One condition of the robustness matrix: each variant's 6D inclination, 6D total and 9D total RMSE with its
    ratio to VQF measured in the same run (VQF's own figures in its row)."""
    m = _robustness(path)["figures"]
    res = m["results"][condition]
    ref = res["vqf"]
    figs = ("6d_incl", "6d_total", "9d_total")
    rows = [
        "| filter | " + " | ".join(f"{f} [°] | × VQF" for f in figs) + " |",
        "|---|" + "---:|---:|" * len(figs),
    ]
    for v in ("vqf",) + variants:
        cells = []
        for f in figs:
            x = res[v][f]
            cells.append(f"{_fmt(x)} | " + ("–" if v == "vqf" else _fmt(x / ref[f], ".2f")))
        rows.append(f"| `{v}` | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def loto_estimate(path: str) -> str:
    """The leave-one-trial-out estimate (benchmarks/bench_loto.py): per filter and mode, the held-out mean, its ratio
    to VQF on the same trials, and the shipped settings' in-sample figure beside it."""
    doc = json.loads((ROOT / path).read_text())
    s, f = doc["settings"], doc["figures"]
    rows = [
        "| filter | figure | LOTO held-out [°] | × VQF | shipped settings, in-sample [°] | × VQF | VQF [°] | configurations |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    prof = s.get("profile")
    keys = [(m, f"{m.upper()} total RMSE") for m in ("6d", "9d")]
    if prof:
        keys += [
            (f"{m}_profile_{prof}", f"{m.upper()} total RMSE, profile `{prof}` (output lead chosen per fold)")
            for m in ("6d", "9d")
        ]
    for key, label in keys:
        for name, r in f.get(key, {}).items():
            rows.append(
                f"| `{name}` | {label} | {_fmt(r['loto_deg'])} | {_fmt(r['loto_ratio_to_vqf'], '.2f')} | "
                f"{_fmt(r['shipped_deg']) if r['shipped_deg'] is not None else '–'} | "
                f"{_fmt(r['shipped_ratio_to_vqf'], '.2f') if r['shipped_ratio_to_vqf'] is not None else '–'} | "
                f"{_fmt(r['vqf_deg'])} | {r['configurations']} |"
            )
    rows.append("")
    rows.append(
        f"`benchmarks/bench_loto.py`, written {doc['written']} on {doc['machine']['cpus']} CPUs: "
        f"{len(s['trials'])} BROAD trials, VQF {s['vqf_version']}, {s['seconds']} s."
        + (
            f"  Profile rows: the output lead among {', '.join(f'{x:g}' for x in s['profile_leads_samples'])} "
            f"samples, chosen in each fold with the gains; in-sample: the profile's own lead."
            if prof
            else ""
        )
    )
    return "\n".join(rows)


def profile_figures(path: str) -> str:
    """The shipped filters on BROAD under each sensor profile (benchmarks/bench_profiles.py), with their peer."""
    doc = json.loads((ROOT / path).read_text())
    f = doc["figures"]
    rows = [
        "| filter | sensor profile | 6D total [°] | × peer | 6D inclination [°] | × peer | 9D total [°] | × peer | peer |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in f["rows"].values():
        cells = " | ".join(
            f"{_fmt(r[k])} | {_fmt(r[k + '_ratio'], '.2f')}" for k in ("6d_total", "6d_incl", "9d_total")
        )
        peer = "offlineVQF" if r["peer"] == "vqf_offline" else "VQF"
        rows.append(f"| `{r['filter']}` | `{r['profile']}` | {cells} | {peer} |")
    rows.append("")
    rows.append(
        f"`benchmarks/bench_profiles.py`, written {doc['written']}: {len(doc['settings']['trials'])} BROAD trials."
    )
    return "\n".join(rows)


def heading_budget(path: str) -> str:
    """Per BROAD trial, the 6D heading error of VQF, of the improved variants and of strapdown integration with the
    rest bias (benchmarks/bench_heading_budget.py), with the mean over the trials."""
    doc = json.loads((ROOT / path).read_text())
    f = doc["figures"]
    names = ("vqf", "nmni_madgwick_improved", "nmni_mahony_improved")
    rows = [
        "| trial | VQF total / heading / incl. [°] | improved Madgwick [°] | improved Mahony [°] | "
        "integration, rest bias: heading [°] | rest bias change [°/s] |",
        "|---|---:|---:|---:|---:|---:|",
    ]

    def cell(m):
        return " / ".join(_fmt(m[k], ".2f") for k in ("total_rmse_deg", "heading_rmse_deg", "inclination_rmse_deg"))

    for trial, r in f["per_trial"].items():
        change = r["rest_bias_change_dps"]
        rows.append(
            f"| {trial} | "
            + " | ".join(cell(r[n]) for n in names)
            + f" | {_fmt(r['integration']['heading_rmse_deg'], '.2f')} | "
            + (_fmt(change, ".3f") if change is not None else "–")
            + " |"
        )
    m = f["means"]
    rows.append(
        "| **mean** | "
        + " | ".join(cell(m[n]) for n in names)
        + f" | {_fmt(m['integration']['heading_rmse_deg'], '.2f')} | |"
    )
    rows.append("")
    rows.append(
        f"`benchmarks/bench_heading_budget.py`, written {doc['written']}: {len(doc['settings']['trials'])} BROAD "
        f"trials, {doc['settings']['seconds']} s."
    )
    return "\n".join(rows)
