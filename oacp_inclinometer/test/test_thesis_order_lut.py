"""The thesis pipeline order (Fig. V.7: LP -> temperature -> LUT) and the LUT rules (eq. V.3 as written,
the true midpoint, linear interpolation)."""

import numpy as np
import pytest

from oacp_inclinometer.calibration import AxisLut, TemperatureModel
from oacp_inclinometer.core import Inclinometer
from oacp_inclinometer.params import InclinometerParams
from oacp_inclinometer.store import Calibration

G = 9.80665


def test_lut_rules_literal_v3_midpoint_linear():
    keys = np.array([-0.5, -0.2, 0.0, 0.1, 0.5])
    ang = np.array([-30.0, -12.0, 0.0, 6.0, 30.0])
    lut = AxisLut(keys, ang)
    # V.3 as written: between X_{n-1} = 0.1 and X_n = 0.5, ΔX = 0.2 and the boundary is 0.1 + 0.1 = 0.2
    v = np.array([0.19, 0.21, 0.29, 0.31])
    assert list(lut.lookup(v, "thesis")) == [6.0, 30.0, 30.0, 30.0]
    assert list(lut.lookup(v, "midpoint")) == [6.0, 6.0, 6.0, 30.0]  # true midpoint 0.3
    assert np.allclose(lut.lookup(v, "linear"), 6.0 + (v - 0.1) / 0.4 * 24.0, atol=1e-12)
    # negative side: |X| compared, X_{n-1} = the key nearer to 0: between -0.2 and -0.5 the boundary is -0.275
    v = np.array([-0.27, -0.28, -0.34, -0.36])
    assert list(lut.lookup(v, "thesis")) == [-12.0, -30.0, -30.0, -30.0]
    assert list(lut.lookup(v, "midpoint")) == [-12.0, -12.0, -12.0, -30.0]  # true midpoint -0.35
    # across 0: between 0 and 0.1 the boundary is 0.025 (thesis) / 0.05 (midpoint)
    assert list(lut.lookup(np.array([0.02, 0.03, 0.06]), "thesis")) == [0.0, 6.0, 6.0]
    assert list(lut.lookup(np.array([0.02, 0.03, 0.06]), "midpoint")) == [0.0, 0.0, 6.0]
    # outside the table: the end angles
    for m in ("thesis", "midpoint", "linear"):
        assert list(lut.lookup(np.array([-2.0, 2.0]), m)) == [-30.0, 30.0]
    with pytest.raises(ValueError, match="allowed"):
        lut.lookup(0.1, "nearest")
    with pytest.raises(ValueError, match="thesis"):
        Inclinometer(lut_method="quarter")


def _temperature_step_run():
    """Static sensor at 0°, a temperature step 25 -> 45 °C at t = 2 s (TCO 1 mg/°C on X): the LP sees the raw
    channel, the compensation acts on the LP output (thesis) or on the raw channel (before_lp)."""
    rate = 100.0
    t = np.arange(400) / rate
    temp = np.where(t < 2.0, 25.0, 45.0)
    tco = np.array([1e-3, 0.0, 0.0])  # g/°C
    acc = np.tile([0.0, 0.0, G], (t.size, 1))
    # channel X = a_y / g (see oacp_inclinometer.tilt): the sensor's X reading grows with T
    acc[:, 1] += (temp - 25.0) * tco[0] * G
    return t, acc, temp, TemperatureModel(model="tco", tco=tuple(tco), t_ref=25.0)


def test_pipeline_order_thesis_lp_then_temperature():
    t, acc, temp, tm = _temperature_step_run()
    cal = Calibration(temperature=tm)
    thesis = Inclinometer(InclinometerParams(), cal)  # default = thesis order
    assert thesis.params.temperature_stage == "after_lp"
    before = Inclinometer(InclinometerParams(temperature_stage="before_lp"), cal)
    r_t = thesis.process(t, acc, temp)
    r_b = before.process(t, acc, temp)
    k = np.flatnonzero(t >= 2.0)[0]
    # before_lp: the compensation cancels the step on the raw channel -> the LP output stays at 0
    assert np.max(np.abs(r_b.lp[:, 0])) < 1e-12
    # after_lp (Fig. V.7): LP(raw) − bias(T): the bias jumps at once while the LP lags, so the output
    # dips by −20 mg·α at the step and recovers as the LP converges (α = 0.9: one sample 18 mg, then ×0.9 per sample)
    lp_raw = np.empty(t.size)
    y = 0.0
    for i, x in enumerate((temp - 25.0) * 1e-3):
        y = x if i == 0 else 0.9 * y + 0.1 * x
        lp_raw[i] = y
    assert np.allclose(r_t.lp[:, 0], lp_raw - (temp - 25.0) * 1e-3, atol=1e-9)
    assert r_t.lp[k, 0] == pytest.approx(-0.018, abs=1e-9)
    assert abs(r_t.lp[-1, 0]) < 1e-9
    # without a temperature model the two orders are the same pipeline
    a = Inclinometer(InclinometerParams()).process(t, acc, temp)
    b = Inclinometer(InclinometerParams(temperature_stage="before_lp")).process(t, acc, temp)
    assert np.array_equal(a.angles["oacp"], b.angles["oacp"], equal_nan=True)
