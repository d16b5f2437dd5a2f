"""``suite-bringup``: the whole suite in one process, every node in one executor (simulated bench by default).

Usage::

    suite-bringup [--config YAML] [--profile NAME] [--duration S] [--rate-factor F] [--output DIR]
                  [--no-record] [--only a,b] [--quiet] [--foxglove [PORT]]

* Nodes come from :data:`ptu_reference.bringup.suite_graph.SUITE_NODES` ("module:Class" strings, namespaces,
  remappings).  Optional nodes (fusion instances, inclinometers, monitor) are added when their classes import;
  otherwise a one-line notice is logged and the suite runs without them.
* ``--sensors emulated`` (or ``sensors: emulated`` in the ``suite_bringup`` section) runs the sensors as the
  hardware driver nodes (``imu-lsm9ds1``, ``imu-lis2dw12``) with ``bus: emulated``: real driver code, emulated
  chips (:data:`ptu_reference.bringup.suite_graph.DRIVER_SENSOR_NODES`).
* Managed (lifecycle) nodes -- the bench, the hardware driver nodes, the CANopen reader -- are configured and
  activated as they are created (graph order); one that does not reach active is a one-line error (exit 2),
  or a notice if it is optional.
  ``suite lifecycle NODE ...`` changes their state while the suite runs.
* ``--config`` is a standard ROS 2 parameter file: ``node_name: {ros__parameters: {...}}``; keys may be
  ``name``, ``/name``, ``ns/name``, ``/ns/name`` or the ``/**`` wildcard (applied to every node first), also
  nested as ``/ns: {name: {ros__parameters: ...}}``.  An optional ``suite_bringup: ros__parameters:`` section
  takes the CLI options as parameters (``profile``, ``duration``, ``rate_factor``, ``output``, ``record``,
  ``disable`` = list of node full names or names, ``canopen_channel`` = "channel_a"/"channel_b" to route that
  inclinometer through CANopen: device -> bus -> reader, :func:`ptu_reference.bringup.suite_graph.with_canopen_route`).
  CLI flags win over the file.
* The run ends when the profile is finished (or after ``--duration`` sim seconds, the bench then holding its
  last pose), or on Ctrl-C / SIGTERM; the recorder then takes every delivered message and finalises the bag,
  whose path is printed.  Exit status 0; a bad parameter or config gives ``suite-bringup: error: ...`` and 2.
* The bag is timed as ``ros2 bag record --use-sim-time``: log time = sim time at receipt, publish time = the
  middleware's source timestamp (the publisher's system clock); the recorder gets it under this EventsExecutor
  (:class:`imu_driver.common.info_subscription.InfoSubscription`).  Messages without one (publish time = log time)
  are counted in the "bag written" line.
* A compact status line (every wall second, at most 80 columns; fields that do not fit are left out whole,
  never cut): sim time with the achieved / requested real-time factor, rate per topic (sim Hz), the worst
  diagnostic level with the node(s) reporting it, the calibration each inclinometer uses
  (``cal LUT (sim bench)``), the reference angles.  The default real-time factor is 1x; when the machine does not
  keep the requested factor (below 90 % for 5 s) one WARN line says so, once.
* At the end one summary: samples per topic, drops (samples missing between header stamps), the diagnostics
  levels seen while the sensors ran (with the status names that were not OK; what nodes reported before the first
  sensor sample or before their clock started, waiting for the bench, on a line of its own), the levels at the
  end, the bag's path and size.
* ``--foxglove [PORT]`` adds the Foxglove bridge (``imu_driver.tools.foxglove_bridge``) on 127.0.0.1:PORT.
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import math
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

from imu_driver.common import rcl_params

from ptu_reference.bringup.config import ConfigError, load_param_file, overrides_for, package_param_file  # noqa: F401
from ptu_reference.bringup.config_check import load_config, validate_all
from ptu_reference.bringup.paths import DEFAULT_CONFIG
from ptu_reference.bringup.sim_calibration import describe as describe_calibration, resolve_config_paths
from ptu_reference.bringup.suite_graph import SUITE_NODES, NodeEntry, instance_defaults, with_canopen_route
from ptu_reference.bringup.suite_graph import with_sensors

__all__ = ["main", "load_param_file", "overrides_for", "Bringup", "DEFAULT_CONFIG"]

PROG = "suite-bringup"


def _float_params() -> set[str]:
    """Names declared as float by any loaded ParamSpec (YAML '2' must become 2.0 for a double parameter)."""
    from imu_driver.common.params import loaded_spec_infos

    names = {i.name for _, i in loaded_spec_infos() if i.type is float}
    return names


def _to_parameters(values: dict[str, Any], floats: set[str]):
    from rclpy.parameter import Parameter

    out = []
    for k, v in values.items():
        if isinstance(v, list):
            if v and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
                v = [float(x) for x in v]
        elif isinstance(v, int) and not isinstance(v, bool) and k in floats:
            v = float(v)
        out.append(Parameter(k, value=v))
    return out


# ---- the bringup --------------------------------------------------------------------------------------
class Bringup:
    """Creates the nodes (without spinning).  ``nodes``: {full name: node}; ``skipped``: {full name: reason}."""

    def __init__(self, *, context=None, files: list[dict] | None = None, options: dict | None = None, log=print):
        self.context = context
        self.files = files or []
        self.options = options or {}
        self.log = log
        self.nodes: dict[str, Any] = {}
        self.entries: list[NodeEntry] = []
        self.skipped: dict[str, str] = {}
        self.bench = None
        self.recorder = None

    def _class(self, entry: NodeEntry):
        mod, _, name = entry.cls.partition(":")
        return getattr(importlib.import_module(mod), name)

    def create(self) -> None:
        opts = self.options
        disabled = set(opts.get("disable") or [])
        only = set(opts.get("only") or [])
        floats = None
        planned = []
        try:
            graph = with_sensors(SUITE_NODES, opts.get("sensors"))
            graph = with_canopen_route(graph, opts.get("canopen_channel") or "")
        except ValueError as ex:
            raise ConfigError(str(ex)) from None
        for e in graph:
            if e.full_name in disabled or e.name in disabled:
                self.skipped[e.full_name] = "disabled"
                continue
            if only and not (e.full_name in only or e.name in only or e.name in ("ptu_bench", "recorder")):
                self.skipped[e.full_name] = "not selected"
                continue
            if e.name == "recorder" and not opts.get("record", True):
                self.skipped[e.full_name] = "recording off"
                continue
            try:
                cls = self._class(e)
            except Exception as ex:  # noqa: BLE001 - optional packages may be missing or half-written
                if not e.optional:
                    raise ConfigError(f"{e.full_name}: cannot import {e.cls}: {ex}") from None
                self.skipped[e.full_name] = f"{e.cls} not importable ({type(ex).__name__}: {ex})"
                self.log(f"notice: {e.full_name} skipped: {self.skipped[e.full_name]}")
                continue
            planned.append((e, cls))
        floats = _float_params()
        running = [e for e, _ in planned]
        for e, cls in planned:
            sources = [package_param_file(e), {e.full_name: instance_defaults(e, running)}] + list(self.files)
            vals = resolve_config_paths(rcl_params.resolve(e.full_name, sources))
            if e.name == "ptu_bench":
                if opts.get("profile"):
                    vals["profile"] = opts["profile"]
                if opts.get("rate_factor"):
                    vals["real_time_factor"] = float(opts["rate_factor"])
                if opts.get("duration"):
                    vals["on_end"] = "hold"
            if e.name == "recorder":
                if opts.get("output"):
                    vals["output"] = str(opts["output"])
                elif not vals.get("output"):
                    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
                    prof = opts.get("profile") or overrides_for(SUITE_NODES[0], self.files).get("profile", "bench")
                    vals["output"] = str(Path("out") / f"bench_{prof}_{stamp}")
            kwargs = dict(parameter_overrides=_to_parameters(vals, floats))
            if self.context is not None:
                kwargs["context"] = self.context
            if e.namespace:
                kwargs["namespace"] = e.namespace
            if e.remaps:
                args = ["--ros-args"]
                for a, b in e.remaps.items():
                    args += ["-r", f"{a}:={b}"]
                kwargs["cli_args"] = args
            from rclpy.exceptions import ParameterException

            try:
                node = cls(node_name=e.name, **kwargs)
            except (ValueError, ParameterException) as ex:
                raise ConfigError(f"{e.full_name}: {ex}") from None
            except Exception as ex:  # noqa: BLE001
                if not e.optional:
                    raise
                self.skipped[e.full_name] = f"failed to start ({type(ex).__name__}: {ex})"
                self.log(f"notice: {e.full_name} skipped: {self.skipped[e.full_name]}")
                continue
            if not self._activate(e, node):
                continue
            self.nodes[e.full_name] = node
            self.entries.append(e)
            if e.name == "ptu_bench":
                self.bench = node
            if e.name == "recorder":
                self.recorder = node

    def _activate(self, e: NodeEntry, node) -> bool:
        """A managed (lifecycle) node is configured and activated as it is created (graph order: the CANopen
        device answers before its reader configures; the bench starts its ``start_delay_s`` first, as a plain node
        did).  A failure is a ConfigError (one line), or a skip if the node is optional."""
        from imu_driver.common.lifecycle import ManagedDeviceNode

        if not isinstance(node, ManagedDeviceNode) or node.is_active:
            return True
        if node.bring_up():
            return True
        why = f"not activated ({node.lc_state}): {node.lc_error or 'transition failed'}"
        node.destroy_node()
        if not e.optional:
            raise ConfigError(f"{e.full_name}: {why}")
        self.skipped[e.full_name] = why
        self.log(f"notice: {e.full_name} skipped: {why}")
        return False

    def destroy(self) -> None:
        if self.recorder is not None:
            self.recorder.close()
        for n in self.nodes.values():
            try:
                n.destroy_node()
            except Exception:  # noqa: BLE001
                pass


class StatusLine:
    """Counts messages per topic and keeps the latest angles and diagnostic levels (generic, by topic).

    :meth:`line` is at most :data:`WIDTH` columns and drops whole fields when they do not fit (never cuts one):
    time and diagnostics first, then the calibration, the rates topic by topic, the reference angles.
    :meth:`check_factor` WARNs once when the machine does not keep the real-time factor; :meth:`summary` is
    the end-of-run report (samples, drops, diagnostics levels seen, the bag's path and size)."""

    def __init__(self, node, entries: list[NodeEntry]):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Vector3Stamped
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import Imu, MagneticField

        self.node = node
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.counts: dict[str, int] = {}
        self.prev: dict[str, int] = {}
        self.angles: dict[str, tuple] = {}
        self.levels: dict[str, int] = {}
        self.seen_levels: dict[int, set[str]] = {}  # level -> status names that reported it during the run
        # ... and before the data (before the first sensor sample, or stamped by a node whose clock has not started)
        self.seen_before_data: dict[int, set[str]] = {}
        self.first_sample = False
        self.calibrations: dict[str, str] = {}
        self.gaps: dict[str, int] = {}  # samples missing in the header-stamp sequence, per topic
        self._last_stamp: dict[str, int] = {}
        self._periods: dict[str, list[int]] = {}
        self.factor_warned = False
        self._slow_seconds = 0
        rate_topics = {"/imu/data_raw": Imu, "/imu/mag": MagneticField, "/ptu/rpy": Vector3Stamped}
        for e in entries:
            for t in e.outputs:
                if t.endswith("imu/data_raw"):
                    rate_topics["/" + t] = Imu
        for t, typ in rate_topics.items():
            self.counts[t] = 0
            node.create_subscription(typ, t, lambda m, t=t: self._count(t, m), qos)
        angle_topics = [
            t
            for e in entries
            for t in e.outputs
            if t.endswith("imu/rpy") or t.endswith("inclination") or t == "ptu/rpy"
        ]
        for t in angle_topics:
            node.create_subscription(Vector3Stamped, "/" + t, lambda m, t=t: self._angle(t, m), qos)
        node.create_subscription(DiagnosticArray, "/diagnostics", self._diag, qos)
        self.t_prev = None
        self.wall_prev = time.monotonic()

    def _count(self, t, m) -> None:
        self.first_sample = True
        self.counts[t] += 1
        self._gap(t, m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
        if t == "/ptu/rpy":
            self._angle("ptu/rpy", m)

    def _gap(self, t: str, ns: int) -> None:
        """Drops = samples missing between consecutive header stamps, against the topic's nominal period (the
        median of its first 50 periods)."""
        last = self._last_stamp.get(t)
        self._last_stamp[t] = ns
        if last is None or ns <= last:
            return
        dt = ns - last
        per = self._periods.setdefault(t, [])
        if len(per) < 50:
            per.append(dt)
            return
        nominal = sorted(per)[len(per) // 2]
        if nominal > 0 and dt > 1.5 * nominal:
            self.gaps[t] = self.gaps.get(t, 0) + int(round(dt / nominal)) - 1

    def _angle(self, t, m) -> None:
        self.angles[t] = (m.vector.x, m.vector.y, m.vector.z)

    def _diag(self, arr) -> None:
        # before the data: no sensor sample yet, or the reporting node has no time yet (on sim time its clock reads
        # zero until its first /clock, and its statuses are stamped so)
        stamp = arr.header.stamp
        before = not self.first_sample or (stamp.sec == 0 and stamp.nanosec == 0)
        for s in arr.status:
            lv = s.level
            self.levels[s.name] = int.from_bytes(lv, "little") if isinstance(lv, bytes) else int(lv)
            seen = self.seen_before_data if before else self.seen_levels
            seen.setdefault(self.levels[s.name], set()).add(s.name)
            cal = next((kv.value for kv in s.values if kv.key == "calibration"), None)
            if cal is not None:
                self.calibrations[s.hardware_id or s.name] = describe_calibration(cal)

    WIDTH = 80
    _RANK = {0: 0, 1: 1, 3: 2, 2: 3}  # OK < WARN < STALE < ERROR
    _LEVEL = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}

    @staticmethod
    def _short(name: str) -> str:
        return name.strip("/").replace("channel_", "ch_")

    def diag_summary(self) -> str:
        """Worst level and the node(s) reporting it (``ch_a/inclinometer``), then the count of lesser non-OK."""
        if not self.levels:
            return "diag --"
        per_node: dict[str, int] = {}
        for name, lv in self.levels.items():
            node = name.split(": ", 1)[0]
            if self._RANK.get(lv, 3) >= self._RANK.get(per_node.get(node, 0), 0):
                per_node[node] = lv
        worst = max(per_node.values(), key=lambda v: self._RANK.get(v, 3))
        if worst == 0:
            return f"diag OK ({len(per_node)} nodes)"
        who = sorted(self._short(n) for n, lv in per_node.items() if lv == worst)
        text = f"diag {self._LEVEL.get(worst, '?')} {who[0]}" + (f" +{len(who) - 1}" if len(who) > 1 else "")
        for lv in (2, 3, 1):
            n = sum(1 for v in per_node.values() if v == lv)
            if lv != worst and n and self._RANK[lv] < self._RANK.get(worst, 3):
                text += f", {n} {self._LEVEL[lv]}"
        return text

    def line(self, sim_s: float, rtf: float) -> str:
        """One status line of at most :data:`WIDTH` (80) columns.  Fields in display order: time, rates,
        diagnostics, calibration, reference angles; when they do not all fit, whole fields are left out (the
        reference, then rates from the last, then the calibration), never cut: time and diagnostics stay."""
        wall = time.monotonic()
        dt = None if self.t_prev is None else sim_s - self.t_prev
        achieved = dt / (wall - self.wall_prev) if dt is not None and wall > self.wall_prev else 0.0
        self.wall_prev = wall
        self.achieved = achieved
        head = f"t={sim_s:6.1f}s x{achieved:.1f}/{rtf:g}"
        rates = []
        for t, c in self.counts.items():
            d = c - self.prev.get(t, 0)
            self.prev[t] = c
            short = (
                t.strip("/")
                .replace("/imu/data_raw", "")
                .replace("imu/data_raw", "imu")
                .replace("imu/mag", "mag")
                .replace("ptu/rpy", "ref")
                .replace("channel_", "ch")
            )
            rates.append(f"{short} {d / dt:.0f}" if dt and dt > 0 else f"{short} -")
        self.t_prev = sim_s
        diag = self.diag_summary()
        cal = ("cal " + ", ".join(sorted(set(self.calibrations.values())))) if self.calibrations else None
        ref = self.angles.get("ptu/rpy")
        ref_txt = ("ref " + "/".join(f"{math.degrees(v):.0f}" for v in ref)) if ref is not None else None
        return self.fit(head, rates, diag, cal, ref_txt)

    @classmethod
    def fit(cls, head: str, rates: list[str], diag: str, cal: str | None = None, ref: str | None = None) -> str:
        """Join the fields ``head | rates Hz | diag | cal | ref`` within :data:`WIDTH`, leaving out whole fields."""

        def render(n_rates: int, with_cal: bool, with_ref: bool) -> str:
            parts = [head]
            if n_rates:
                parts.append(" ".join(rates[:n_rates]) + " Hz")
            parts.append(diag)
            if with_cal and cal:
                parts.append(cal)
            if with_ref and ref:
                parts.append(ref)
            return " | ".join(parts)

        with_cal = bool(cal) and len(render(0, True, False)) <= cls.WIDTH
        n_rates = 0  # rates are kept as a prefix: left out from the last
        while n_rates < len(rates) and len(render(n_rates + 1, with_cal, False)) <= cls.WIDTH:
            n_rates += 1
        with_ref = bool(ref) and len(render(n_rates, with_cal, True)) <= cls.WIDTH
        return render(n_rates, with_cal, with_ref)

    def check_factor(self, requested: float, elapsed_wall_s: float) -> str | None:
        """A one-time WARN text when the achieved real-time factor stayed below 90 % of the requested one for 5
        status seconds in a row (after the first 3 s of start-up), else None."""
        if self.factor_warned or elapsed_wall_s < 3.0:
            return None
        a = getattr(self, "achieved", 0.0)
        self._slow_seconds = self._slow_seconds + 1 if 0.0 < a < 0.9 * requested else 0
        if self._slow_seconds < 5:
            return None
        self.factor_warned = True
        return (
            f"WARN: this machine keeps x{a:.1f} of the requested real-time factor x{requested:g} "
            f"({os.cpu_count()} CPUs): the run takes {requested / a:.1f}x longer in wall time; samples are "
            f"not lost (the bench plays by sim time).  Use --rate-factor {max(0.1, round(a * 0.8, 1)):g} "
            f"or lower to run at a steady factor."
        )

    def _levels_text(self, by_level: dict[int, set[str]]) -> str:
        """``OK 12 status; WARN 1 (ch_a/inclinometer: inclination)``: each level with its count, the non-OK ones with
        (at most four of) their names."""
        parts = []
        for lv in (0, 1, 2, 3):
            names = by_level.get(lv)
            if not names:
                continue
            if lv == 0:
                parts.append(f"OK {len(names)} status")
            else:
                shown = sorted(self._short(n) for n in names)
                parts.append(
                    f"{self._LEVEL[lv]} {len(names)} ({', '.join(shown[:4])}"
                    + (f" +{len(shown) - 4}" if len(shown) > 4 else "")
                    + ")"
                )
        return "; ".join(parts)

    def summary(self, bag_path=None) -> list[str]:
        """End-of-run report lines: samples per topic, drops, the diagnostics levels seen while the sensors ran (and,
        apart, those reported before the data), the levels at the end, the bag's path and size."""
        out = []
        samples = ", ".join(f"{t.strip('/')} {c}" for t, c in self.counts.items())
        out.append(f"samples: {samples or 'none'}")
        drops = sum(self.gaps.values())
        if drops:
            out.append(
                "drops: "
                + ", ".join(f"{t.strip('/')} {n}" for t, n in sorted(self.gaps.items()) if n)
                + " (samples missing between header stamps)"
            )
        else:
            out.append("drops: 0 (no gap in any sample stream's header stamps)")
        if self.seen_levels:
            out.append("diagnostics seen: " + self._levels_text(self.seen_levels))
        else:
            out.append("diagnostics seen: none received")
        before = {lv: n for lv, n in self.seen_before_data.items() if lv != 0}
        if before:
            out.append(
                "diagnostics before the data (nodes waiting for the bench or its clock): " + self._levels_text(before)
            )
        if self.levels:
            at_end: dict[int, set[str]] = {}
            for name, lv in self.levels.items():
                at_end.setdefault(lv, set()).add(name)
            out.append("diagnostics at the end: " + self._levels_text(at_end))
        from imu_driver.common import jit_fallback

        k = jit_fallback.status()
        if k["kernels"] != "compiled":  # the run was slower than real time because of it: say so
            out.append(f"kernels: {k['kernels']} (an empty numba cache; python -m ptu_reference.warm fills it)")
        if bag_path is not None:
            p = Path(bag_path)
            size = (
                sum(f.stat().st_size for f in p.rglob("*") if f.is_file())
                if p.is_dir()
                else (p.stat().st_size if p.exists() else 0)
            )
            out.append(f"bag: {p} ({_human_size(size)})")
        return out


def _human_size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024.0
    return f"{n} B"


def _parse(argv):
    ap = argparse.ArgumentParser(prog=PROG, description="run the suite (simulated bench) in one process")
    ap.add_argument(
        "--config",
        action="append",
        default=None,
        help=f"ROS 2 parameter YAML (repeatable; default {DEFAULT_CONFIG.name})",
    )
    ap.add_argument("--profile", default=None, help="bench motion profile (see imu_driver.sim.profiles.PROFILES)")
    ap.add_argument("--duration", type=float, default=None, help="stop after this many sim seconds")
    ap.add_argument("--rate-factor", type=float, default=None, help="real-time factor of the bench")
    ap.add_argument("--output", default=None, help="bag directory to create (default ./out/bench_<profile>_<time>)")
    ap.add_argument("--no-record", action="store_true", help="do not record a bag")
    ap.add_argument("--only", default=None, help="comma-separated node names to run (bench+recorder always)")
    ap.add_argument("--quiet", action="store_true", help="no status line")
    ap.add_argument(
        "--foxglove",
        nargs="?",
        type=int,
        const=8765,
        default=None,
        metavar="PORT",
        help="also serve a Foxglove WebSocket live view on 127.0.0.1:PORT (default 8765)",
    )
    ap.add_argument(
        "--sensors",
        default=None,
        choices=("sim", "emulated"),
        help="sim: simulated sensor nodes; emulated: the hardware driver nodes on emulated chips",
    )
    return ap.parse_args(argv)


def _fail(msg: str) -> int:
    print(f"{PROG}: error: {msg.splitlines()[0]}", file=sys.stderr)
    return 2


def main(args=None) -> int:
    argv = list(sys.argv[1:] if args is None else args)
    ns = _parse(argv)
    try:
        files = [load_config(p) for p in (ns.config or [str(DEFAULT_CONFIG)])]
    except ConfigError as e:
        return _fail(str(e))
    opts: dict[str, Any] = {}
    for f in files:
        opts.update(f.pop("/suite_bringup", {}) or {})
    if ns.profile:
        opts["profile"] = ns.profile
    if ns.duration is not None:
        if not ns.duration > 0:
            return _fail(f"--duration must be > 0, got {ns.duration}")
        opts["duration"] = ns.duration
    if ns.rate_factor is not None:
        if not ns.rate_factor > 0:
            return _fail(f"--rate-factor must be > 0, got {ns.rate_factor}")
        opts["rate_factor"] = ns.rate_factor
    if ns.output:
        if Path(ns.output).exists():
            return _fail(f"--output {ns.output} exists already")
        opts["output"] = ns.output
    if ns.no_record:
        opts["record"] = False
    if ns.sensors:
        opts["sensors"] = ns.sensors
    if ns.only:
        opts["only"] = [x.strip() for x in ns.only.split(",") if x.strip()]
    try:
        validate_all(files, opts)  # the whole config, before anything starts
    except ConfigError as e:
        return _fail(str(e))
    if opts.get("profile"):
        from imu_driver.sim.profiles import PROFILES

        if opts["profile"] not in PROFILES:
            return _fail(
                f"parameter 'profile': {opts['profile']!r} is not allowed; allowed values: "
                + ", ".join(repr(p) for p in PROFILES)
            )

    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node

    rclpy.init(args=["suite-bringup"], signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = {"flag": False}

    def _sig(_n, _f):
        stop["flag"] = True

    old = (signal.signal(signal.SIGINT, _sig), signal.signal(signal.SIGTERM, _sig))
    b = Bringup(files=files, options=opts, log=lambda m: print(m, file=sys.stderr))
    ex = None
    rc = 0
    try:
        try:
            b.create()
        except ConfigError as e:
            return _fail(str(e))
        if b.bench is None:
            return _fail("the bench node is disabled; nothing drives the suite")
        status_node = Node("bringup_status", parameter_overrides=[])
        status = StatusLine(status_node, b.entries)
        ex = EventsExecutor()
        for n in list(b.nodes.values()) + [status_node]:
            ex.add_node(n)
        if ns.foxglove is not None:
            from ptu_reference.bringup.live_view import add_foxglove_bridge

            try:
                b.nodes["/foxglove_bridge"] = add_foxglove_bridge(ex, ns.foxglove, files)
            except ValueError as e:
                return _fail(str(e))
        running = ", ".join(b.nodes)
        print(f"{PROG}: running {len(b.nodes)} nodes: {running}", file=sys.stderr)
        if b.recorder is not None:
            print(f"{PROG}: recording to {b.recorder.output}", file=sys.stderr)
        start_sim = b.bench.core.bench.start_time_s
        duration = opts.get("duration")
        tty = sys.stderr.isatty()
        t_start_wall = time.monotonic()
        next_status = time.monotonic() + 1.0
        while not stop["flag"]:
            ex.spin_once(timeout_sec=0.02)
            sim_elapsed = b.bench.sim_time_s - start_sim
            if b.bench.finished or (duration is not None and sim_elapsed >= duration):
                break
            if not ns.quiet and time.monotonic() >= next_status:
                next_status = time.monotonic() + 1.0
                rtf = b.bench.core.bench.real_time_factor
                line = status.line(b.bench.sim_time_s, rtf)
                print(("\r" + line + "\x1b[K") if tty else line, end="" if tty else "\n", file=sys.stderr, flush=True)
                warn = status.check_factor(rtf, time.monotonic() - t_start_wall)
                if warn:
                    print(("\n" if tty else "") + f"{PROG}: {warn}", file=sys.stderr, flush=True)
        # deliver what is in flight to the recorder, then finalise.  Only the recorder spins meanwhile: with the
        # bench stopped, the clock stands still, and the monitor (and the status line) would otherwise report the
        # channels stale during this second, as if the run had failed at its end
        b.bench.timer.cancel()
        for n in list(b.nodes.values()) + [status_node]:
            if n is not b.recorder:
                ex.remove_node(n)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)
        if tty and not ns.quiet:
            print(file=sys.stderr)
        path = None
        if b.recorder is not None:
            path = b.recorder.close()
            n = b.recorder.message_count
            nf = b.recorder.publish_time_fallbacks
            fallback = f", {nf} without a middleware publish time (publish time = log time)" if nf else ""
            print(
                f"{PROG}: bag written: {path} ({n} messages{fallback}); read it back with: imu-replay {path} --offline"
            )
        print(
            f"{PROG}: done at sim time {b.bench.sim_time_s - start_sim:.2f} s "
            f"({'interrupted' if stop['flag'] else 'finished'}) in {time.monotonic() - t_start_wall:.1f} s wall",
            file=sys.stderr,
        )
        for ln in status.summary(path):  # one summary at the end
            print(f"{PROG}: {ln}", file=sys.stderr)
    finally:
        signal.signal(signal.SIGINT, old[0])
        signal.signal(signal.SIGTERM, old[1])
        b.destroy()
        if ex is not None:
            try:
                ex.shutdown(timeout_sec=1.0)
            except Exception:  # noqa: BLE001
                pass
        if rclpy.ok():
            rclpy.shutdown()
    return rc
