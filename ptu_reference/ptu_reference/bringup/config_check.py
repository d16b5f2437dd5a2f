"""Validation of a whole ``suite-bringup`` configuration BEFORE anything starts.

* :func:`load_config` reads one parameter file; a missing, unreadable, binary (non UTF-8) or malformed file is
  one :class:`~ptu_reference.bringup.run.ConfigError` line naming the file.
* :func:`validate_options` checks the bringup's own options (the ``suite_bringup`` section and the CLI flags)
  strictly: known keys only, exact types (``record: "false"`` is a string, not a bool, and is refused), numbers
  finite and > 0, ``disable`` / ``only`` lists of known node names, and an ``output`` whose parent directory
  can be created.
* :func:`validate_node_params` refuses a section for a node the suite does not run (a typo would silently
  configure nothing) and checks every node parameter in the files against the suite's parameter specs
  (type and range of the :class:`~imu_driver.common.params.ParamSpec` field of that name), so a bad value is
  refused before the first node is created instead of after ten nodes have started.

Every error is a ``ConfigError`` (a ``ValueError``): ``suite-bringup: error: <one line>``, exit 2.
"""

from __future__ import annotations

import importlib
import math
import os
from pathlib import Path
from typing import Any, Iterable

__all__ = ["load_config", "validate_options", "validate_node_params", "OPTION_TYPES", "validate_all"]

#: the bringup's own options: name -> (type, description)
OPTION_TYPES = {
    "profile": (str, "a profile name"),
    "duration": (float, "sim seconds > 0"),
    "rate_factor": (float, "a real-time factor > 0"),
    "output": (str, "a bag directory path"),
    "record": (bool, "true or false"),
    "disable": (list, "a list of node names"),
    "only": (list, "a list of node names"),
    "use_sim_time": (bool, "true or false"),
    "canopen_channel": (str, "'', 'channel_a' or 'channel_b'"),
    "sensors": (str, "'sim' or 'emulated'"),
}


def suite_entries() -> list:
    """Every node the bringup can run: the default graph plus the nodes of its optional routes."""
    from ptu_reference.bringup.suite_graph import (
        CANOPEN_CHANNELS,
        SENSOR_MODES,
        SUITE_NODES,
        with_canopen_route,
        with_sensors,
    )

    out, seen = [], set()
    graphs = [with_sensors(SUITE_NODES, m) for m in SENSOR_MODES]
    graphs += [with_canopen_route(SUITE_NODES, ch) for ch in CANOPEN_CHANNELS]
    for graph in graphs:
        for e in graph:
            if e.full_name not in seen:
                seen.add(e.full_name)
                out.append(e)
    return out


def _error(msg: str):
    from ptu_reference.bringup.config import ConfigError

    return ConfigError(msg)


def load_config(path: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """:func:`ptu_reference.bringup.run.load_param_file` with every failure as one ``ConfigError`` line."""
    from ptu_reference.bringup.config import ConfigError, load_param_file

    p = Path(path)
    try:
        return load_param_file(p)
    except ConfigError:
        raise
    except UnicodeDecodeError:
        raise _error(f"{p}: not a text (UTF-8) parameter file") from None
    except OSError as e:
        raise _error(f"{p}: cannot read: {e.strerror or e}") from None
    except RecursionError:
        raise _error(f"{p}: not a valid parameter file (nested too deeply)") from None
    except Exception as e:  # yaml constructor errors and the like
        text = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise _error(f"{p}: not a valid parameter file ({text})") from None


def _node_names() -> set[str]:
    entries = suite_entries()
    return {e.name for e in entries} | {e.full_name for e in entries} | {e.full_name.lstrip("/") for e in entries}


def validate_options(opts: dict[str, Any]) -> None:
    """Raise ``ConfigError`` for an unknown option, a value of the wrong type, or an unusable output path."""
    names = _node_names()
    for k, v in opts.items():
        if k not in OPTION_TYPES:
            raise _error(f"suite_bringup: unknown option {k!r}; known: {', '.join(OPTION_TYPES)}")
        t, what = OPTION_TYPES[k]
        if t is bool:
            if not isinstance(v, bool):
                raise _error(f"suite_bringup: option {k!r} must be {what}, got {v!r}")
        elif t is float:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)) or not v > 0:
                raise _error(f"suite_bringup: option {k!r} must be {what}, got {v!r}")
        elif t is str:
            if not isinstance(v, str):
                raise _error(f"suite_bringup: option {k!r} must be {what}, got {v!r}")
        elif t is list:
            if not isinstance(v, (list, tuple)) or not all(isinstance(x, str) for x in v):
                raise _error(f"suite_bringup: option {k!r} must be {what}, got {v!r}")
            unknown = [x for x in v if x.strip() and x.strip() not in names]
            if unknown:
                raise _error(
                    f"suite_bringup: option {k!r}: unknown node {unknown[0]!r}; known: "
                    + ", ".join(sorted(n for n in names if not n.startswith("/")))
                )
    out = opts.get("output")
    if out:
        _check_output(Path(out))


def _check_output(path: Path) -> None:
    if path.exists():
        raise _error(f"--output {path} exists already")
    parent = path.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise _error(f"--output {path}: cannot create {parent}: {e.strerror or e}") from None
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise _error(f"--output {path}: {parent} is not a writable directory")


def _spec_infos(entries: Iterable) -> dict[str, list]:
    """``{parameter name: [ParamInfo, ...]}`` over every ParamSpec of the given node entries' modules."""
    from imu_driver.common.params import loaded_spec_infos

    for e in entries:
        mod = e.cls.partition(":")[0]
        try:
            importlib.import_module(mod)
        except ImportError:
            continue
    infos: dict[str, list] = {}
    for _, i in loaded_spec_infos():
        infos.setdefault(i.name, []).append(i)
    return infos


def validate_node_params(files: list[dict[str, dict]], entries: Iterable | None = None) -> None:
    """Every ``name: value`` in the node sections of the files must pass the type/range check of a spec field
    of that name (unknown names are left to the node, which warns and reports them in diagnostics)."""
    entries = list(entries) if entries is not None else suite_entries()
    infos = _spec_infos(entries)
    from imu_driver.common.rcl_params import key_matches

    fqns = sorted({e.full_name for e in entries})
    for f in files:
        for node_key, params in f.items():
            # rcl matching (fully qualified names, '*' and '**' wildcards): a key that reaches no node of the
            # suite would silently configure nothing
            if not any(key_matches(node_key, fqn) for fqn in fqns):
                raise _error(
                    f"no node of the suite matches {node_key!r} in the config (keys follow rcl: fully "
                    f"qualified names, '*'/'**' wildcards); nodes: " + ", ".join(fqns)
                )
            for name, value in params.items():
                if name in ("use_sim_time",):
                    if not isinstance(value, bool):
                        raise _error(f"{node_key}: parameter 'use_sim_time' must be true or false, got {value!r}")
                    continue
                cands = infos.get(name)
                if not cands:
                    continue
                errors = []
                for i in cands:
                    try:
                        i.check(tuple(value) if isinstance(value, list) and i.type in (tuple, list) else value)
                        errors = None
                        break
                    except ValueError as e:
                        errors.append(str(e))
                if errors:
                    raise _error(f"{node_key}: {errors[0]}")


def validate_all(files: list[dict[str, dict]], opts: dict[str, Any]) -> None:
    validate_options(opts)
    validate_node_params(files)
