"""The thesis / published formulations pinned against published reference implementations.

* Madgwick 9D: one kernel step (``nmni_fusion.kernels.step``, the code the node and the batch engine run) against
  ``ahrs.filters.Madgwick.updateMARG`` (ahrs 0.4.0, pinned in requirements.txt) and against imu_tools'
  ``ImuFilter::madgwickAHRSupdate`` (CCNYRoboticsLab/imu_tools, imu_filter_madgwick/src/imu_filter.cpp at
  4b8d5db, transcribed below in float64) to 1e-9 on random orientations, rates and field directions.
  ahrs and imu_tools 'nwu' use the report's earth frame (x = magnetic north, z = up); the suite's state is ENU,
  so the reference step is taken on q_N = r* ⊗ q (r = +90° about z) and mapped back.  imu_tools 'enu' is the
  ``mag_gradient='imu_tools_enu'`` option.
* Madgwick 6D (``updateIMU``) to 1e-9 as well.
"""

import math

import numpy as np
import pytest

from imu_driver.common.quaternion import quat_angle, quat_conj, quat_from_rpy, quat_mul, quat_rotate
from nmni_fusion import kernels as K
from nmni_fusion.core import make_config

ahrs_filters = pytest.importorskip("ahrs.filters", reason="ahrs (test dependency, requirements.txt) not installed")

R_NWU_TO_ENU = np.array([math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)])


# ---- imu_tools, imu_filter.cpp (float -> float64), transcribed -------------------------------------------------
def _rotate_and_scale(q0, q1, q2, q3, dx, dy, dz):
    return (
        dx * (0.5 - q2 * q2 - q3 * q3) + dy * (q0 * q3 + q1 * q2) + dz * (q1 * q3 - q0 * q2),
        dx * (q1 * q2 - q0 * q3) + dy * (0.5 - q1 * q1 - q3 * q3) + dz * (q0 * q1 + q2 * q3),
        dx * (q0 * q2 + q1 * q3) + dy * (q2 * q3 - q0 * q1) + dz * (0.5 - q1 * q1 - q2 * q2),
    )


def _add_gradient_descent_step(q0, q1, q2, q3, _2dx, _2dy, _2dz, mx, my, mz, s):
    f0, f1, f2 = _rotate_and_scale(q0, q1, q2, q3, _2dx, _2dy, _2dz)
    f0 -= mx
    f1 -= my
    f2 -= mz
    s[0] += (_2dy * q3 - _2dz * q2) * f0 + (-_2dx * q3 + _2dz * q1) * f1 + (_2dx * q2 - _2dy * q1) * f2
    s[1] += (
        (_2dy * q2 + _2dz * q3) * f0
        + (_2dx * q2 - 2.0 * _2dy * q1 + _2dz * q0) * f1
        + (_2dx * q3 - _2dy * q0 - 2.0 * _2dz * q1) * f2
    )
    s[2] += (
        (-2.0 * _2dx * q2 + _2dy * q1 - _2dz * q0) * f0
        + (_2dx * q1 + _2dz * q3) * f1
        + (_2dx * q0 + _2dy * q3 - 2.0 * _2dz * q2) * f2
    )
    s[3] += (
        (-2.0 * _2dx * q3 + _2dy * q0 + _2dz * q1) * f0
        + (-_2dx * q0 - 2.0 * _2dy * q3 + _2dz * q2) * f1
        + (_2dx * q1 + _2dy * q2) * f2
    )


def imu_tools_marg(q, gyr, acc, mag, gain, dt, world_frame):
    q0, q1, q2, q3 = (float(v) for v in q)
    gx, gy, gz = gyr
    ax, ay, az = np.asarray(acc, float) / np.linalg.norm(acc)
    mx, my, mz = np.asarray(mag, float) / np.linalg.norm(mag)
    hx, hy, hz = _rotate_and_scale(q0, -q1, -q2, -q3, mx, my, mz)
    _2bxy = 4.0 * math.sqrt(hx * hx + hy * hy)
    _2bz = 4.0 * hz
    s = [0.0, 0.0, 0.0, 0.0]
    _add_gradient_descent_step(q0, q1, q2, q3, 0.0, 0.0, 2.0, ax, ay, az, s)
    if world_frame == "nwu":
        _add_gradient_descent_step(q0, q1, q2, q3, _2bxy, 0.0, _2bz, mx, my, mz, s)
    else:
        _add_gradient_descent_step(q0, q1, q2, q3, 0.0, _2bxy, _2bz, mx, my, mz, s)
    n = math.sqrt(sum(v * v for v in s))
    s = [v / n for v in s]
    qd = [
        0.5 * (-q1 * gx - q2 * gy - q3 * gz),
        0.5 * (q0 * gx + q2 * gz - q3 * gy),
        0.5 * (q0 * gy - q1 * gz + q3 * gx),
        0.5 * (q0 * gz + q1 * gy - q2 * gx),
    ]
    out = np.array([q0, q1, q2, q3]) + (np.array(qd) - gain * np.array(s)) * dt
    return out / np.linalg.norm(out)


# ---- the suite's kernel, one step from a given state ------------------------------------------------------
#: Madgwick (2010)'s closed forms, the ones ahrs and imu_tools implement (the suite's default is the general form)
PUBLISHED = dict(acc_gradient="published", mag_gradient="published")


def kernel_step(q, gyr, acc, mag, beta, dt, **params):
    cfg = make_config("madgwick", nmni=False, beta=beta, **{**PUBLISHED, **params})
    st = np.zeros(K.STATE_SIZE)
    s = K.state_views(st)
    s.q[:] = q
    s.init = 1.0
    nm = np.zeros(K.NM_SIZE)
    buf = np.zeros((cfg.buf_len, 3))
    use_mag = mag is not None
    m = (0.0, 0.0, 0.0) if mag is None else tuple(float(v) for v in mag)
    code = K.step(st, nm, buf, cfg.fp, cfg.code, *(float(v) for v in gyr), *(float(v) for v in acc), *m, use_mag, dt)
    assert code == K.OK
    return s.q.copy()


def _cases(n, seed):
    rng = np.random.default_rng(seed)
    field = np.array([0.0, 19.0, -45.0])  # ENU, µT (inclination ~67°)
    for _ in range(n):
        q = quat_from_rpy(*rng.uniform([-1.2, -1.2, -math.pi], [1.2, 1.2, math.pi]))
        gyr = rng.normal(0.0, 0.5, 3)
        # measurements of a somewhat different orientation (so the gradient is not ~0) plus noise
        qm = quat_mul(quat_from_rpy(*rng.normal(0.0, 0.3, 3)), q)
        acc = quat_rotate(quat_conj(qm), np.array([0.0, 0.0, 9.81])) + rng.normal(0, 0.3, 3)
        mag = quat_rotate(quat_conj(qm), field) + rng.normal(0, 2.0, 3)
        beta = rng.uniform(0.01, 1.0)
        dt = rng.uniform(0.002, 0.02)
        yield q, gyr, acc, mag, beta, dt


def test_madgwick_9d_matches_ahrs_and_imu_tools_step():
    worst_ahrs = worst_it = worst_enu = 0.0
    for q, gyr, acc, mag, beta, dt in _cases(300, 1):
        ours = kernel_step(q, gyr, acc, mag, beta, dt)  # PUBLISHED
        qn = quat_mul(quat_conj(R_NWU_TO_ENU), q)
        ref = quat_mul(
            R_NWU_TO_ENU, ahrs_filters.Madgwick(gain=beta, Dt=dt).updateMARG(qn, gyr=gyr, acc=acc, mag=mag, dt=dt)
        )
        it_nwu = quat_mul(R_NWU_TO_ENU, imu_tools_marg(qn, gyr, acc, mag, beta, dt, "nwu"))
        it_enu = imu_tools_marg(q, gyr, acc, mag, beta, dt, "enu")
        enu = kernel_step(q, gyr, acc, mag, beta, dt, mag_gradient="imu_tools_enu")
        worst_ahrs = max(worst_ahrs, np.abs(ours - ref).max())
        worst_it = max(worst_it, np.abs(ours - it_nwu).max())
        worst_enu = max(worst_enu, np.abs(enu - it_enu).max())
    assert worst_ahrs < 1e-9 and worst_it < 1e-9 and worst_enu < 1e-9, (worst_ahrs, worst_it, worst_enu)


def test_madgwick_6d_matches_ahrs_step():
    worst = 0.0
    for q, gyr, acc, _mag, beta, dt in _cases(200, 2):
        ours = kernel_step(q, gyr, acc, None, beta, dt)
        ref = ahrs_filters.Madgwick(gain=beta, Dt=dt).updateIMU(q, gyr=gyr, acc=acc, dt=dt)
        worst = max(worst, np.abs(ours - ref).max())
    assert worst < 1e-9, worst


def test_issue_example_step_and_the_tangential_option():
    """Roll 20°, yaw 60°, magnetometer heading turned by 120°, β 0.4, 100 Hz: the published step rotates like ahrs;
    the earlier tangential form (option) does not (its radial part is dropped, so the normalisation differs)."""
    q = quat_from_rpy(math.radians(20.0), 0.0, math.radians(60.0))
    acc = quat_rotate(quat_conj(q), np.array([0.0, 0.0, 9.81]))
    qm = quat_mul(quat_from_rpy(0.0, 0.0, math.radians(120.0)), q)
    mag = quat_rotate(quat_conj(qm), np.array([0.0, 19.0, -45.0]))
    gyr = np.array([1e-6, 0.0, 0.0])  # ahrs returns q unchanged for an exactly zero gyro sample
    qn = quat_mul(quat_conj(R_NWU_TO_ENU), q)
    ref = quat_mul(
        R_NWU_TO_ENU, ahrs_filters.Madgwick(gain=0.4, Dt=0.01).updateMARG(qn, gyr=gyr, acc=acc, mag=mag, dt=0.01)
    )
    ours = kernel_step(q, gyr, acc, mag, 0.4, 0.01)
    tang = kernel_step(q, gyr, acc, mag, 0.4, 0.01, mag_gradient="tangential")
    rot = lambda a: math.degrees(quat_angle(quat_mul(a, quat_conj(q))))  # noqa: E731
    assert abs(rot(ours) - rot(ref)) < 1e-7
    # the tangential form is a different step (here 0.458° against 0.454°): far outside the 1e-9 agreement
    assert np.abs(tang - ref).max() > 1e-6 and abs(rot(tang) - rot(ref)) > 1e-3, (rot(tang), rot(ref))
    print(f"\none step: published {rot(ours):.4f}°, ahrs {rot(ref):.4f}°, tangential {rot(tang):.4f}°")


def test_mag_gradient_validated():
    with pytest.raises(ValueError, match="mag_gradient"):
        make_config("madgwick", nmni=False, mag_gradient="radial")
    with pytest.raises(ValueError, match="acc_gradient"):
        make_config("madgwick", nmni=False, acc_gradient="tangential")


def _general_step_def(q, gyr, acc, mag, beta, dt):
    """Thesis eq. II.27-II.32 with II.29's F = (q⁻¹ ⊗ E_a ⊗ q − â; q⁻¹ ⊗ E_m ⊗ q − m̂) as printed, its Jacobian
    taken numerically (central differences of ½|F|² in R⁴), E_m = (0, 0, b_h, b_z) in ENU from h = q ⊗ m̂ ⊗ q*."""

    def rotT(qq, v):  # q⁻¹ ⊗ (0, v) ⊗ q without normalisation (q* for the inverse, as the unit case)
        return quat_mul(quat_mul(quat_conj(qq), np.array([0.0, *v])), qq)[1:]

    a = acc / np.linalg.norm(acc)
    rows = [(np.array([0.0, 0.0, 1.0]), a)]
    if mag is not None:
        m = mag / np.linalg.norm(mag)
        h = quat_rotate(q, m)
        rows.append((np.array([0.0, math.hypot(h[0], h[1]), h[2]]), m))

    def obj(qq):
        return 0.5 * sum(float(np.sum((rotT(qq, v) - s) ** 2)) for v, s in rows)

    grad = np.array([(obj(q + e) - obj(q - e)) / 2e-7 for e in np.eye(4) * 1e-7])
    qdot = 0.5 * quat_mul(q, np.array([0.0, *gyr])) - beta * grad / np.linalg.norm(grad)
    out = q + qdot * dt
    return out / np.linalg.norm(out)


def test_general_gradient_is_the_thesis_equation():
    """The default form (acc_gradient / mag_gradient 'general') is eq. II.29-II.30 as printed: one kernel step
    against the step written from the equations with a numerical Jacobian, 6D and 9D."""
    worst = 0.0
    for q, gyr, acc, mag, beta, dt in _cases(100, 3):
        for m in (None, mag):
            ours = kernel_step(q, gyr, acc, m, beta, dt, acc_gradient="general", mag_gradient="general")
            worst = max(worst, np.abs(ours - _general_step_def(q, gyr, acc, m, beta, dt)).max())
    assert worst < 1e-6, worst  # the numerical Jacobian's rounding (1e-7 steps)
    # and the defaults are that form
    assert make_config("madgwick", nmni=False).record.acc_gradient == K.ACC_GENERAL
    assert make_config("madgwick", nmni=False).record.mag_gradient == K.MAG_GENERAL


def test_general_gradient_step_does_not_depend_on_the_mounting():
    """The same physical step in every mounting: with q' = q ⊗ r and sensor vectors rotated by r, the general form's
    step is the old step ⊗ r (to rounding); the published closed form's is not (its part along q changes)."""
    from imu_driver.common.quaternion import quat_from_axis_angle

    rng = np.random.default_rng(5)
    worst = {"general": 0.0, "published": 0.0}
    for q, gyr, acc, mag, beta, dt in _cases(60, 4):
        r = quat_from_axis_angle(rng.normal(size=3) / 1.7, np.array(rng.uniform(0.5, 3.0)))
        r = r / np.linalg.norm(r)
        ri = quat_conj(r)
        g2, a2, m2 = (quat_rotate(ri, v) for v in (gyr, acc, mag))
        for form in worst:
            kw = dict(acc_gradient=form, mag_gradient=form)
            for mm, mm2 in ((None, None), (mag, m2)):
                ref = quat_mul(kernel_step(q, gyr, acc, mm, beta, dt, **kw), r)
                got = kernel_step(quat_mul(q, r), g2, a2, mm2, beta, dt, **kw)
                got = got * np.sign(np.dot(got, ref))
                worst[form] = max(worst[form], np.abs(got - ref).max())
    assert worst["general"] < 1e-12 and worst["published"] > 1e-5, worst


# ---- Kalman (angle + bias): the thesis' II.4-II.15 and the rate-input form, against the matrix equations -------
def _kalman_matrix(z, rate, dt, q_acc, q_bias, r, form):
    """The filter written with matrices: B = [[1, −Δt], [0, 1]], H = [1, 0];
    no_input (II.12 read literally): x' = B x;  rate_input (the thesis' prose): x' = B x + [Δt, 0]ᵀ ω;
    both P' = B P Bᵀ + diag(Q_acc, Q_bias) Δt;  then K = P' Hᵀ (H P' Hᵀ + R)⁻¹, x = x' + K (z − H x'),
    P = (I − K H) P'."""
    x = np.array([z[0], 0.0])
    P = np.zeros((2, 2))
    H = np.array([[1.0, 0.0]])
    out = [x[0]]
    for k in range(1, len(z)):
        B = np.array([[1.0, -dt], [0.0, 1.0]])
        Qc = np.diag([q_acc, q_bias])
        x = B @ x if form == "no_input" else B @ x + np.array([dt, 0.0]) * rate[k]
        P = B @ P @ B.T + Qc * dt
        S = (H @ P @ H.T)[0, 0] + r
        Kg = (P @ H.T)[:, 0] / S
        x = x + Kg * (z[k] - x[0])
        P = (np.eye(2) - np.outer(Kg, H[0])) @ P
        out.append(x[0])
    return np.array(out), x[1]


@pytest.mark.parametrize("form", ["no_input", "rate_input"])
def test_kalman_equations(form):
    from nmni_fusion.kalman import KalmanParams, kalman_batch

    rng = np.random.default_rng(4)
    n, dt = 600, 0.01
    t = np.arange(n) * dt
    z = 0.4 * np.sin(0.7 * t) + rng.normal(0, 0.02, n)
    rate = 0.28 * np.cos(0.7 * t) + 0.03 + rng.normal(0, 0.01, n)
    p = KalmanParams(kalman_form=form)
    th, b = kalman_batch(z, rate, dt, p)
    ref, b_ref = _kalman_matrix(z, rate, dt, p.Q_acc, p.Q_bias, p.R, form)
    assert np.max(np.abs(th - ref)) < 1e-12 and abs(b[-1] - b_ref) < 1e-10
    if form == "no_input":
        # II.12 read literally has no rate input: the gyro does not enter at all
        th2, _ = kalman_batch(z, rate + 1.0, dt, p)
        assert np.array_equal(th, th2)
    else:
        th2, _ = kalman_batch(z, rate + 1.0, dt, p)
        assert np.max(np.abs(th2 - th)) > 1e-3


def test_madgwick_9d_sequence_matches_ahrs():
    """2000 samples of random motion through the batch engine (the node's kernel) against ahrs stepped from the same
    first orientation: the published form stays on the reference (≤ 1e-6°), the tangential option does not."""
    from nmni_fusion.batch import estimate
    from imu_driver.common.quaternion import quat_integrate

    rng = np.random.default_rng(7)
    n, dt = 2000, 0.01
    omega = np.cumsum(rng.normal(0.0, 0.05, (n, 3)), axis=0) * 0.2 + rng.normal(0.0, 0.02, (n, 3))
    q_true = quat_integrate(quat_from_rpy(0.3, -0.2, 1.0), omega, dt)
    acc = quat_rotate(quat_conj(q_true), np.array([0.0, 0.0, 9.81])) + rng.normal(0, 0.2, (n, 3))
    mag = quat_rotate(quat_conj(q_true), np.array([0.0, 19.0, -45.0])) + rng.normal(0, 1.0, (n, 3))
    gyr = omega + rng.normal(0, 0.01, (n, 3)) + np.array([0.01, -0.02, 0.015])
    ours = estimate(gyr, acc, mag, rate=1.0 / dt, algorithm="madgwick", nmni=False, beta=0.1, **PUBLISHED)
    tang = estimate(
        gyr,
        acc,
        mag,
        rate=1.0 / dt,
        algorithm="madgwick",
        nmni=False,
        beta=0.1,
        **dict(PUBLISHED, mag_gradient="tangential"),
    )
    f = ahrs_filters.Madgwick(gain=0.1, Dt=dt)
    qn = quat_mul(quat_conj(R_NWU_TO_ENU), ours[0])
    ref = [ours[0]]
    for i in range(1, n):
        qn = f.updateMARG(qn, gyr=gyr[i], acc=acc[i], mag=mag[i], dt=dt)
        ref.append(quat_mul(R_NWU_TO_ENU, qn))
    ref = np.array(ref)
    err = np.degrees(quat_angle(quat_mul(ours, quat_conj(ref))))
    err_t = np.degrees(quat_angle(quat_mul(tang, quat_conj(ref))))
    print(
        f"\n9D sequence vs ahrs: published max {err.max():.2e}°, tangential max {err_t.max():.3f}° median "
        f"{np.median(err_t):.3f}°"
    )
    assert err.max() < 1e-6, err.max()
    assert err_t.max() > 1e-3, err_t.max()
