"""Fixtures of the workspace tests that read what the benchmarks write."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def results_file():
    """``load(name)``: benchmarks/results/<name> as JSON; the test is skipped (saying so) when it is not written."""

    def load(name: str):
        p = ROOT / "benchmarks" / "results" / name
        if not p.exists():
            pytest.skip(f"benchmarks/results/{name} not written yet")
        return json.loads(p.read_text())

    return load


@pytest.fixture
def benchmark_module():
    """``load(name)``: the module benchmarks/<name>.py (its constants and functions), imported with benchmarks/ on
    the path for its shared ``_results`` module."""

    def load(name: str):
        spec = importlib.util.spec_from_file_location(f"{name}_mod", ROOT / "benchmarks" / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        sys.path.insert(0, str(ROOT / "benchmarks"))
        try:
            spec.loader.exec_module(mod)
        finally:
            sys.path.remove(str(ROOT / "benchmarks"))
        return mod

    return load
