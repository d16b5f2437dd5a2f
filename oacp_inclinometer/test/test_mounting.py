"""Any mounting: with ``mount_rpy_deg`` set to the sensor's orientation in the reference frame, the inclinometer
reports the reference frame's roll and pitch in each of the 24 axis-aligned mountings and at random ones, over
its stated range (atan2: roll ±180°, pitch ±90°; single_axis: ±90° per axis)."""

import math

import numpy as np
import pytest

from imu_driver.common.quaternion import quat_from_matrix, quat_from_rpy, quat_to_matrix, quat_to_rpy
from oacp_inclinometer.core import Inclinometer

G = 9.80665


def _axis_mountings():
    out = []
    eye = np.eye(3)
    for perm in ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)):
        for signs in np.ndindex(2, 2, 2):
            m = eye[list(perm)] * (1 - 2 * np.array(signs))[:, None]
            if np.linalg.det(m) > 0:
                out.append(m)
    assert len(out) == 24
    return out


def _static(roll, pitch, m_sensor_in_ref, n=300, rate=50.0, seed=0):
    """Specific force of a reference frame at (roll, pitch), measured by a sensor mounted with ``m`` (v_ref =
    m v_sensor), plus noise."""
    r_ref = quat_to_matrix(quat_from_rpy(roll, pitch, 0.3))  # reference -> world
    f_ref = r_ref.T @ np.array([0.0, 0.0, G])
    f_sensor = m_sensor_in_ref.T @ f_ref
    rng = np.random.default_rng(seed)
    acc = f_sensor + rng.normal(0.0, 0.002 * G, (n, 3))
    return np.arange(n) / rate, acc


def _run(acc_t, acc, rpy_deg, formula="atan2"):
    inc = Inclinometer(mount_rpy_deg=tuple(rpy_deg), tilt_formula=formula, lp_mode="f_3db", lp_f_cut=2.0)
    r = inc.process(acc_t, acc)
    return np.degrees(r.angles["lp"][-1]), np.degrees(r.angles["oacp"][-1])


# single_axis (the thesis' arcsin/arccos per axis) is exact for a tilt about one axis: tested so
@pytest.mark.parametrize(
    "formula, roll, pitch",
    [("atan2", 25.0, -40.0), ("atan2", 150.0, 70.0), ("single_axis", 30.0, 0.0), ("single_axis", 0.0, -20.0)],
)
def test_every_axis_aligned_mounting(formula, roll, pitch):
    worst = 0.0
    for m in _axis_mountings():
        rpy = np.degrees(quat_to_rpy(quat_from_matrix(m)))
        t, acc = _static(math.radians(roll), math.radians(pitch), m)
        lp, oacp = _run(t, acc, rpy, formula)
        for est in (lp, oacp):
            worst = max(worst, abs(est[0] - roll), abs(est[1] - pitch))
    assert worst < 0.3, worst


def test_random_mountings_and_the_mounting_matters():
    rng = np.random.default_rng(7)
    for k in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        m = quat_to_matrix(q)
        rpy = np.degrees(quat_to_rpy(q))
        t, acc = _static(math.radians(-12.0), math.radians(33.0), m, seed=k)
        lp, _ = _run(t, acc, rpy)
        assert abs(lp[0] + 12.0) < 0.3 and abs(lp[1] - 33.0) < 0.3, (k, lp)
    # without the mounting, a sensor mounted on end reports its own (wrong) tilt
    m = quat_to_matrix(quat_from_rpy(0.0, -math.pi / 2, 0.0))
    t, acc = _static(math.radians(10.0), math.radians(5.0), m)
    lp_wrong, _ = _run(t, acc, (0.0, 0.0, 0.0))
    lp_right, _ = _run(t, acc, (0.0, -90.0, 0.0))
    assert abs(lp_right[0] - 10.0) < 0.3 and abs(lp_right[1] - 5.0) < 0.3
    assert max(abs(lp_wrong[0] - 10.0), abs(lp_wrong[1] - 5.0)) > 30.0


def test_identity_mounting_changes_nothing():
    t, acc = _static(math.radians(3.0), math.radians(-4.0), np.eye(3))
    a = Inclinometer().process(t, acc).angles["oacp"]
    b = Inclinometer(mount_rpy_deg=(0.0, 0.0, 0.0)).process(t, acc).angles["oacp"]
    np.testing.assert_array_equal(a, b)
