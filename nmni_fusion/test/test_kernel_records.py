"""The kernels' parameter record is derived from the specs: one field per parameter under its own name, codes for
the string choices, angles in radians, and the resolved values; the compiled kernels read the same values the
Python side packed, and nothing is laid out by hand."""

import math

import numpy as np
import pytest
from numba import njit

from imu_driver.common.slot_records import record_buffer
from nmni_fusion import kernels as K
from nmni_fusion.core import make_config
from nmni_fusion.params import FILTER_SPECS


@njit(cache=False)
def _read(fp):
    p = K.filter_params(fp)
    return (
        p.beta,
        p.mag_gradient,
        p.kp,
        p.ki,
        p.alpha,
        p.Q_acc,
        p.Q_bias,
        p.R,
        p.kalman_form,
        p.n_bias,
        p.window,
        p.nmni_ars_rad,
        p.improved,
        p.nmni,
        p.mag_k,
        p.mag_norm_th,
        p.mag_hard_iron_confirm_cos,
    )


@pytest.mark.parametrize(
    "algorithm, kw",
    [
        ("madgwick", dict(beta=0.07, mag_gradient="tangential")),
        ("mahony", dict(kp=1.5, ki=0.02)),
        ("complementary", dict(alpha=0.9)),
        ("kalman", dict(Q_acc=0.002, Q_bias=0.004, R=0.05, kalman_form="no_input")),
    ],
)
def test_compiled_kernels_read_what_was_packed(algorithm, kw):
    cfg = make_config(
        algorithm,
        True,
        nmni_bias_samples=50,
        nmni_window=7,
        nmni_ars=0.02,
        variant="improved",
        improved_bias_samples=40,
        improved_window=6,
        mag_tau=4.0,
        mag_norm_th=0.07,
        mag_hard_iron_confirm_tilt=30.0,
        **kw,
    )
    got = _read(cfg.fp)
    r = cfg.record
    assert got == tuple(
        r[n]
        for n in (
            "beta",
            "mag_gradient",
            "kp",
            "ki",
            "alpha",
            "Q_acc",
            "Q_bias",
            "R",
            "kalman_form",
            "n_bias",
            "window",
            "nmni_ars_rad",
            "improved",
            "nmni",
            "mag_k",
            "mag_norm_th",
            "mag_hard_iron_confirm_cos",
        )
    )
    alg_spec = next(v for v in cfg.specs.values() if any(n in type(v).names() for n in kw))
    for name, value in kw.items():
        want = K.PARAMS.codes(name)[value] if isinstance(value, str) else value
        assert r[name] == want, name
        assert getattr(alg_spec, name) == value
    # the improved variant's own counts win over NMNI's; flags and derived values
    assert (r.n_bias, r.window, r.improved, r.nmni) == (40, 6, 1, 1)
    assert math.isclose(r.nmni_ars_rad, math.radians(0.02))
    assert r.mag_k == pytest.approx(0.25) and r.mag_norm_th == pytest.approx(0.07)
    assert r.mag_hard_iron_confirm_cos == pytest.approx(math.cos(math.radians(30.0)))
    # before the rate is known: the same record with NMNI off
    assert K.params_view(cfg.fp_pending).nmni == 0 and K.params_view(cfg.fp_pending).beta == r.beta


def test_every_parameter_of_every_spec_is_a_field():
    names = set(K.PARAMS.names)
    for spec in FILTER_SPECS:
        for info in spec.infos():
            if info.type is str and not info.choices:
                continue
            assert info.name in names, f"{spec.__name__}.{info.name} missing from the kernel record"
            if info.unit in ("deg", "deg/s"):
                assert info.name + "_rad" in names
    # every field is 8-byte aligned and the buffer is the record's size
    assert all(off % 8 == 0 for _, off, *_ in K.FILTER_PARAMS.fields.values())
    assert len(record_buffer(K.FILTER_PARAMS)) * 8 == K.FILTER_PARAMS.itemsize


def test_kernel_codes_are_the_spec_choices():
    from nmni_fusion.params import CommonParams, KalmanParams, MadgwickParams, NmniParams

    for spec, name, table in (
        (MadgwickParams, "mag_gradient", K.MAG_FORMS),
        (KalmanParams, "kalman_form", K.KF_FORMS),
        (CommonParams, "tilt_form", K.TILT_FORMS),
        (NmniParams, "nmni_startup", K.STARTUP_MODES),
    ):
        choices = next(i.choices for i in spec.infos() if i.name == name)
        assert table == {c: i for i, c in enumerate(choices)}
        assert set(table) == set(choices)
    assert K.MAG_TANGENTIAL == K.MAG_FORMS["tangential"] and K.TILT_EULER == K.TILT_FORMS["euler"]


def test_pack_rejects_other_objects_and_missing_extras():
    with pytest.raises(TypeError):
        K.PARAMS.pack([(0.1,)], nmni=1, improved=0, n_bias=1, window=1, bias_by_time=0, window_by_time=0)
    with pytest.raises(TypeError, match="missing"):
        K.PARAMS.pack([], nmni=1)
    with pytest.raises(TypeError, match="unknown"):
        K.PARAMS.pack([], nmni=1, improved=0, n_bias=1, window=1, bias_by_time=0, window_by_time=0, gain=2.0)
    buf = K.PARAMS.pack([], nmni=1, improved=0, n_bias=3, window=2, bias_by_time=0, window_by_time=0)
    assert buf.dtype == np.int64 and K.params_view(buf).beta == pytest.approx(0.40)


def test_no_hand_kept_parameter_offsets_left():
    assert not [n for n in dir(K) if n.startswith("P_") or n == "FP_SIZE"]
    from nmni_fusion import hardiron, magdist

    assert not [n for n in dir(hardiron) if n.startswith("HIP_")]
    assert not [n for n in dir(magdist) if n.startswith("MDP_")]
