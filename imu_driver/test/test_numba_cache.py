"""imu_driver.common.numba_cache: a module's numba cache is dropped when a file whose compiled functions it uses
changes (numba itself only watches the module's own file), and kept when nothing changed."""

import pytest
import os
import subprocess
import sys
import textwrap

MAIN = """
from numba import njit
from imu_driver.common.numba_cache import purge_if_changed
import dep

@njit(cache=True)
def f(x):
    return dep.g(x)

purge_if_changed(f, [dep.__file__])
print(f(1.0), sum(f.stats.cache_hits.values()))
"""


def _run(d):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(d)] + sys.path))
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run([sys.executable, str(d / "main.py")], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    value, hits = out.stdout.split()
    return float(value), int(hits)


def _write_dep(d, k):
    (d / "dep.py").write_text(
        textwrap.dedent(f"""
        from numba import njit

        @njit(cache=True, inline="always")
        def g(x):
            return x + {k}
        """)
    )


@pytest.mark.slow
def test_cache_follows_a_changed_dependency(tmp_path):
    (tmp_path / "main.py").write_text(MAIN)
    _write_dep(tmp_path, 1.0)
    assert _run(tmp_path)[0] == 2.0
    v, hits = _run(tmp_path)  # nothing changed: numba's cache is used
    assert v == 2.0 and hits == 1
    _write_dep(tmp_path, 10.0)  # only the dependency changes (same size, too)
    assert _run(tmp_path)[0] == 11.0  # without the purge numba 0.68 still prints 2.0 (checked by hand)
    assert _run(tmp_path) == (11.0, 1)  # and the fresh cache is used again
