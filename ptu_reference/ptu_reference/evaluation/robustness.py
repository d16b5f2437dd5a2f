"""Robustness conditions for the orientation filters (pure numpy; no ROS import).

Each condition turns a recording with ground truth into the input a filter sees off the benchmark's ideal
conditions, and says which samples are scored:

``cut_in_motion(trial, into=2.0, score_from=5.0)``
    The trial cut to begin ``into`` s after its movement phase starts (the filter is switched on in motion: a
    robot rebooted on the move); scored on the movement samples from ``score_from`` s after that power-up.
``mount(trial, q_mount)``
    The trial as a sensor mounted with the rotation ``q_mount`` (wxyz, new sensor frame -> BROAD's sensor frame)
    would have recorded it: gyro, acc and mag rotated into the new frame, the reference ``q_ref ⊗ q_mount``.
    The error of a frame-invariant filter does not change.
``axis_mountings()`` / ``random_mountings(n, seed)``
    The 24 axis-aligned mountings (the rotation group of the cube) and ``n`` uniformly random ones.
``inclination_rmse(q, trial)`` / ``metrics(q, trial, mode)``
    The BROAD metrics (:mod:`ptu_reference.evaluation.broad`) on the scored samples.
``scene(...)`` / :data:`SCENES`
    Synthetic recordings of the suite's simulated LSM9DS1 with exact truth (rates, held samples, jitter, power-up
    in motion, vertical mounting).
``conditions(trials)`` / ``run_matrix(variants, conds)`` / ``ratio_table(doc, figure)``
    The matrix of ``ptu-bench robustness``: every named variant and VQF on every condition (:data:`CONDITIONS`),
    each figure as a ratio to VQF's on the same data; a run that raises is recorded, not skipped.

BROAD: D. Laidig, M. Caruso, A. Cereatti, T. Seel, "BROAD - A Benchmark for Robust Inertial Orientation
Estimation", Data 6(7):72, 2021.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import replace

import numpy as np

from imu_driver.common.quaternion import quat_conj, quat_mul

from . import broad

__all__ = [
    "cut_in_motion",
    "mount",
    "axis_mountings",
    "random_mountings",
    "rotate_vectors",
    "metrics",
    "inclination_rmse",
    "pitch90_mountings",
    "scene",
    "conditions",
    "run_matrix",
    "ratio_table",
    "goal_sentence",
    "failure_lines",
    "CONDITIONS",
    "FIGURES",
]


def cut_in_motion(trial: broad.Trial, into: float = 2.0, score_from: float = 5.0) -> broad.Trial:
    """``trial`` from ``into`` s after its first movement sample on; only movement samples at least ``score_from``
    s after the new start are scored (``movement`` is cleared before).  Raises :class:`broad.BroadError` when the
    trial has no movement or is too short."""
    mov = np.asarray(trial.movement, dtype=bool)
    if not mov.any():
        raise broad.BroadError(f"{trial.name}: no movement phase to start in")
    start = int(np.argmax(mov)) + int(round(into * trial.rate))
    if start >= trial.n - int(round(score_from * trial.rate)):
        raise broad.BroadError(f"{trial.name}: too short to start {into} s into the movement")
    cut = trial.segment(start, trial.n)
    m = cut.movement.copy()
    m[: int(round(score_from * trial.rate))] = False
    return replace(cut, movement=m)


def rotate_vectors(q, v) -> np.ndarray:
    """R(q) v for one unit quaternion ``q`` (wxyz) and rows ``v`` (N, 3)."""
    w, x, y, z = (float(c) for c in q)
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    return np.asarray(v, dtype=float) @ r.T


def mount(trial: broad.Trial, q_mount) -> broad.Trial:
    """The trial as recorded by a sensor whose frame S' relates to BROAD's sensor frame S by ``q_mount`` (S' -> S):
    v_S' = R(q_mount)ᵀ v_S for gyro, acc and mag; reference q_ref' = q_ref ⊗ q_mount."""
    qm = np.asarray(q_mount, dtype=float)
    qm = qm / np.linalg.norm(qm)
    quat = quat_mul(trial.quat, np.broadcast_to(qm, trial.quat.shape))
    qi = quat_conj(qm)
    return replace(
        trial,
        gyr=rotate_vectors(qi, trial.gyr),
        acc=rotate_vectors(qi, trial.acc),
        mag=rotate_vectors(qi, trial.mag),
        quat=np.where(np.isfinite(trial.quat), quat, np.nan),
    )


def _mat_to_quat(r: np.ndarray) -> np.ndarray:
    t = np.trace(r)
    if t > 0:
        s = 0.5 / math.sqrt(t + 1.0)
        q = [0.25 / s, (r[2, 1] - r[1, 2]) * s, (r[0, 2] - r[2, 0]) * s, (r[1, 0] - r[0, 1]) * s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k]) * 2.0
        q = np.zeros(4)
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    q = np.asarray(q, dtype=float)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def axis_mountings() -> list[np.ndarray]:
    """The 24 proper rotations that map coordinate axes onto coordinate axes (wxyz), identity first."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            r = np.zeros((3, 3))
            for i, (p, s) in enumerate(zip(perm, signs)):
                r[i, p] = s
            if np.linalg.det(r) > 0:
                out.append(_mat_to_quat(r))
    out.sort(key=lambda q: -q[0])
    return out


def pitch90_mountings() -> list[np.ndarray]:
    """The mountings that turn the upright sensor's x axis to point up or down (pitch ±90°, "mounted on end")."""
    return [q for q in axis_mountings() if abs(rotate_vectors(q, [[1.0, 0.0, 0.0]])[0, 2]) > 0.5]


def random_mountings(n: int = 100, seed: int = 0) -> list[np.ndarray]:
    """``n`` uniformly distributed random rotations (Shoemake's method), reproducible by ``seed``."""
    rng = np.random.default_rng(seed)
    u = rng.random((n, 3))
    a, b = np.sqrt(1 - u[:, 0]), np.sqrt(u[:, 0])
    t1, t2 = 2 * np.pi * u[:, 1], 2 * np.pi * u[:, 2]
    q = np.stack([a * np.sin(t1), a * np.cos(t1), b * np.sin(t2), b * np.cos(t2)], 1)
    return [qq[[3, 0, 1, 2]] for qq in q]


def metrics(q, trial: broad.Trial, mode: str = "6d") -> dict[str, float]:
    """The BROAD metrics of ``q`` on the scored samples of ``trial``."""
    return broad.trial_metrics(q, trial, mode)


def inclination_rmse(q, trial: broad.Trial) -> float:
    """6D inclination RMSE (deg) on the scored samples."""
    return broad.trial_metrics(q, trial, "6d")["inclination_rmse_deg"]


# ---- synthetic scenes with known truth (the suite's simulator, imu_driver.sim) -------------------------------
#: The synthetic conditions of the robustness matrix: name -> scene options (:func:`scene`).
SCENES = {
    "rate_25hz": dict(rate=25.0),
    "rate_50hz": dict(rate=50.0),
    "rate_100hz": dict(rate=100.0),
    "rate_119hz": dict(rate=119.0),
    "rate_286hz": dict(rate=1000.0 / 3.5),
    "rate_1000hz": dict(rate=1000.0),
    "held_samples": dict(rate=100.0, gyr_hold=2, acc_hold=4),  # gyro new at 50 Hz, acc at 25 Hz, read at 100
    "jitter": dict(rate=100.0, jitter=0.2),  # sample instants jittered by 0.2 sample rms
    "power_up_in_motion": dict(rate=100.0, motion_start=0.2),
    "vertical_mounting": dict(rate=100.0, vertical=True),  # x axis up (pitch 90 deg)
    # mounted off the centre of rotation: the turning lever arm adds a linear acceleration of ~1.2 m/s² rms
    # (2.6 m/s² peak) to the specific force whenever the sensor moves
    "lever_arm": dict(rate=100.0, arm=(0.25, 0.15, 0.30)),
    # what a second real data set shows at once: read at 100 Hz, the gyro new at about 50 Hz and the accelerometer
    # at about 26 Hz (held in between: 2-3 and 3-4 reads apart), mounted x up, moving 1.5 s after power-up
    "other_imu": dict(rate=100.0, gyr_new_hz=49.3, acc_new_hz=26.1, vertical=True, motion_start=1.5),
}


#: The length of a synthetic scene (s).
SCENE_SECONDS = 40.0


def _body_rates(t, start, stop, amp):
    """Smooth body rates (rad/s): three incommensurate sinusoids per axis, faded in and out over 0.5 s."""
    fade = np.clip(np.minimum((t - start) / 0.5, (stop - t) / 0.5), 0.0, 1.0)[:, None]
    f = np.array([[0.31, 0.53], [0.23, 0.71], [0.17, 0.41]])
    ph = np.array([[0.0, 1.0], [2.0, 0.5], [4.0, 3.0]])
    w = np.zeros((t.size, 3))
    for j in range(3):
        w[:, j] = np.sin(2 * np.pi * f[j, 0] * t + ph[j, 0]) + 0.5 * np.sin(2 * np.pi * f[j, 1] * t + ph[j, 1])
    return amp * fade * w


def scene(
    rate: float = 100.0,
    seconds: float = SCENE_SECONDS,
    motion_start: float = 3.0,
    motion_stop: float | None = None,
    vertical: bool = False,
    jitter: float = 0.0,
    gyr_hold: int = 1,
    acc_hold: int = 1,
    gyr_new_hz: float | None = None,
    acc_new_hz: float | None = None,
    seed: int = 0,
    amp_dps: float = 60.0,
    arm=None,
    name: str = "scene",
) -> broad.Trial:
    """A simulated LSM9DS1 (imu_driver.sim.sensor error model: noise, quantisation, a random turn-on gyro bias of
    0.5 deg/s rms, magnetometer) read at ``rate`` Hz, turning with smooth body rates (``amp_dps``) from
    ``motion_start`` to ``motion_stop`` (default ``seconds`` − 8) and at rest otherwise; returned as a
    :class:`broad.Trial` (mag in µT, ``quat`` the exact truth in the magnetic-north frame of the simulated
    field, ``movement`` the motion window).  ``vertical``:
    mounted with its x axis up.  ``jitter``: the sample instants scatter by that fraction of a sample period
    (rms) while the data are stamped on the nominal grid.  ``gyr_hold`` / ``acc_hold``: the gyro (acc, mag) only
    updates every that many reads and repeats its value in between; ``gyr_new_hz`` / ``acc_new_hz``: it updates at
    that rate instead (not a divisor of ``rate``: the reads between updates vary), the new value read at the
    first read after each update.  ``arm``: the sensor sits this far (m, sensor
    axes) from the centre of rotation, which is at rest: its specific force gains the lever arm's linear
    acceleration ω̇ × r + ω × (ω × r)."""
    from imu_driver.common.quaternion import quat_integrate
    from imu_driver.sim.sensor import ErrorParams, ImuSimulator, interpolate_truth

    stop = seconds - 8.0 if motion_stop is None else motion_stop
    fine = 4000.0
    tf = np.arange(int(seconds * fine) + 2) / fine
    wf = _body_rates(tf, motion_start, stop, math.radians(amp_dps))
    q0 = (
        np.array([math.cos(-math.pi / 4), 0.0, math.sin(-math.pi / 4), 0.0])
        if vertical
        else np.array([1.0, 0.0, 0.0, 0.0])
    )
    qf = quat_integrate(q0, wf, 1.0 / fine)
    n = int(seconds * rate)
    rng = np.random.default_rng(seed + 1000)
    tk = np.arange(n) / rate + (rng.standard_normal(n) * jitter / rate if jitter > 0 else 0.0)
    tk = np.clip(tk, 0.0, tf[-1])
    tk_ns = np.round(tk * 1e9).astype(np.int64)
    la_f = None
    if arm is not None:
        r = np.asarray(arm, dtype=float)
        la_f = np.cross(np.gradient(wf, 1.0 / fine, axis=0), r) + np.cross(wf, np.cross(wf, r))
    q, om, _, la = interpolate_truth(
        np.round(tf * 1e9).astype(np.int64), qf, wf, np.full(tf.size, 25.0), tk_ns, lin_acc=la_f
    )
    err = ErrorParams(seed=seed, gyro_bias_turn_on_std=math.radians(0.5))
    sim = ImuSimulator("lsm9ds1", {"gyro_full_scale_dps": 500, "acc_full_scale_g": 4}, err)
    gyr = np.empty((n, 3))
    acc = np.empty((n, 3))
    mag = np.empty((n, 3))
    for k in range(n):
        s = sim.imu_sample(int(tk_ns[k]), q[k], om[k], 25.0, lin_acc=None if la is None else la[k])
        gyr[k] = s.gyr
        acc[k] = s.acc
        mag[k] = sim.mag_sample(int(tk_ns[k]), q[k]).mag * 1e6

    def first_read_of_update(f_new):
        bucket = np.floor(np.arange(n) / rate * f_new + 0.37)
        _, first = np.unique(bucket, return_index=True)
        return first[np.searchsorted(bucket[first], bucket)]

    if gyr_new_hz is not None:
        gyr = gyr[first_read_of_update(gyr_new_hz)]
    if acc_new_hz is not None:
        idx = first_read_of_update(acc_new_hz)
        acc = acc[idx]
        mag = mag[idx]
    if gyr_hold > 1:
        gyr = gyr[(np.arange(n) // gyr_hold) * gyr_hold]
    if acc_hold > 1:
        idx = (np.arange(n) // acc_hold) * acc_hold
        acc = acc[idx]
        mag = mag[idx]
    t = np.arange(n) / rate
    movement = (t >= motion_start) & (t <= stop)
    # the truth in the frame of the simulated field's magnetic north (ENU rotated about up by the declination, +4.5°
    # for the default Berlin field): a 9D filter can only find magnetic north, so a truth on true north would give
    # every filter the same constant heading error (in use, the node's ``declination`` parameter corrects it)
    decl = math.atan2(sim.b_enu[0], sim.b_enu[1])
    qd = np.array([math.cos(0.5 * decl), 0.0, 0.0, math.sin(0.5 * decl)])
    q = quat_mul(np.broadcast_to(qd, q.shape), q)
    return broad.Trial(name, float(rate), gyr, acc, mag, q, movement)


# ---- the matrix: every named variant against VQF per condition ----------------------------------------------
#: The reported figures: 6D inclination, 6D total (heading offset removed) and 9D total RMSE (deg).
FIGURES = ("6d_incl", "6d_total", "9d_total")


def _figures(q6, q9, trial) -> dict:
    m6 = broad.trial_metrics(q6, trial, "6d")
    out = {"6d_incl": m6["inclination_rmse_deg"], "6d_total": m6["total_rmse_deg"]}
    out["9d_total"] = broad.trial_metrics(q9, trial, "9d")["total_rmse_deg"] if q9 is not None else math.nan
    return out


def check_output(q, trial) -> str:
    """'' when the estimate is finite after its first valid row and moves while the truth moves; else the
    failure ('non-finite', 'frozen')."""
    q = np.asarray(q, dtype=float)
    fin = np.all(np.isfinite(q), axis=1)
    if not fin.any() or not fin[int(np.argmax(fin)) :].all():
        return "non-finite"
    mv = np.asarray(trial.movement, bool) & broad.valid_mask(trial.quat) & fin
    if mv.sum() > 2:
        d_est = np.abs(np.sum(q[mv][1:] * q[mv][:-1], axis=1))
        d_ref = np.abs(np.sum(trial.quat[mv][1:] * trial.quat[mv][:-1], axis=1))
        turn_est = np.sum(2 * np.arccos(np.clip(d_est, 0, 1)))
        turn_ref = np.sum(2 * np.arccos(np.clip(d_ref, 0, 1)))
        if turn_ref > 0.2 and turn_est < 0.5 * turn_ref:
            return "frozen"
    return ""


def run_variant(name: str, kw: dict, trial, modes=("6d", "9d")) -> tuple[dict, str]:
    """Figures and the output check of one named variant (``'vqf'`` = the peer) on one condition's trial."""
    from nmni_fusion.batch import estimate
    from . import peers

    def est(mag):
        if name == "vqf":
            return peers.run_vqf(trial.gyr, trial.acc, mag, trial.rate)
        return estimate(trial.gyr, trial.acc, mag, rate=trial.rate, **kw)

    q6 = est(None)
    q9 = est(trial.mag) if "9d" in modes else None
    fail = check_output(q6, trial) or (check_output(q9, trial) if q9 is not None else "")
    return _figures(q6, q9, trial), fail


#: BROAD started in motion: power-up this many s into the movement phase, scored from this many s after it.
IN_MOTION = dict(into=2.0, score_from=5.0)
#: Every condition of the matrix, in its order (the BROAD ones need the data).
BROAD_CONDITIONS = ("broad_in_motion", "broad_mountings")
CONDITIONS = BROAD_CONDITIONS + tuple(SCENES)
#: The seeds of the synthetic scenes (one scene per seed and condition).
SEEDS = (0, 1, 2)
#: The variants the goal is stated for, each with the same filter without the improvements.
IMPROVED = {"nmni_madgwick_improved": "nmni_madgwick", "nmni_mahony_improved": "nmni_mahony"}
#: The goal: the improved variants' figure at most this times VQF's on the same data.
GOAL = 1.1
FIGURE_TITLES = {
    "6d_incl": "6D inclination RMSE",
    "6d_total": "6D total RMSE (constant heading offset removed)",
    "9d_total": "9D total RMSE",
}
SMOKE = dict(trials=2, head_s=60.0, mountings="identity, the first pitch ±90° one, the last", seeds=1, scene_s=14.0)


def smoke_mountings() -> list[np.ndarray]:
    """The 3 mountings of a smoke run: identity, the first with the x axis vertical, the last of the 24."""
    ms = axis_mountings()
    return [ms[0], pitch90_mountings()[0], ms[-1]]


def conditions(trials, smoke: bool = False, seeds=SEEDS, log=None, skipped: list | None = None) -> dict:
    """``{condition: [trial, ...]}`` in :data:`CONDITIONS` order: BROAD cut to start in motion, BROAD in each of the
    24 axis-aligned mountings (trial names ``<trial>@<mounting index>``), and the synthetic scenes of
    :data:`SCENES` (``seeds`` each; names ``<scene>#<seed>``).  ``smoke``: 2 trials of at most 60 s, 3 mountings
    (:func:`smoke_mountings`), 1 seed, 14 s scenes.  A trial that cannot be started in motion is appended to
    ``skipped`` as ``"<condition>: <trial>: <reason>"`` and logged (never dropped silently).  ``log``: a callable
    taking one progress line."""
    say = log or (lambda line: None)
    out = {}
    if trials:
        use = trials[: SMOKE["trials"]] if smoke else list(trials)
        if smoke:
            use = [t.head(SMOKE["head_s"]) if t.duration > SMOKE["head_s"] else t for t in use]
        cut = []
        for t in use:
            try:
                cut.append(cut_in_motion(t, **IN_MOTION))
            except broad.BroadError as e:
                line = f"broad_in_motion: {t.name}: {e}"
                say(f"skipped {line}")
                if skipped is not None:
                    skipped.append(line)
        out["broad_in_motion"] = cut
        mounts = smoke_mountings() if smoke else axis_mountings()
        out["broad_mountings"] = [
            replace(mount(t, qm), name=f"{t.name}@{i}") for t in use for i, qm in enumerate(mounts)
        ]
        say(f"BROAD conditions: {len(cut)} trial(s) started in motion, {len(out['broad_mountings'])} mounted trial(s)")
    ss = tuple(seeds)[:1] if smoke else tuple(seeds)
    for name, kw in SCENES.items():
        t0 = time.perf_counter()
        out[name] = [
            scene(seed=s, name=f"{name}#{s}", **(dict(kw, seconds=SMOKE["scene_s"]) if smoke else kw)) for s in ss
        ]
        say(f"scene {name}: {len(ss)} seed(s) simulated in {time.perf_counter() - t0:.1f} s")
    return out


def run_matrix(variants, conds: dict, modes=("6d", "9d"), log=None) -> dict:
    """Run every variant on every trial of every condition.  ``variants`` = ``[(name, estimate kwargs), ...]``; VQF
    is added first as ``'vqf'``.  Returns::

        {'conditions': [...], 'variants': [...], 'metrics': FIGURES,
         'results': {cond: {variant: {figure: mean over the condition's trials}}},
         'runs': {cond: number of trials},
         'failures': {cond: {variant: ['<trial>: frozen' | '<trial>: non-finite', ...]}},
         'errors': {cond: {variant: ['<trial>: <Exception>: <message>', ...]}},
         'mounting_spread': {variant: {figure: {'deg': max - min over the mountings of one trial, worst trial,
                                                'trial': that trial}}}}

    A run that raises is recorded in ``errors`` (and logged at once), the others go on; the means of a cell with
    an error are ``nan`` (they would not be over the same trials as VQF's).  ``log``: a callable taking one
    progress line (one per condition and variant, and one per error)."""
    say = log or (lambda line: None)
    allv = [("vqf", {})] + [(n, kw) for n, kw in variants]
    res: dict = {}
    fails: dict = {}
    errors: dict = {}
    spread: dict = {v: {} for v, _ in allv}
    total = len(conds) * len(allv)
    done = 0
    t_start = time.perf_counter()
    for cname, trs in conds.items():
        res[cname], fails[cname], errors[cname] = {}, {}, {}
        for vname, kw in allv:
            t0 = time.perf_counter()
            rows, bad, err = {}, [], []
            for tr in trs:
                try:
                    fig, fail = run_variant(vname, kw, tr, modes)
                except Exception as e:  # one broken run must neither end the matrix nor vanish from it
                    msg = f"{tr.name}: {type(e).__name__}: {' '.join(str(e).split())}"
                    err.append(msg)
                    say(f"ERROR {cname} / {vname}: {msg}")
                    continue
                rows[tr.name] = fig
                if fail:
                    bad.append(f"{tr.name}: {fail}")
            if err or not rows:
                res[cname][vname] = {f: math.nan for f in FIGURES}
            else:
                res[cname][vname] = {f: float(np.nanmean([r[f] for r in rows.values()])) for f in FIGURES}
            if bad:
                fails[cname][vname] = bad
            if err:
                errors[cname][vname] = err
            if any("@" in n for n in rows):
                spread[vname] = _spread(rows)
            done += 1
            say(
                f"[{done}/{total}] {cname} / {vname}: {len(rows)}/{len(trs)} run(s) in {time.perf_counter() - t0:.1f} s"
                + (f", {len(bad)} frozen/non-finite" if bad else "")
                + (f", {len(err)} ERROR(S)" if err else "")
                + f" (elapsed {time.perf_counter() - t_start:.0f} s)"
            )
    return {
        "conditions": list(conds),
        "variants": [v for v, _ in allv],
        "metrics": list(FIGURES),
        "results": res,
        "runs": {c: len(t) for c, t in conds.items()},
        "failures": fails,
        "errors": errors,
        "mounting_spread": spread,
    }


def _spread(rows: dict) -> dict:
    """Per figure: the largest (max - min) over the mountings of one trial (rows named ``<trial>@<i>``)."""
    by: dict = {}
    for n, fig in rows.items():
        by.setdefault(n.split("@")[0], []).append(fig)
    out = {}
    for f in FIGURES:
        worst, trial = -1.0, ""
        for t, figs in by.items():
            v = np.array([x[f] for x in figs], dtype=float)
            if np.all(np.isnan(v)):
                continue
            d = float(np.nanmax(v) - np.nanmin(v))
            if d > worst:
                worst, trial = d, t
        out[f] = {"deg": worst if trial else math.nan, "trial": trial}
    return out


def _ratio(doc: dict, cond: str, variant: str, figure: str) -> float:
    x = doc["results"][cond][variant][figure]
    ref = doc["results"][cond]["vqf"][figure]
    if x is None or ref is None or not ref or not (math.isfinite(x) and math.isfinite(ref)):
        return math.nan
    return x / ref


def ratio_table(doc: dict, figure: str = "6d_incl") -> str:
    """Markdown table: one row per variant, one column per condition, the variant's ``figure`` as a ratio to
    VQF's on the same data (VQF's own figure in degrees in its row).  A cell whose run raised reads ``error``; a
    cell with a frozen or non-finite output is marked ``*`` (listed by :func:`failure_lines`)."""
    conds = doc["conditions"]
    lines = [f"| {figure} (ratio to VQF) | " + " | ".join(conds) + " |", "|---|" + "---:|" * len(conds)]
    for v in doc["variants"]:
        cells = []
        for c in conds:
            if v in doc.get("errors", {}).get(c, {}):
                cells.append("error")
                continue
            if v == "vqf":
                x = doc["results"][c][v][figure]
                cell = f"{x:.2f}°" if x is not None and math.isfinite(x) else "–"
            else:
                r = _ratio(doc, c, v, figure)
                cell = f"{r:.2f}" if math.isfinite(r) else "–"
            cells.append(cell + ("*" if v in doc.get("failures", {}).get(c, {}) else ""))
        lines.append(f"| {v} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def failure_lines(doc: dict) -> list[str]:
    """One line per condition and variant whose output froze or went non-finite, or whose run raised."""
    out = []
    for c in doc["conditions"]:
        for v, bad in doc.get("errors", {}).get(c, {}).items():
            out.append(f"ERROR {c} / {v}: " + "; ".join(bad[:3]) + (f" (+{len(bad) - 3} more)" if len(bad) > 3 else ""))
        for v, bad in doc.get("failures", {}).get(c, {}).items():
            out.append(f"FAIL {c} / {v}: " + "; ".join(bad[:3]) + (f" (+{len(bad) - 3} more)" if len(bad) > 3 else ""))
    return out


def goal_sentence(doc: dict, figure: str, variants=tuple(IMPROVED), goal: float = GOAL) -> str:
    """One sentence: per variant, the conditions where its ``figure`` is at most ``goal`` × VQF's and those where
    it is not (with the ratio)."""
    parts = []
    for v in variants:
        if v not in doc["variants"]:
            continue
        ok, no = [], []
        for c in doc["conditions"]:
            r = _ratio(doc, c, v, figure)
            if math.isfinite(r) and r <= goal:
                ok.append(f"`{c}`")
            else:
                no.append(f"`{c}` ({r:.2f})" if math.isfinite(r) else f"`{c}` (no figure)")
        parts.append(
            f"`{v}` meets it in {len(ok)} of {len(doc['conditions'])} conditions"
            + (f" ({', '.join(ok)})" if ok else "")
            + (f" and not in {', '.join(no)}" if no else "")
        )
    return f"{FIGURE_TITLES.get(figure, figure)}, goal ≤ {goal:g} × VQF: " + "; ".join(parts) + "."
