"""Thesis Table III.1 / III.2 analogue: 60 s at rest, 6D, simulated LSM9DS1 with a realistic turn-on gyro bias.

Plain Madgwick / Mahony integrate the bias into yaw (> 5° in 60 s); NMNI removes the start-up bias and gates
the remaining noise (< 0.1°).  Gyro white noise 0.001 rad/s (0.057 °/s) per sample at 119 Hz.  At the
simulator's default 0.0018 rad/s the thesis variant exceeds 0.1° on some seeds (up to ~0.4° measured);
the improved variant (rest bias re-estimation) keeps < 0.1° there -- tested below as well.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from imu_driver.common.quaternion import quat_to_rpy
from imu_driver.sim.sensor import ErrorParams, simulate
from nmni_fusion.batch import estimate
from nmni_fusion.params import THESIS_STARTUP

RATE = 119.0


def _static(seed: int, noise: float, seconds: float = 60.0):
    n = int(seconds * RATE) + 1
    traj = SimpleNamespace(
        t=np.arange(n) / RATE,
        q=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        omega=np.zeros((n, 3)),
        temperature=np.full(n, 25.0),
    )
    err = ErrorParams(seed=seed, gyro_noise_std=noise, gyro_bias=[0.01, -0.015, 0.02], gyro_bias_turn_on_std=0.005)
    return simulate(traj, "lsm9ds1", errors=err)


def _yaw_drift_deg(q, start: float = 0.0):
    yaw = np.unwrap(quat_to_rpy(q)[:, 2])
    k = int(round(start * RATE))
    return float(np.degrees(abs(yaw[-1] - yaw[k])))


@pytest.mark.parametrize("algorithm", ["madgwick", "mahony"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_static_60s_yaw_drift(algorithm, seed):
    res = _static(seed, 0.001)
    plain = estimate(res.gyr, res.acc, rate=RATE, algorithm=algorithm, nmni=False)
    nmni = estimate(res.gyr, res.acc, rate=RATE, algorithm=algorithm, nmni=True)
    assert _yaw_drift_deg(plain) > 5.0
    # the default start-up integrates from the first sample: until the bias is adopted (0.84 + 0.084 s of rest)
    # the unknown bias turns the heading (~1 deg here); from then on NMNI holds it
    assert _yaw_drift_deg(nmni, start=1.0) < 0.1
    # the thesis' start-up (rest assumed at power-up) outputs zero rate while it calibrates: no drift at all
    thesis = estimate(res.gyr, res.acc, rate=RATE, algorithm=algorithm, nmni=True, **THESIS_STARTUP)
    assert _yaw_drift_deg(thesis) < 0.1
    # roll and pitch stay level with NMNI
    assert np.mean(np.abs(np.degrees(quat_to_rpy(nmni)[:, :2]))) < 0.3


def test_static_improved_variant_at_default_noise():
    drifts = []
    for seed in range(4):
        res = _static(seed, ErrorParams().gyro_noise_std)
        q = estimate(res.gyr, res.acc, rate=RATE, algorithm="madgwick", nmni=True, variant="improved")
        drifts.append(_yaw_drift_deg(q, start=6.0))  # after the bias was adopted (1.0 + 0.3 s of rest)
    assert max(drifts) < 0.1, drifts
