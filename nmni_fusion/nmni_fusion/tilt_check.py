"""Does the estimate's tilt agree with gravity?  A check of the output, independent of the filter that made it.

The accelerometer, rotated into the world frame with the estimated orientation, is gravity plus the linear
acceleration.  Over a few seconds the linear acceleration of a robot, a vehicle or a hand-held sensor averages
out, so the low-passed world-frame specific force points up when the estimate's tilt is right.  The angle
between it and the world's up axis is the **tilt disagreement**.  It grows when the estimate is wrong in a way
that no filter corrects by itself:

* the gyro in the wrong unit (deg/s published as rad/s) or with an axis flipped or swapped;
* the accelerometer in other axes than the gyro;
* a gyro bias too large for the filter's tilt correction (a start in motion before the first rest).

It also grows under a linear acceleration sustained for longer than the low-pass (a vehicle accelerating for
many seconds), which is why the check waits :attr:`TiltCheckParams.tilt_check_time` before it warns and says so.

Per sample: :meth:`TiltCheck.update` (plain floats, the node's path: a rotation and a first-order low-pass).
Batch: :func:`tilt_disagreement` runs the same update over arrays (one implementation).  Pure Python, no ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from imu_driver.common.params import ParamSpec, param

__all__ = ["TiltCheckParams", "TiltCheck", "tilt_disagreement"]


@dataclass(frozen=True)
class TiltCheckParams(ParamSpec):
    """The output check: the tilt disagreement of the estimate with the low-passed specific force."""

    tilt_check_tau: float = param(
        5.0,
        "time constant of the low-pass of the world-frame specific force whose angle to the up axis is the "
        "tilt disagreement (0 = check off)",
        unit="s",
        min=0.0,
        max=1000.0,
    )
    tilt_check_max: float = param(
        20.0,
        "diagnostics WARN when the tilt disagreement is above this for tilt_check_time",
        unit="deg",
        min=0.1,
        max=180.0,
    )
    tilt_check_time: float = param(
        5.0,
        "how long the tilt disagreement must be above tilt_check_max before the WARN (the time below it since "
        "counts against it), and below it before the WARN ends",
        unit="s",
        min=0.0,
        max=1000.0,
    )


class TiltCheck:
    """The tilt disagreement of an orientation estimate, sample by sample.

    ``up``: the world frame's up axis in that frame (ENU, NWU: ``(0, 0, 1)``; NED: ``(0, 0, -1)``), where the
    specific force at rest points.  The low-pass starts as the mean of the samples so far, so that its first
    sample weighs no more than any other; the disagreement is reported once it has run for one time constant."""

    def __init__(self, params: TiltCheckParams | None = None, up=(0.0, 0.0, 1.0)):
        self.params = params or TiltCheckParams()
        u = np.asarray(up, dtype=float)
        self.up = tuple(float(v) for v in u / np.linalg.norm(u))
        self.reset()

    def reset(self) -> None:
        # low-passed world-frame specific force (as measured: a sample of large linear acceleration weighs in with its
        # size, which is what makes it average out), or None before the first
        self.f = None
        self.age = 0.0  # time the low-pass has run (s)
        self.n = 1  # samples in the start-up mean
        self.above = 0.0  # time above tilt_check_max less the time below since (s, in [0, tilt_check_time])
        self._warn = False
        self.angle = math.nan  # the current disagreement (deg); NaN until the low-pass has run for tau
        self.max_angle = 0.0  # the largest disagreement reported (deg)
        self.warnings = 0  # times the check went to WARN

    @property
    def enabled(self) -> bool:
        return self.params.tilt_check_tau > 0.0

    @property
    def warning(self) -> bool:
        """The disagreement has been above ``tilt_check_max`` for ``tilt_check_time`` (net of the time below it),
        and not yet below it for ``tilt_check_time``."""
        return self.enabled and self._warn

    def update(self, ax: float, ay: float, az: float, qw: float, qx: float, qy: float, qz: float, dt: float) -> float:
        """Take one sample (specific force in sensor axes, any unit; the orientation sensor -> world) with its
        time step ``dt`` (s); returns the disagreement in degrees (NaN while not yet reported)."""
        p = self.params
        if p.tilt_check_tau <= 0.0:
            return math.nan
        n = math.sqrt(ax * ax + ay * ay + az * az)
        if not (n > 0.0 and math.isfinite(n)) or not (dt >= 0.0 and math.isfinite(dt)):
            return self.angle
        # v' = q v q*: the specific force in world axes
        tx = 2.0 * (qy * az - qz * ay)
        ty = 2.0 * (qz * ax - qx * az)
        tz = 2.0 * (qx * ay - qy * ax)
        wx = ax + qw * tx + (qy * tz - qz * ty)
        wy = ay + qw * ty + (qz * tx - qx * tz)
        wz = az + qw * tz + (qx * ty - qy * tx)
        f = self.f
        if f is None:
            self.f = [wx, wy, wz]
            return self.angle
        # the mean of the samples so far until the low-pass has run for tau (its start weighs nothing extra), then
        # the first-order low-pass
        self.n += 1
        k = 1.0 / self.n if self.age < p.tilt_check_tau else dt / (p.tilt_check_tau + dt)
        f[0] += k * (wx - f[0])
        f[1] += k * (wy - f[1])
        f[2] += k * (wz - f[2])
        self.age += dt
        if self.age < p.tilt_check_tau:
            return self.angle
        fn = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        if not fn > 0.0:
            return self.angle
        u = self.up
        c = (f[0] * u[0] + f[1] * u[1] + f[2] * u[2]) / fn
        self.angle = math.degrees(math.acos(max(-1.0, min(1.0, c))))
        if self.angle > self.max_angle:
            self.max_angle = self.angle
        was = self.warning
        # time above the threshold less the time below since, within [0, tilt_check_time]: an error that swings
        # about the threshold counts by its share of time above it.  The WARN starts when it reaches
        # tilt_check_time and ends when it is back at 0 (tilt_check_time below the threshold)
        up = self.angle > p.tilt_check_max
        self.above = min(p.tilt_check_time, self.above + dt) if up else max(0.0, self.above - dt)
        if up and self.above >= p.tilt_check_time:
            self._warn = True
        elif self.above <= 0.0:
            self._warn = False
        if self.warning and not was:
            self.warnings += 1
        return self.angle

    def message(self) -> str:
        """The WARN text (meaningful while :attr:`warning`)."""
        return (
            f"tilt disagrees with gravity by {self.angle:.1f} deg (above {self.params.tilt_check_max:g} deg for "
            f"{self.above:.1f} s): check the gyro's unit "
            "(rad/s) and the gyro and accelerometer axes; a large uncalibrated gyro bias or a long linear "
            "acceleration also do this"
        )


def tilt_disagreement(q, acc, rate: float, params: TiltCheckParams | None = None, up=(0.0, 0.0, 1.0)):
    """The disagreement (deg, NaN while not yet reported) and the warning flag of every sample of an estimate
    ``q`` (N x 4, w x y z, sensor -> world) against its accelerometer ``acc`` (N x 3) at ``rate`` Hz: the
    per-sample :class:`TiltCheck` run over the arrays."""
    q = np.asarray(q, dtype=float)
    acc = np.asarray(acc, dtype=float)
    if q.ndim != 2 or q.shape[1] != 4 or acc.shape != (q.shape[0], 3):
        raise ValueError(f"q must be N x 4 and acc N x 3 (got {q.shape} and {acc.shape})")
    if not (rate > 0 and math.isfinite(rate)):
        raise ValueError(f"rate must be > 0 Hz (got {rate})")
    chk = TiltCheck(params, up)
    dt = 1.0 / rate
    angle = np.empty(q.shape[0])
    warn = np.zeros(q.shape[0], dtype=bool)
    for i, (row, a) in enumerate(zip(q.tolist(), acc.tolist())):
        angle[i] = chk.update(a[0], a[1], a[2], row[0], row[1], row[2], row[3], dt)
        warn[i] = chk.warning
    return angle, warn
