"""What every benchmark shares: a ``--smoke`` run of about a second (so that a test can prove the benchmark
still works) and a ``--json FILE`` results file (the docs' figures are generated from it by tools/gen_docs.py)."""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
from typing import Any


def add_options(ap: argparse.ArgumentParser, json_default: str | None = None) -> None:
    ap.add_argument(
        "--smoke",
        action="store_true",
        help="a run of about a second that only checks the benchmark works (the test suite runs it)",
    )
    ap.add_argument(
        "--json",
        default=json_default,
        metavar="FILE",
        help="write the figures of this run as JSON (the docs are generated from it)",
    )


def apply_smoke(a: argparse.Namespace, **values: Any) -> None:
    """Replace the size arguments by ``values`` when ``--smoke`` was given."""
    if getattr(a, "smoke", False):
        for k, v in values.items():
            setattr(a, k, v)


def write(a: argparse.Namespace, name: str, figures: dict, **settings: Any) -> None:
    """Write ``figures`` (plain JSON values) with the run's settings and machine to ``a.json`` (if set; never in a
    smoke run, whose figures mean nothing)."""
    path = getattr(a, "json", None)
    if not path or getattr(a, "smoke", False):
        return
    doc = {
        "benchmark": name,
        "written": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()},
        "settings": settings,
        "figures": figures,
    }
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as f:
        json.dump(doc, f, indent=1, allow_nan=False, sort_keys=False)
        f.write("\n")
    os.replace(tmp, path)
    print(f"results written to {path}")


def broad_args(doc: str, argv=None) -> argparse.Namespace:
    """The options of a benchmark on BROAD: ``--data DIR`` plus :func:`add_options`."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--data", default=None, help="BROAD folder (default <repo>/../shared/data/broad)")
    add_options(ap)
    return ap.parse_args(argv)


def broad_trials(a: argparse.Namespace, name: str, smoke_trials: int, smoke_head_s: float):
    """The BROAD trials of ``a.data`` (in a smoke run the first ``smoke_trials``, cut to ``smoke_head_s`` s around the
    first movement, so that the scored samples are not empty), or None (after one line saying so) when the data are
    not there.  Puts the repository on sys.path."""
    import sys

    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    from ptu_reference.evaluation import broad

    data = a.data or broad.default_data_dir()
    if not os.path.isdir(data):
        print(f"{name}: BROAD data not found at {data}; nothing to measure")
        return None
    trials = broad.load_trials(data)
    if a.smoke:
        trials = [_around_first_movement(t, smoke_head_s) for t in trials[:smoke_trials]]
    return trials


def _around_first_movement(trial, seconds: float):
    """``seconds`` of ``trial``, the first half at rest before its first movement sample (the whole head if none)."""
    import numpy as np

    moving = np.flatnonzero(trial.movement)
    if moving.size == 0:
        return trial.head(seconds)
    k = int(round(seconds * trial.rate))
    start = max(0, min(int(moving[0]) - k // 2, trial.n - k))
    return trial.segment(start, start + k)
