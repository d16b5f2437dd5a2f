"""FusionNode: thin ROS 2 adapter around :class:`nmni_fusion.core.OrientationFilter`.

Subscribes ``imu/data_raw`` (sensor_msgs/Imu) and, with ``use_mag``, ``imu/mag`` (sensor_msgs/MagneticField,
latest sample used; IMU samples are never held back for it).  Publishes ``imu/data`` (the input with the
orientation filled in), ``imu/rpy`` (geometry_msgs/Vector3Stamped, rad), optionally TF (needs tf2_msgs),
and ``/diagnostics``.  Service ``~/restart_bias_calibration`` (std_srvs/Trigger).
"""
from __future__ import annotations

import collections
import math
import time

import numpy as np
from geometry_msgs.msg import TransformStamped, Vector3Stamped
from rclpy.node import Node
from sensor_msgs.msg import Imu, MagneticField
from std_srvs.srv import Trigger

from imu_driver.common.msg_conv import (cov_diag, imu_to_arrays, make_imu, make_vector3_stamped, mag_to_array,
                                        quat_to_msg, stamp_to_sec)
from imu_driver.common.params import ParamSpec
from imu_driver.common.ros_node import DiagnosticsPublisher, SpecParameters, sensor_qos_kwargs

from .core import OrientationFilter, make_config, tf_rotation
from .params import (ALGORITHM_SPECS, CommonParams, ComplementaryParams, ImprovedParams, KalmanParams,
                     MadgwickParams, MahonyParams, NmniParams, NodeParams)

__all__ = ["FusionNode", "main", "all_specs", "config_yaml", "OK", "WARN", "ERROR"]

OK, WARN, ERROR = 0, 1, 2  # diagnostic_msgs/DiagnosticStatus levels as ints

FILTER_SPECS = (CommonParams, NmniParams, ImprovedParams, MadgwickParams, MahonyParams, ComplementaryParams,
                KalmanParams)


def all_specs() -> tuple[type[ParamSpec], ...]:
    """Every parameter spec the node declares (NodeParams first)."""
    return (NodeParams,) + FILTER_SPECS


def config_yaml(node_name: str = "/**") -> str:
    """The shipped config/nmni_fusion.yaml: every spec's ``to_yaml`` merged under one node."""
    parts = [s.to_yaml(node_name).splitlines() for s in all_specs()]
    lines = ["# generated from nmni_fusion.node.config_yaml() (NodeParams, " +
             ", ".join(s.__name__ for s in FILTER_SPECS) + "); do not edit by hand"]
    lines += parts[0][1:3]
    for p in parts:
        lines += p[3:]
    return "\n".join(lines) + "\n"


def markdown_tables() -> str:
    return "\n".join(f"**{s.__name__}**\n\n{s.markdown_table()}" for s in all_specs())


try:  # tf2_msgs is not always installable (no wheel); TF is then disabled with one warning
    from tf2_msgs.msg import TFMessage  # type: ignore
except ImportError:  # pragma: no cover - depends on the environment
    TFMessage = None


class FusionNode(Node):
    def __init__(self, node_name: str = "nmni_fusion", **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = SpecParameters(self, all_specs(), on_change=self._on_params)
        npar: NodeParams = self.params.get(NodeParams)
        self.filter = OrientationFilter(config=self._make_config(self.params.values))
        self.counts = collections.Counter(received=0, published=0, skipped=0, skipped_nonfinite=0,
                                          skipped_zero_norm=0, resets=0, resets_backwards=0, resets_gap=0,
                                          mag_received=0, mag_skipped=0, calibrations=0)
        self._last_t: float | None = None
        self._last_rx: float | None = None
        self._last_skip_wall = -1e9
        self._rx_times: collections.deque = collections.deque(maxlen=20000)
        self._mag: np.ndarray | None = None
        self._mag_t: float | None = None
        self._start_wall = time.monotonic()
        self.pub_imu = self.create_publisher(Imu, "imu/data", 10)
        self.pub_rpy = self.create_publisher(Vector3Stamped, "imu/rpy", 10)
        self.sub_imu = self.create_subscription(Imu, "imu/data_raw", self._on_imu, **sensor_qos_kwargs())
        self.sub_mag = None
        if npar.use_mag:
            self.sub_mag = self.create_subscription(MagneticField, "imu/mag", self._on_mag, **sensor_qos_kwargs())
        self.pub_tf = None
        if npar.publish_tf:
            if TFMessage is None:
                self.get_logger().warning("publish_tf is true but tf2_msgs is not installed: TF disabled")
            else:
                self.pub_tf = self.create_publisher(TFMessage, "/tf", 10)
        self.srv = self.create_service(Trigger, "~/restart_bias_calibration", self._on_recalibrate)
        self.diag = DiagnosticsPublisher(self, self._status, period=1.0)
        self.get_logger().info(
            f"{npar.algorithm} ({'NMNI' if npar.nmni else 'raw gyro'}, {'9D' if npar.use_mag else '6D'}, "
            f"{self.params.get(CommonParams).variant}) -> {self.params.get(CommonParams).world_frame}")

    # ---- parameters ----------------------------------------------------------------------------------
    @staticmethod
    def _make_config(values: dict):
        npar: NodeParams = values["NodeParams"]
        kw = {}
        for spec in (CommonParams, NmniParams, ImprovedParams, ALGORITHM_SPECS[npar.algorithm]):
            kw.update(values[spec.__name__].to_dict())
        return make_config(npar.algorithm, npar.nmni, **kw)

    def _on_params(self, values: dict) -> None:
        cfg = self._make_config(values)
        npar: NodeParams = values["NodeParams"]
        kw = {k: v for k, v in cfg.values().items()}
        changed = kw != self.filter.config.values()
        self.filter.set_params(**kw)
        if changed:
            self.get_logger().info(f"parameters applied ({npar.algorithm})")

    # ---- callbacks -----------------------------------------------------------------------------------
    def _on_mag(self, msg: MagneticField) -> None:
        m = mag_to_array(msg)
        if not np.all(np.isfinite(m)) or not np.linalg.norm(m) > 0.0:
            self.counts["mag_skipped"] += 1
            self._last_skip_wall = time.monotonic()
            return
        self.counts["mag_received"] += 1
        self._mag = m
        self._mag_t = stamp_to_sec(msg.header.stamp)

    def _skip(self, reason: str) -> None:
        self.counts["skipped"] += 1
        self.counts["skipped_" + reason] += 1
        self._last_skip_wall = time.monotonic()
        if self.counts["skipped"] == 1 or self.counts["skipped"] % 1000 == 0:
            self.get_logger().warning(f"skipped input sample ({reason}); {self.counts['skipped']} so far")

    def _reset(self, why: str, key: str) -> None:
        self.filter.reset(recalibrate=False)
        self.counts["resets"] += 1
        self.counts[key] += 1
        self.get_logger().warning(f"filter reset: {why} (reset #{self.counts['resets']})")

    def _on_imu(self, msg: Imu) -> None:
        now = time.monotonic()
        self.counts["received"] += 1
        self._last_rx = now
        self._rx_times.append(now)
        t, gyr, acc, _ = imu_to_arrays(msg)
        if not (np.all(np.isfinite(gyr)) and np.all(np.isfinite(acc)) and math.isfinite(t)):
            self._skip("nonfinite")
            return
        if not np.linalg.norm(acc) > 0.0:
            self._skip("zero_norm")
            return
        npar: NodeParams = self.params.get(NodeParams)
        if self._last_t is not None:
            if t < self._last_t:
                self._reset(f"stamp went backwards by {self._last_t - t:.6f} s", "resets_backwards")
                self._last_t = None
            elif npar.max_gap > 0.0 and t - self._last_t > npar.max_gap:
                self._reset(f"stamp gap of {t - self._last_t:.3f} s > max_gap {npar.max_gap:g} s", "resets_gap")
                self._last_t = None
        if self._last_t is None:
            dt = npar.constant_dt if npar.constant_dt > 0.0 else 0.0
        else:
            dt = npar.constant_dt if npar.constant_dt > 0.0 else t - self._last_t
        self._last_t = t
        mag = None
        if npar.use_mag and self._mag is not None:
            if npar.mag_timeout <= 0.0 or abs(t - self._mag_t) <= npar.mag_timeout:
                mag = self._mag
        status = self.filter.update(gyr, acc, mag, dt)
        q = self.filter.q
        if status == "skipped" or not np.all(np.isfinite(q)):
            self._skip("nonfinite")
            self.filter.reset(recalibrate=False)
            return
        out = make_imu(msg.header.stamp, msg.header.frame_id, gyr, acc, q,
                       gyr_cov=msg.angular_velocity_covariance, acc_cov=msg.linear_acceleration_covariance,
                       q_cov=cov_diag(npar.orientation_stddev))
        self.pub_imu.publish(out)
        self.pub_rpy.publish(make_vector3_stamped(msg.header.stamp, msg.header.frame_id, self.filter.rpy))
        if self.pub_tf is not None:
            self.pub_tf.publish(TFMessage(transforms=[self.transform(msg.header.stamp, msg.header.frame_id, q)]))
        self.counts["published"] += 1
        if self.counts["skipped"] and now - self._last_skip_wall < 0.05:
            self.diag.check_level_change()

    def transform(self, stamp, child_frame: str, q) -> TransformStamped:
        """TF for orientation ``q``: world -> sensor, or sensor -> world with ``reverse_tf``."""
        npar: NodeParams = self.params.get(NodeParams)
        ts = TransformStamped()
        ts.header.stamp = stamp
        if npar.reverse_tf:
            ts.header.frame_id, ts.child_frame_id = child_frame, npar.world_frame_id
        else:
            ts.header.frame_id, ts.child_frame_id = npar.world_frame_id, child_frame
        ts.transform.rotation = quat_to_msg(tf_rotation(q, reverse=npar.reverse_tf))
        return ts

    def _on_recalibrate(self, request, response):
        self.filter.restart_calibration()
        self.counts["calibrations"] += 1
        n = self.params.get(NmniParams)
        response.success = True
        response.message = (f"bias calibration restarted: keep the sensor still for "
                            f"{n.nmni_bias_samples + n.nmni_window} samples")
        self.get_logger().info(response.message)
        return response

    # ---- diagnostics ---------------------------------------------------------------------------------
    def input_rate(self) -> float:
        now = time.monotonic()
        while self._rx_times and now - self._rx_times[0] > 1.0:
            self._rx_times.popleft()
        return float(len(self._rx_times))

    def _status(self):
        npar: NodeParams = self.params.get(NodeParams)
        now = time.monotonic()
        kv = {"algorithm": npar.algorithm, "nmni": npar.nmni, "use_mag": npar.use_mag,
              "input_rate_hz": self.input_rate(), "calibrating": self.filter.calibrating}
        stat = self.filter.stationary
        th = self.filter.threshold
        bias = self.filter.bias
        for i, ax in enumerate("xyz"):
            kv[f"{ax}_state"] = "stationary" if stat[i] else "moving"
            kv[f"{ax}_omega_th_rad_s"] = float(th[i])
            kv[f"{ax}_omega_bias_rad_s"] = float(bias[i])
        kv.update({k: int(v) for k, v in sorted(self.counts.items())})
        ref = self._last_rx if self._last_rx is not None else self._start_wall
        if now - ref > npar.stale_timeout:
            level, msg = ERROR, ("no input on imu/data_raw" if self._last_rx is None
                                 else f"input stale for {now - ref:.1f} s")
        elif now - self._last_skip_wall < 2.0:
            level, msg = WARN, f"skipping bad samples ({self.counts['skipped']} so far)"
        elif self.filter.calibrating:
            level, msg = OK, "calibrating gyro bias (keep still)"
        else:
            level, msg = OK, "ok"
        return [("", level, msg, kv)]


def main(args=None) -> int:
    """Console script ``nmni-fusion``: spin until Ctrl-C/SIGTERM; a bad start-up parameter is one line, exit 2."""
    from imu_driver.node_main import run_node
    return run_node(FusionNode, args, prog="nmni-fusion")


if __name__ == "__main__":
    main()
