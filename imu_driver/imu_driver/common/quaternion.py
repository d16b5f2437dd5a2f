"""The one home of the suite's rotation math (pure numpy, no ROS).

Conventions used everywhere in the suite:

* Quaternions are arrays ``[w, x, y, z]`` (scalar first), shape ``(4,)`` or ``(N, 4)``.
  ROS messages store ``x, y, z, w``; convert only through :mod:`imu_driver.common.msg_conv`.
* ``q`` describes the orientation of the *sensor frame relative to the world frame*:
  a vector ``v_s`` in sensor coordinates is ``v_w = rotate(q, v_s)`` in world coordinates.
* Euler angles are roll/pitch/yaw (rad), intrinsic Z-Y'-X'' (yaw, then pitch, then roll), as REP-103.
* World frames: ENU (default, REP-103), NED and NWU. :func:`world_frame_quat` gives the fixed rotation
  from ENU to the others, so ``q_ned = quat_mul(world_frame_quat('NED'), q_enu)``.

All functions broadcast over a leading axis.  Numba kernels for hot loops live next to their filter,
but call nothing but the scalar formulas mirrored here (see ``nmni_fusion.kernels``).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "quat_mul",
    "quat_conj",
    "quat_inv",
    "quat_normalize",
    "quat_rotate",
    "quat_from_axis_angle",
    "quat_from_rotvec",
    "quat_to_rotvec",
    "quat_from_rpy",
    "quat_to_rpy",
    "quat_to_matrix",
    "quat_from_matrix",
    "quat_angle",
    "quat_from_two_vectors",
    "quat_from_acc_mag",
    "world_frame_quat",
    "convert_world_frame",
    "WORLD_FRAMES",
    "IDENTITY",
    "quat_slerp",
    "quat_canonical",
    "quat_integrate",
]

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
WORLD_FRAMES = ("ENU", "NED", "NWU")


def _as(q) -> np.ndarray:
    return np.asarray(q, dtype=float)


def quat_mul(a, b) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` (broadcasts)."""
    a = _as(a)
    b = _as(b)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_conj(q) -> np.ndarray:
    q = _as(q)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_normalize(q) -> np.ndarray:
    q = _as(q)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n == 0) or not np.all(np.isfinite(n)):
        raise ValueError("cannot normalise a zero-norm or non-finite quaternion")
    return q / n


def quat_inv(q) -> np.ndarray:
    q = _as(q)
    return quat_conj(q) / np.sum(q * q, axis=-1, keepdims=True)


def quat_canonical(q) -> np.ndarray:
    """Same rotation with ``w >= 0``."""
    q = _as(q)
    return np.where(q[..., :1] < 0, -q, q)


def quat_rotate(q, v) -> np.ndarray:
    """Rotate vector(s) ``v`` (sensor frame) by ``q`` into the world frame."""
    q = _as(q)
    v = _as(v)
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_from_axis_angle(axis, angle) -> np.ndarray:
    axis = _as(axis)
    angle = _as(angle)
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    axis = axis / np.where(n == 0, 1.0, n)
    half = 0.5 * angle[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)


def quat_from_rotvec(r) -> np.ndarray:
    r = _as(r)
    ang = np.linalg.norm(r, axis=-1)
    half = 0.5 * ang
    # sin(half)/ang with the small-angle limit 0.5
    k = np.where(ang > 1e-12, np.sin(half) / np.where(ang > 1e-12, ang, 1.0), 0.5)
    return np.concatenate([np.cos(half)[..., None], r * k[..., None]], axis=-1)


def quat_to_rotvec(q) -> np.ndarray:
    q = quat_canonical(quat_normalize(q))
    s = np.linalg.norm(q[..., 1:], axis=-1)
    ang = 2.0 * np.arctan2(s, q[..., 0])
    k = np.where(s > 1e-12, ang / np.where(s > 1e-12, s, 1.0), 2.0)
    return q[..., 1:] * k[..., None]


def quat_from_rpy(roll, pitch, yaw) -> np.ndarray:
    """Quaternion from roll/pitch/yaw (rad), ``q = qz(yaw) ⊗ qy(pitch) ⊗ qx(roll)``."""
    roll, pitch, yaw = (_as(a) for a in (roll, pitch, yaw))
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


#: |sin(pitch)| from which a rotation is taken as gimbal-locked (pitch ±90°): roll and yaw are then one angle
GIMBAL_LOCK_SIN = 1.0 - 1e-12


def quat_to_rpy(q) -> np.ndarray:
    """Roll, pitch, yaw (rad) as ``(..., 3)``.  At gimbal lock (pitch ±90°, where only roll ∓ yaw is defined) the
    angle is given as roll with yaw 0, so that ``quat_from_rpy`` of the result is the same rotation."""
    q = quat_normalize(q)
    w, x, y, z = np.moveaxis(q, -1, 0)
    sp = 2 * (w * y - z * x)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(sp, -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    lock = np.abs(sp) >= GIMBAL_LOCK_SIN
    if np.any(lock):
        r_lock = np.angle(np.exp(2j * np.arctan2(x, w)))  # 2·atan2(x, w), wrapped to (−π, π]
        roll = np.where(lock, r_lock, roll)
        yaw = np.where(lock, 0.0, yaw)
    return np.stack([roll, pitch, yaw], axis=-1)


def quat_to_matrix(q) -> np.ndarray:
    q = quat_normalize(q)
    w, x, y, z = np.moveaxis(q, -1, 0)
    m = np.stack(
        [
            1 - 2 * (y * y + z * z),
            2 * (x * y - w * z),
            2 * (x * z + w * y),
            2 * (x * y + w * z),
            1 - 2 * (x * x + z * z),
            2 * (y * z - w * x),
            2 * (x * z - w * y),
            2 * (y * z + w * x),
            1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    )
    return m.reshape(q.shape[:-1] + (3, 3))


def quat_from_matrix(m) -> np.ndarray:
    """Rotation matrix (3x3, or (N,3,3)) to quaternion (Shepperd's method)."""
    m = _as(m)
    flat = m.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    for i, r in enumerate(flat):
        tr = r[0, 0] + r[1, 1] + r[2, 2]
        if tr > 0:
            s = 2.0 * np.sqrt(tr + 1.0)
            out[i] = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
        elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
            s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
            out[i] = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
        elif r[1, 1] > r[2, 2]:
            s = 2.0 * np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
            out[i] = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
        else:
            s = 2.0 * np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
            out[i] = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    out = quat_canonical(out / np.linalg.norm(out, axis=-1, keepdims=True))
    return out.reshape(m.shape[:-2] + (4,))


def quat_angle(q) -> np.ndarray:
    """Rotation angle (rad, 0..π) of ``q``."""
    q = quat_normalize(q)
    return 2.0 * np.arccos(np.clip(np.abs(q[..., 0]), 0.0, 1.0))


def quat_slerp(a, b, t) -> np.ndarray:
    a = quat_normalize(a)
    b = quat_normalize(b)
    t = _as(t)[..., None]
    d = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(d < 0, -b, b)
    d = np.abs(d)
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    s = np.sin(theta)
    small = s < 1e-9
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / np.where(small, 1.0, s))
    wb = np.where(small, t, np.sin(t * theta) / np.where(small, 1.0, s))
    return quat_normalize(wa * a + wb * b)


def quat_from_two_vectors(u, v) -> np.ndarray:
    """Shortest rotation taking direction ``u`` to direction ``v``."""
    u = _as(u) / np.linalg.norm(u, axis=-1, keepdims=True)
    v = _as(v) / np.linalg.norm(v, axis=-1, keepdims=True)
    d = np.sum(u * v, axis=-1)
    c = np.cross(u, v)
    q = np.concatenate([(1.0 + d)[..., None], c], axis=-1)
    # antiparallel: rotate by pi around any axis orthogonal to u
    anti = (1.0 + d) < 1e-12
    if np.any(anti):
        ortho = np.cross(u, np.array([1.0, 0.0, 0.0]))
        bad = np.linalg.norm(ortho, axis=-1) < 1e-6
        ortho = np.where(bad[..., None], np.cross(u, np.array([0.0, 1.0, 0.0])), ortho)
        q = np.where(anti[..., None], np.concatenate([np.zeros_like(d)[..., None], ortho], axis=-1), q)
    return quat_normalize(q)


def quat_from_acc_mag(acc, mag=None) -> np.ndarray:
    """Initial ENU orientation from a specific-force reading (and optionally a magnetometer reading).

    At rest the accelerometer measures +g along the sensor's up axis.  Without a magnetometer the yaw
    is chosen as zero (the rotation is the smallest tilt).  With a magnetometer the sensor's horizontal
    magnetic component is aligned with ENU north (+y).
    """
    acc = _as(acc)
    up_s = acc / np.linalg.norm(acc, axis=-1, keepdims=True)
    if mag is None:
        # q rotates sensor->world, so it takes up_s to world up (0,0,1); pick the minimal tilt
        return quat_from_two_vectors(up_s, np.array([0.0, 0.0, 1.0]))
    mag = _as(mag)
    east_s = np.cross(mag, up_s)
    east_s = east_s / np.linalg.norm(east_s, axis=-1, keepdims=True)
    north_s = np.cross(up_s, east_s)
    # columns of R_ws expressed in sensor frame are rows: R_sw = [east; north; up]
    r_sw = np.stack([east_s, north_s, up_s], axis=-2)
    return quat_from_matrix(r_sw)


_FRAME_Q = {
    "ENU": np.array([1.0, 0.0, 0.0, 0.0]),
    # ENU -> NED: x_n = y_e, y_n = x_e, z_n = -z_e  (a pi rotation about (1,1,0)/sqrt2)
    "NED": np.array([0.0, np.sqrt(0.5), np.sqrt(0.5), 0.0]),
    # ENU -> NWU: x = y_e, y = -x_e, z = z_e  (-90 deg about z)
    "NWU": np.array([np.sqrt(0.5), 0.0, 0.0, -np.sqrt(0.5)]),
}


def world_frame_quat(frame: str) -> np.ndarray:
    """Fixed rotation ``q_F_ENU`` such that ``q_F = q_F_ENU ⊗ q_ENU``.

    ``quat_rotate(q_F_ENU, v_ENU)`` gives the same vector in F coordinates (the orientation of ENU
    relative to F).
    """
    key = str(frame).upper()
    if key not in _FRAME_Q:
        raise ValueError(f"unknown world frame {frame!r}; allowed: {', '.join(WORLD_FRAMES)}")
    return _FRAME_Q[key].copy()


def convert_world_frame(q_enu, frame: str) -> np.ndarray:
    """Express sensor-to-ENU orientation(s) relative to ``frame`` instead."""
    return quat_mul(world_frame_quat(frame), q_enu)


# ---- scalar fast paths (one quaternion as plain floats; for per-sample hot paths such as node callbacks,
# where numpy's per-call overhead on 4-element arrays dominates).  Same formulas as the vector versions
# above (tested equal in imu_driver/test/test_common_quat_scalar.py); plain ``math``, so numba can
# compile them too.
import math as _math  # noqa: E402

__all__ += ["quat_mul_scalar", "quat_to_rpy_scalar"]


def quat_mul_scalar(
    aw: float, ax: float, ay: float, az: float, bw: float, bx: float, by: float, bz: float
) -> tuple[float, float, float, float]:
    """Hamilton product ``a ⊗ b`` of two quaternions given as floats; returns ``(w, x, y, z)``
    (= :func:`quat_mul` on one pair)."""
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_to_rpy_scalar(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad) of one quaternion given as floats (= :func:`quat_to_rpy`: normalised first, roll
    with yaw 0 at gimbal lock); raises ``ValueError`` for a zero-norm or non-finite quaternion."""
    n = _math.sqrt(w * w + x * x + y * y + z * z)
    if not (n > 0.0 and _math.isfinite(n)):
        raise ValueError("cannot normalise a zero-norm or non-finite quaternion")
    w, x, y, z = w / n, x / n, y / n, z / n
    sp = 2 * (w * y - z * x)
    pitch = _math.asin(min(1.0, max(-1.0, sp)))
    if abs(sp) >= GIMBAL_LOCK_SIN:
        r = 2.0 * _math.atan2(x, w)
        return _math.atan2(_math.sin(r), _math.cos(r)), pitch, 0.0
    roll = _math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    yaw = _math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def quat_integrate(q0, omega, dt: float) -> np.ndarray:
    """Orientations from body rates: ``q[0] = q0``, ``q[k] = q[k-1] ⊗ exp(½ ω[k-1] Δt)``, normalised.

    Exact for a rate held constant over each step (the strapdown reference used by tests and simulators).
    """
    omega = _as(omega)
    dq = quat_from_rotvec(omega[:-1] * float(dt))
    q = np.empty((omega.shape[0], 4))
    q[0] = quat_normalize(q0)
    for k in range(1, q.shape[0]):
        p = quat_mul(q[k - 1], dq[k - 1])
        q[k] = p / np.linalg.norm(p)
    return q
