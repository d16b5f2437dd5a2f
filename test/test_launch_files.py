"""Launch files stay in sync with the bringup registry: same nodes, existing executables and parameter files.

``launch`` cannot be installed here, so the files are parsed as Python ASTs, not executed.
"""
import ast
import re
from pathlib import Path

import pytest

from ptu_reference.suite_graph import SUITE_NODES

ROOT = Path(__file__).resolve().parent.parent
LAUNCH_FILES = [ROOT / "ptu_reference" / "launch" / "suite.launch.py", ROOT / "imu_driver" / "launch" / "sim_sensors.launch.py"]


def _entry_points(pkg):
    text = (ROOT / pkg / "setup.py").read_text()
    block = text.split("ENTRY_POINTS = [", 1)[1].split("]", 1)[0]
    return {m.group(1): m.group(2) for m in re.finditer(r'"\s*([\w.-]+)\s*=\s*([\w.:]+)\s*"', block)}


def _nodes(path):
    tree = ast.parse(path.read_text())
    out = []
    for n in ast.walk(tree):
        if isinstance(n, ast.Call) and getattr(n.func, "id", None) == "Node":
            kw = {k.arg: k.value for k in n.keywords}
            lit = {k: ast.literal_eval(v) for k, v in kw.items() if k in ("package", "executable", "name", "namespace")}
            remaps = kw.get("remappings")
            lit["remaps"] = remaps
            out.append(lit)
    return tree, out


def _module_path(mod):
    p = ROOT / mod.split(".")[0] / Path(*mod.split(".")) .with_suffix(".py")
    return p


def test_suite_launch_mirrors_the_bringup_registry():
    _, nodes = _nodes(LAUNCH_FILES[0])
    got = sorted((n["package"], n["executable"], n["name"], n.get("namespace", "")) for n in nodes)
    want = sorted((e.package, e.executable, e.name, e.namespace) for e in SUITE_NODES)
    assert got == want


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda p: p.name)
def test_executables_exist(path):
    _, nodes = _nodes(path)
    assert nodes
    pending = []
    for n in nodes:
        eps = _entry_points(n["package"])
        entry = next(e for e in SUITE_NODES if (e.package, e.executable) == (n["package"], n["executable"]))
        mod = entry.cls.split(":")[0]
        registered = [k for k, v in eps.items() if v.split(":")[0] == mod]
        if entry.optional and (not _module_path(mod).exists() or not registered):
            pending.append(f"{mod} not written / not registered as a console script yet (optional {entry.name})")
            continue
        assert n["executable"] in eps, (f"{n['executable']} missing from {n['package']}/setup.py ENTRY_POINTS; "
                                        f"scripts for {mod}: {registered} (update suite_graph + launch file)")
        target = eps[n["executable"]]
        assert _module_path(target.split(":")[0]).exists(), target
    if pending:
        pytest.xfail("; ".join(sorted(set(pending))))


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda p: p.name)
def test_parameter_files_exist_and_are_installed(path):
    tree, _ = _nodes(path)
    files = None
    for n in tree.body:
        if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", None) == "PARAM_FILES":
            files = ast.literal_eval(n.value)
    assert files, "PARAM_FILES missing"
    text = path.read_text()
    for pkg, rel in files:
        assert (ROOT / pkg / rel).is_file(), f"{pkg}/{rel}"
        assert f'"{rel}"' in text.replace(f'_p("{pkg}", "{rel}")', f'"{rel}"') or rel in text
        setup = (ROOT / pkg / "setup.py").read_text()
        assert '"/config", glob("config/*.yaml")' in setup  # installed to share/<pkg>/config


def test_registry_classes_and_scripts_agree():
    for e in SUITE_NODES:
        mod, cls = e.cls.split(":")
        eps = _entry_points(e.package)
        if e.optional and (not _module_path(mod).exists() or not any(v.split(":")[0] == mod for v in eps.values())):
            continue
        assert e.executable in eps, e.executable
        assert eps[e.executable].split(":")[0] == mod, (e.executable, eps[e.executable], mod)
        assert f"class {cls}" in _module_path(mod).read_text()
        if e.param_file:
            assert (ROOT / e.param_file).is_file()
