"""Per-sample cost of OrientationFilter (the node's path) against VQF.update and a bare numba call, same run.

    .venv/bin/python benchmarks/bench_per_sample.py [--samples 2000] [--repeat 50]

``bench_batch``  measures the batch engine; this script measures one call per sample, where
the Python -> numba dispatch dominates.  Printed per filter: microseconds per call of ``update_scalar`` (Python
floats, what ``FusionNode`` calls) and of ``update`` (numpy rows), the best of ``--repeat`` passes over the same
``--samples`` samples, the passes of all rows interleaved (short passes, many rounds: on a shared machine
that slows down by up to 2x for seconds at a time, every row then gets passes in the fast phases).  Peers of the same run:

* VQF's per-sample ``VQF.update(gyr, acc[, mag])`` (``vqf`` package; 6D peer for 6D rows, 9D for 9D rows):
  ``x VQF`` = VQF's time / ours (> 1: faster than VQF, the convention of the results files);
* a floor: a compiled function with :func:`nmni_fusion.kernels.step`'s 16-argument signature that does nothing
  (the bare numba dispatch); ``- floor`` = our time minus it (the filter's own work plus the Python wrapper).

Data: a synthetic motion (4 s rest for the NMNI start-up calibration, then rotation about all axes, mag on).  A
warm-up pass (numba compile / cache load, calibration) is not timed.  Single thread.  No assertion on times.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import _results

RATE = 100.0

#: (label, algorithm, nmni, parameters, 9D)
CASES = [
    ("NMNI + Madgwick 6D", "madgwick", True, {}, False),
    ("Madgwick 6D", "madgwick", False, {}, False),
    ("improved NMNI + Madgwick 6D", "madgwick", True, {"variant": "improved"}, False),
    ("Kalman 6D", "kalman", False, {}, False),
    ("NMNI + Madgwick 9D", "madgwick", True, {}, True),
    ("improved NMNI + Mahony 9D", "mahony", True, {"variant": "improved"}, True),
]


def _data(n: int):
    rng = np.random.default_rng(0)
    t = np.arange(n) / RATE
    gyr = np.c_[0.6 * np.sin(t), 0.4 * np.cos(0.7 * t), 0.3 * np.sin(0.3 * t)] + rng.normal(0, 0.01, (n, 3))
    rest = min(n // 2, int(4 * RATE))
    gyr[:rest] = rng.normal(0.0, 0.002, (rest, 3)) + 0.01
    acc = np.c_[2.0 * np.sin(0.2 * t), 1.5 * np.cos(0.1 * t), np.full(n, 9.81)] + rng.normal(0, 0.05, (n, 3))
    mag = np.c_[np.full(n, 5.0), np.full(n, 20.0), np.full(n, -40.0)] + rng.normal(0, 0.5, (n, 3))
    return gyr, acc, mag


def _floor():
    from numba import njit

    @njit(cache=False)
    def nothing(st, nm, buf, fp, algo, gx, gy, gz, ax, ay, az, mx, my, mz, use_mag, dt):
        return 0

    return nothing


def _runners(gyr, acc, mag):
    """(label, peer group, callable running one pass) for every row."""
    from nmni_fusion import kernels as K
    from nmni_fusion.core import OrientationFilter

    dt = 1.0 / RATE
    rows6 = [tuple(r) for r in np.c_[gyr, acc].tolist()]
    rows9 = [tuple(r) for r in np.c_[gyr, acc, mag].tolist()]
    g_rows, a_rows, m_rows = list(gyr), list(acc), list(mag)
    out = []
    for label, algorithm, nmni, kw, nine in CASES:
        f = OrientationFilter(algorithm, nmni, **kw)
        u = f.update_scalar
        if nine:

            def scalar(u=u):
                for gx, gy, gz, ax, ay, az, mx, my, mz in rows9:
                    u(gx, gy, gz, ax, ay, az, mx, my, mz, True, dt)
        else:

            def scalar(u=u):
                for gx, gy, gz, ax, ay, az in rows6:
                    u(gx, gy, gz, ax, ay, az, 0.0, 0.0, 0.0, False, dt)

        f2 = OrientationFilter(algorithm, nmni, **kw)
        ua = f2.update
        if nine:

            def arrays(ua=ua):
                for g, a, m in zip(g_rows, a_rows, m_rows):
                    ua(g, a, m, dt)
        else:

            def arrays(ua=ua):
                for g, a in zip(g_rows, a_rows):
                    ua(g, a, None, dt)

        grp = "9d" if nine else "6d"
        out.append((f"{label} update_scalar", grp, scalar))
        out.append((f"{label} update", grp, arrays))
    nothing = _floor()
    z = (
        np.zeros(K.STATE_SIZE),
        np.zeros(K.NM_SIZE),
        np.zeros((1, 3)),
        K.PARAMS.pack([], nmni=0, improved=0, n_bias=1, window=1, bias_by_time=0, window_by_time=0),
    )

    def floor(nothing=nothing, z=z):
        st, nm, buf, fp = z
        for gx, gy, gz, ax, ay, az in rows6:
            nothing(st, nm, buf, fp, 0, gx, gy, gz, ax, ay, az, 0.0, 0.0, 0.0, False, dt)

    out.append(("floor: empty 16-argument numba call", "floor", floor))
    try:
        from vqf import VQF
    except ImportError:
        print("note: vqf not installed; no ratio", file=sys.stderr)
        return out
    v6, v9 = VQF(dt), VQF(dt)

    def vqf6(upd=v6.update):
        for g, a in zip(g_rows, a_rows):
            upd(g, a)

    def vqf9(upd=v9.update):
        for g, a, m in zip(g_rows, a_rows, m_rows):
            upd(g, a, m)

    out.append(("VQF.update 6D", "vqf6d", vqf6))
    out.append(("VQF.update 9D", "vqf9d", vqf9))
    return out


def measure(samples: int = 2000, repeat: int = 50) -> list[tuple[str, str, float]]:
    """[(label, group, best µs per call)], the passes of all rows interleaved."""
    gyr, acc, mag = _data(samples)
    runners = _runners(gyr, acc, mag)
    for _, _, fn in runners:  # warm-up: compile / cache load, NMNI calibration
        fn()
    best = [float("inf")] * len(runners)
    for _ in range(repeat):
        for i, (_, _, fn) in enumerate(runners):
            t0 = time.perf_counter()
            fn()
            best[i] = min(best[i], (time.perf_counter() - t0) / samples * 1e6)
    return [(label, grp, b) for (label, grp, _), b in zip(runners, best)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench_per_sample", description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=50)
    _results.add_options(ap)
    a = ap.parse_args(argv)
    _results.apply_smoke(a, samples=1000, repeat=1)
    if a.samples < 1000 or a.repeat < 1:
        ap.error("--samples must be >= 1000 and --repeat >= 1")
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    res = measure(a.samples, a.repeat)
    by = {grp: us for _, grp, us in res if grp in ("floor", "vqf6d", "vqf9d")}
    print(f"per-sample calls, best of {a.repeat} interleaved passes over {a.samples} samples")
    for label, grp, us in res:
        extra = ""
        if grp in ("6d", "9d"):
            peer = by.get("vqf" + grp)
            extra = f"  {peer / us:5.2f}x VQF {grp.upper()}" if peer else ""
            if "floor" in by:
                extra += f"  floor + {us - by['floor']:5.2f} us"
        print(f"{label:46s} {us:7.2f} us/sample{extra}")
    _results.write(
        a,
        "bench_per_sample",
        {
            label: {
                "group": grp,
                "us_per_sample": us,
                "ratio_to_vqf": (by["vqf" + grp] / us if "vqf" + grp in by else None),
            }
            for label, grp, us in res
        },
        samples=a.samples,
        repeat=a.repeat,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
