"""The per-sample fast path used by the node (``update_scalar`` + ``orientation()``) is the exact same
computation as ``update`` + ``q`` and, through it, equals the batch engine (1e-9)."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from imu_driver.common.quaternion import WORLD_FRAMES, quat_to_rpy, quat_to_rpy_scalar
from nmni_fusion.batch import estimate
from nmni_fusion.core import OrientationFilter
from nmni_fusion.params import ALGORITHMS

# the synthetic rotation of test_core.py (import-mode=importlib: load it by path)
_spec = importlib.util.spec_from_file_location("_nmni_test_core", Path(__file__).with_name("test_core.py"))
_tc = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_tc)
RATE, rotating = _tc.RATE, _tc.rotating


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("nine", [False, True])
@pytest.mark.parametrize("frame", WORLD_FRAMES)
def test_scalar_path_equals_array_path_and_batch(algorithm, nine, frame):
    gyr, acc, mag, _ = rotating(n=800, seed=3)
    gyr[400] = np.nan  # skipped on every path
    acc[500] = 0.0  # gyro-only sample
    params = {"world_frame": frame}
    qb = estimate(gyr, acc, mag if nine else None, rate=RATE, algorithm=algorithm, nmni=True, **params)
    fa = OrientationFilter(algorithm, True, **params)
    fs = OrientationFilter(algorithm, True, **params)
    qs = np.empty_like(qb)
    for k in range(len(gyr)):
        sa = fa.update(gyr[k], acc[k], mag[k] if nine else None, 1.0 / RATE)
        g, a = gyr[k].tolist(), acc[k].tolist()
        m = mag[k].tolist() if nine else [0.0, 0.0, 0.0]
        ss = fs.update_scalar(*g, *a, *m, nine, 1.0 / RATE)
        assert ss == sa
        q = fs.orientation()
        assert isinstance(q, tuple) and all(isinstance(v, float) for v in q)
        qs[k] = q
        if fa.initialized:
            np.testing.assert_array_equal(q, fa.q)  # bit-identical to the array path
            np.testing.assert_allclose(quat_to_rpy_scalar(*q), quat_to_rpy(fa.q), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(fs.st, fa.st)
    np.testing.assert_array_equal(fs.nm, fa.nm)
    ok = np.all(np.isfinite(qb), axis=1)
    assert np.max(np.abs(qs[ok] - qb[ok])) < 1e-9
