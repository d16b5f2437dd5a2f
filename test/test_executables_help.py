"""Every executable answers --help (node executables: with every parameter of their specs) and exits at once,
before anything starts (ptu-sim-bench used to publish /clock and play a 60 s profile); an unknown flag is one
line and exit 2."""

import pytest
import ast
import subprocess
import sys
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
PACKAGES = ["imu_driver", "nmni_fusion", "oacp_inclinometer", "redundancy_monitor", "ptu_reference"]


def _entry_points():
    out = {}
    for pkg in PACKAGES:
        tree = ast.parse((ROOT / pkg / "setup.py").read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "ENTRY_POINTS" for t in node.targets):
                for e in node.value.elts:
                    name, target = (x.strip() for x in ast.literal_eval(e).split("="))
                    out[name] = target
    return out


def _node_classes():
    """executable -> node class for the node executables (those started through node_main.run_node)."""
    from nmni_fusion.node import ImuComplementaryFilterNode, ImuFilterMadgwickNode
    from ptu_reference.bringup.suite_graph import SUITE_NODES
    import importlib

    out = {}
    for e in SUITE_NODES:
        mod, cls = e.cls.split(":")
        out[e.executable] = getattr(importlib.import_module(mod), cls)
    out["imu-filter-madgwick"] = ImuFilterMadgwickNode
    out["imu-complementary-filter"] = ImuComplementaryFilterNode
    return out


def _run_all(args, only=None):
    from imu_driver.common.ros_testing import checkout_env

    eps = [e for e in _entry_points() if only is None or e in only]
    env = checkout_env()  # this checkout's code, also where the installed scripts belong to another
    procs = {
        exe: subprocess.Popen(
            [str(BIN / exe)] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
        )
        for exe in eps
    }
    out = {}
    for exe, p in procs.items():
        try:
            so, se = p.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            p.kill()
            so, se = p.communicate()
            out[exe] = (None, so, se)
            continue
        out[exe] = (p.returncode, so, se)
    return out


@pytest.mark.slow
def test_every_executable_answers_help_with_its_parameters():
    res = _run_all(["--help"])
    nodes = _node_classes()
    assert set(nodes) <= set(res)
    for exe, (rc, so, se) in res.items():
        assert rc == 0, f"{exe} --help: rc {rc}\n{se[-2000:]}"
        assert so.strip().startswith("usage:"), exe
        if exe in nodes or exe == "imu-record":
            specs = nodes[exe].param_specs() if exe in nodes else nodes["imu-record"].param_specs()
            ros_name = getattr(nodes.get(exe), "ROS_NAME", None) or (lambda n: n)  # the drop-in's nmni.<name>
            for spec in specs:
                for name in spec.names():
                    assert f"  {ros_name(name)} = " in so, f"{exe} --help does not list {ros_name(name)}"
    assert "  gain = " in res["imu-filter-madgwick"][1]  # the imu_tools names too
    assert "  gain_acc = 0.01  " in res["imu-complementary-filter"][1]
    assert "  nmni.alpha = 0.99 " in res["imu-complementary-filter"][1]  # the suite's own names prefixed


@pytest.mark.slow
def test_node_executables_refuse_unknown_flags_in_one_line():
    nodes = _node_classes()
    res = _run_all(["--bogus-flag"], only=set(nodes))
    for exe in nodes:
        if exe == "imu-record":
            continue
        rc, so, se = res[exe]
        lines = [x for x in se.strip().splitlines() if x.strip()]
        assert rc == 2 and len(lines) == 1 and "unrecognized arguments: --bogus-flag" in lines[0], (exe, se)
