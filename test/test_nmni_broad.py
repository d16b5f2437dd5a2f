"""Real data: on the 16 BROAD trials (Laidig et al. 2021, CC BY 4.0; read from ../shared/data/broad),
NMNI-Madgwick 6D has a lower mean total RMSE than plain Madgwick 6D with the same β.  Metric from
ptu_reference.evaluation.broad (q_err = q_est ⊗ q_ref⁻¹, heading offset removed for 6D, movement samples)."""
import os

import numpy as np
import pytest

broad = pytest.importorskip("ptu_reference.evaluation.broad")
from nmni_fusion.batch import estimate  # noqa: E402

DATA = broad.default_data_dir()


@pytest.fixture(scope="module")
def trials():
    if not os.path.isdir(DATA) or not any(f.endswith(".hdf5") for f in os.listdir(DATA)):
        pytest.skip(f"BROAD data not found at {DATA}")
    return broad.load_trials(DATA)


def _mean(trials, mode="6d", **kw):
    res = []
    for tr in trials:
        q = estimate(tr.gyr, tr.acc, tr.mag if mode == "9d" else None, rate=tr.rate, **kw)
        assert np.all(np.isfinite(q))
        res.append(broad.trial_metrics(q, tr, mode))
    return broad.mean_metrics(res)


@pytest.mark.parametrize("beta", [0.04, 0.40])
def test_nmni_madgwick_beats_plain_madgwick_6d(trials, beta):
    plain = _mean(trials, algorithm="madgwick", nmni=False, beta=beta)
    nmni = _mean(trials, algorithm="madgwick", nmni=True, beta=beta)
    assert nmni["total_rmse_deg"] < plain["total_rmse_deg"], (nmni, plain)
    # the rest-phase heading drift is where NMNI acts most
    assert nmni["rest_drift_deg_per_min"] < 0.5 * plain["rest_drift_deg_per_min"]


def test_nmni_mahony_beats_plain_mahony_6d(trials):
    plain = _mean(trials, algorithm="mahony", nmni=False)
    nmni = _mean(trials, algorithm="mahony", nmni=True)
    assert nmni["total_rmse_deg"] < plain["total_rmse_deg"], (nmni, plain)


def test_improved_variant_beats_thesis_nmni_6d_and_9d(trials):
    """The improved variant is kept because it helps on BROAD (full table in nmni_fusion/README.md)."""
    thesis6 = _mean(trials, algorithm="mahony", nmni=True)
    improved6 = _mean(trials, algorithm="mahony", nmni=True, variant="improved")
    assert improved6["total_rmse_deg"] < 0.5 * thesis6["total_rmse_deg"]
    assert improved6["inclination_rmse_deg"] < thesis6["inclination_rmse_deg"]
    assert improved6["rest_drift_deg_per_min"] < thesis6["rest_drift_deg_per_min"]
    thesis9 = _mean(trials, "9d", algorithm="mahony", nmni=True)
    improved9 = _mean(trials, "9d", algorithm="mahony", nmni=True, variant="improved")
    assert improved9["total_rmse_deg"] < thesis9["total_rmse_deg"]
