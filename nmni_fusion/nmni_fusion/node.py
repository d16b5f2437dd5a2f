"""FusionNode: thin ROS 2 adapter around :class:`nmni_fusion.core.OrientationFilter`.

Subscribes ``imu/data_raw`` (sensor_msgs/Imu) and, with ``use_mag``, ``imu/mag`` (sensor_msgs/MagneticField,
latest sample used; IMU samples are never held back for it).  Publishes ``imu/data`` (the input with the
orientation filled in), ``imu/rpy`` (geometry_msgs/Vector3Stamped, rad), optionally TF (needs tf2_msgs),
and ``/diagnostics``.  Service ``~/restart_bias_calibration`` (std_srvs/Trigger).

Inputs use sensor-data QoS (best effort) with a queue depth of :data:`INPUT_QUEUE_DEPTH` (100) instead of 5, so a
short stall of the node's thread at kHz rates does not drop samples; override with
``qos_overrides./<ns>/imu/data_raw.subscription.depth`` (and ``.reliability``).  The IMU callback is written for
kHz input: plain-float checks, :meth:`OrientationFilter.update_scalar`, the scalar quaternion helpers of
``imu_driver.common.quaternion``, and ``imu/data`` is the received message itself with the orientation filled in
(see ``docs/evaluation.md``, node latency).
"""

from __future__ import annotations

import collections
import math
import threading
import time

import numpy as np
from geometry_msgs.msg import TransformStamped, Vector3Stamped
from rclpy.node import Node
from sensor_msgs.msg import Imu, MagneticField
from std_srvs.srv import Trigger

from imu_driver.common import cdr_imu, jit_fallback
from imu_driver.common.msg_conv import cov_diag, quat_to_msg, stamp_to_sec
from imu_driver.common.params import ParamSpec
from imu_driver.common.plausibility import Plausibility, PlausibilityParams
from imu_driver.common.quaternion import (
    convert_world_frame,
    quat_conj,
    quat_from_acc_mag,
    quat_from_rpy,
    quat_mul,
    quat_normalize,
    quat_rotate,
    quat_to_rpy_scalar,
    world_frame_quat,
)
from imu_driver.common.ros_node import DiagnosticsPublisher, SpecParameters, hardware_id, sensor_qos_kwargs

from . import kernels as K
from .bias_store import BiasStoreError, load_bias, save_bias
from .core import OrientationFilter, make_config, tf_rotation
from .imu_tools_compat import (
    ALL_ALIASES,
    COMPLEMENTARY_DEFAULTS,
    COMPLEMENTARY_DROPIN_ALIASES,
    MADGWICK_ALIASES,
    MADGWICK_DEFAULTS,
    complementary_ros_name,
    dropin_ros_name,
)
from .tilt_check import TiltCheck, TiltCheckParams
from .params import (
    ALGORITHM_SPECS,
    FILTER_SPECS,
    RECOMMENDED,
    CommonParams,
    ImprovedParams,
    NmniParams,
    NodeParams,
)
from .warm import warm_fusion

__all__ = ["FusionNode", "main", "all_specs", "config_yaml", "OK", "WARN", "ERROR"]

OK, WARN, ERROR = 0, 1, 2  # diagnostic_msgs/DiagnosticStatus levels as ints
GRAVITY = 9.80665

#: Default depth of the (best-effort, sensor-data) input queues imu/data_raw and imu/mag.  rclpy's sensor-data
#: profile has depth 5 (5 ms at 1 kHz): a short scheduling hiccup of the node's thread then drops samples, and
#: every dropped sample is a gap in the gyro integration.  Override per topic with the standard parameters
#: ``qos_overrides./<ns>/imu/data_raw.subscription.depth`` (and ``.reliability``, ``.history``).
INPUT_QUEUE_DEPTH = 100

#: after this many consecutive samples whose header stamp is zero or did not advance, Δt comes from
#: the receive times (:meth:`FusionNode.receive_interval`) and diagnostics WARN
FROZEN_STAMPS = 3


def all_specs() -> tuple[type[ParamSpec], ...]:
    """Every parameter spec the node declares (NodeParams first)."""
    return (NodeParams,) + FILTER_SPECS + (PlausibilityParams, TiltCheckParams)


def config_yaml(node_name: str = "/**") -> str:
    """The shipped config/nmni_fusion.yaml: every spec's ``to_yaml`` merged under one node."""
    parts = [
        s.to_yaml(node_name, {k: v for k, v in FusionNode.DEFAULTS.items() if k in s.names()}).splitlines()
        for s in all_specs()
    ]
    lines = [
        "# generated from nmni_fusion.node.config_yaml() (NodeParams, "
        + ", ".join(s.__name__ for s in all_specs()[1:])
        + "); do not edit by hand"
    ]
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
    #: spec defaults replaced for this executable: the recommended settings (``params.RECOMMENDED``); the imu_tools
    #: drop-ins replace them with imu_tools' own (imu_tools_compat.*_DEFAULTS)
    DEFAULTS: dict = RECOMMENDED
    ALIASES = ALL_ALIASES
    #: our parameter name -> the ROS name this executable declares (None: the same; the imu_tools drop-in
    #: prefixes the suite's extras with ``nmni.``)
    ROS_NAME = None

    @classmethod
    def param_specs(cls):
        """The parameter specs this node declares (``--help`` lists them)."""
        return all_specs()

    def __init__(self, node_name: str = "nmni_fusion", **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = SpecParameters(
            self,
            all_specs(),
            on_change=self._on_params,
            defaults=self.DEFAULTS,
            aliases=self.ALIASES,
            ros_name=type(self).ROS_NAME,
        )
        npar: NodeParams = self.params.get(NodeParams)
        self.filter = OrientationFilter(config=self._make_config(self.params.values))
        self.counts = collections.Counter(
            received=0,
            published=0,
            skipped=0,
            skipped_nonfinite=0,
            skipped_zero_norm=0,
            skipped_implausible=0,
            skipped_out_of_order=0,
            resets=0,
            resets_backwards=0,
            resets_gap=0,
            dt_from_receive_time=0,
            mag_received=0,
            mag_skipped=0,
            mag_implausible=0,
            calibrations=0,
            bias_state_errors=0,
        )
        self.plaus = Plausibility(self.params.get(PlausibilityParams))
        # the output check: does the estimate's tilt agree with the low-passed specific force (nmni_fusion.tilt_check)
        self.tilt = TiltCheck(self.params.get(TiltCheckParams), up=self._world_up(self.params.values))
        self._tilt_warning = False
        self._frozen_stamps = 0  # consecutive samples whose header stamp did not advance
        self._last_fallback_wall = -1e9
        self._last_t: float | None = None
        self._last_rx: float | None = None
        self._last_skip_wall = -1e9
        self._rx_times: collections.deque = collections.deque(maxlen=20000)
        self._mag: np.ndarray | None = None
        self._mag_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._mag_t: float | None = None
        self._npar: NodeParams = npar
        self._bias_key: str | None = None  # the input's frame_id, known from the first sample
        self._bias_saved = None  # the bias last written to bias_state_file
        self._bias_state_msg = ""  # the last state-file problem ('' = none)
        self._q_cov = np.array(cov_diag(npar.orientation_stddev))
        self._q_cov_t = tuple(float(c) for c in self._q_cov)
        self._rpy_msg = Vector3Stamped()  # reused: publish() serialises synchronously
        self._start_wall = time.monotonic()
        self.pub_imu = self.create_publisher(Imu, "imu/data", 10)
        self.pub_rpy = self.create_publisher(Vector3Stamped, "imu/rpy", 10)
        # cold start: serve from the kernels' pure-Python form at once while the compiled form is compiled (or
        # loaded from the numba cache) in a background thread; an empty cache costs neither time nor samples
        warm_fusion(self.filter.config)
        # raw (serialised) input: the hot path reads the six floats straight from the CDR bytes and republishes
        # the same bytes with the orientation patched in (imu_driver.common.cdr_imu); anything else (big-endian
        # CDR, TF output, the imu_tools output options) goes through the deserialised message path _on_imu
        self.sub_imu = self.create_subscription(
            Imu, "imu/data_raw", self._on_imu_raw, **sensor_qos_kwargs(INPUT_QUEUE_DEPTH), raw=True
        )
        self.sub_mag = None
        if npar.use_mag:
            self.sub_mag = self.create_subscription(
                MagneticField, "imu/mag", self._on_mag, **sensor_qos_kwargs(INPUT_QUEUE_DEPTH)
            )
        self.pub_tf = None
        if npar.publish_tf:
            if TFMessage is None:
                self.get_logger().warning("publish_tf is true but tf2_msgs is not installed: TF disabled")
            else:
                self.pub_tf = self.create_publisher(TFMessage, "/tf", 10)
        self._setup_compat(npar)
        self.srv = self.create_service(Trigger, "~/restart_bias_calibration", self._on_recalibrate)
        self.diag = DiagnosticsPublisher(
            self,
            self._status,
            period=1.0,
            task="orientation filter",
            hardware_id=hardware_id(self, "orientation filter"),
        )
        if npar.expected_rate_hz > 0:
            for name, key in (("imu/data_raw rate", "received"), ("imu/data rate", "published")):
                self.diag.add_rate(
                    name,
                    lambda k=key: self.counts[k],
                    min_hz=npar.expected_rate_hz,
                    max_hz=npar.expected_rate_hz,
                    tolerance=npar.rate_tolerance,
                )
        # the start-up line from a helper thread: rclpy's first log call of a process resolves the caller
        # through inspect (a realpath of every loaded module, ~0.1-1 s), which must not delay the first sample
        msg = (
            f"{npar.algorithm} ({'NMNI' if npar.nmni else 'raw gyro'}, {'9D' if npar.use_mag else '6D'}, "
            f"{self.params.get(CommonParams).variant}) -> {self.params.get(CommonParams).world_frame}"
        )
        threading.Thread(target=self.get_logger().info, args=(msg,), name="startup-log", daemon=True).start()

    # ---- parameters ----------------------------------------------------------------------------------
    @staticmethod
    def _make_config(values: dict):
        npar: NodeParams = values["NodeParams"]
        kw = {}
        for spec in (CommonParams, NmniParams, ImprovedParams, ALGORITHM_SPECS[npar.algorithm]):
            kw.update(values[spec.__name__].to_dict())
        return make_config(npar.algorithm, npar.nmni, **kw)

    @staticmethod
    def _world_up(values: dict) -> tuple[float, float, float]:
        """The world frame's up axis in its own axes (where the specific force at rest points)."""
        return tuple(quat_rotate(world_frame_quat(values["CommonParams"].world_frame), [0.0, 0.0, 1.0]).tolist())

    def _on_params(self, values: dict) -> None:
        self.plaus.set_params(values[PlausibilityParams.__name__])
        self.tilt.params = values[TiltCheckParams.__name__]
        self.tilt.up = self._world_up(values)
        cfg = self._make_config(values)
        npar: NodeParams = values["NodeParams"]
        kw = {k: v for k, v in cfg.values().items()}
        changed = kw != self.filter.config.values()
        self.filter.set_params(**kw)
        self._npar = npar
        self._q_cov = np.array(cov_diag(npar.orientation_stddev))
        self._update_post(npar)
        self._q_cov_t = tuple(float(c) for c in self._q_cov)
        if changed:
            self.get_logger().info(f"parameters applied ({npar.algorithm})")

    # ---- callbacks -----------------------------------------------------------------------------------
    def _on_mag(self, msg: MagneticField) -> None:
        f = msg.magnetic_field
        mx, my, mz = f.x, f.y, f.z
        if not (math.isfinite(mx) and math.isfinite(my) and math.isfinite(mz)) or not mx * mx + my * my + mz * mz > 0.0:
            self.counts["mag_skipped"] += 1
            self._last_skip_wall = time.monotonic()
            return
        if not self.plaus.mag_ok(mx, my, mz):
            self.counts["mag_implausible"] += 1
            return
        self.counts["mag_received"] += 1
        npar = self._npar
        mx, my, mz = mx - npar.mag_bias_x, my - npar.mag_bias_y, mz - npar.mag_bias_z  # hard iron (imu_tools)
        self._mag_xyz = (mx, my, mz)
        self._mag = np.array(self._mag_xyz)
        self._mag_t = stamp_to_sec(msg.header.stamp)

    def _skip(self, reason: str) -> None:
        self.counts["skipped"] += 1
        self.counts["skipped_" + reason] += 1
        self._last_skip_wall = time.monotonic()
        if self.counts["skipped"] == 1 or self.counts["skipped"] % 1000 == 0:
            self.get_logger().warning(f"skipped input sample ({reason}); {self.counts['skipped']} so far")

    def _reset(self, why: str, key: str) -> None:
        self.filter.reset(recalibrate=False)
        self.tilt.reset()
        self.counts["resets"] += 1
        self.counts[key] += 1
        self.get_logger().warning(f"filter reset: {why} (reset #{self.counts['resets']})")

    def _on_imu_raw(self, data: bytes) -> None:
        # hot path (up to kHz rates): no deserialisation, no message objects; imu/rpy only with a subscriber
        lay = cdr_imu.imu_offsets(data) if (self.pub_tf is None and self._post is None) else None
        if lay is None:
            from rclpy.serialization import deserialize_message

            try:
                msg = deserialize_message(data, Imu)
            except Exception:  # noqa: BLE001 - a corrupt buffer is a skipped sample, never a crash
                self.counts["received"] += 1
                self._skip("nonfinite")
                return
            self._on_imu(msg)
            return
        sec, nsec, hend, off = lay
        if self._bias_key is None:
            self._first_frame(bytes(data[16:hend]).rstrip(b"\0").decode("utf-8", "replace"))
        gx, gy, gz, ax, ay, az = cdr_imu.imu_values(data, off)
        q = self._step(now := time.monotonic(), sec + nsec * 1e-9, gx, gy, gz, ax, ay, az)
        if q is None:
            return
        qw, qx, qy, qz = q
        self.pub_imu.publish(cdr_imu.with_orientation(data, off, qx, qy, qz, qw, self._q_cov_t))
        if self.pub_rpy.get_subscription_count():
            self.pub_rpy.publish(cdr_imu.vector3_stamped(data, hend, *quat_to_rpy_scalar(qw, qx, qy, qz)))
        counts = self.counts
        counts["published"] += 1
        if counts["skipped"] and now - self._last_skip_wall < 0.05:
            self.diag.check_level_change()

    def _on_imu(self, msg: Imu) -> None:
        """The deserialised-message path (big-endian input, TF output); same filtering as the raw path."""
        now = time.monotonic()
        header = msg.header
        if self._bias_key is None:
            self._first_frame(header.frame_id)
        w = msg.angular_velocity
        a = msg.linear_acceleration
        q = self._step(now, stamp_to_sec(header.stamp), w.x, w.y, w.z, a.x, a.y, a.z)
        if q is None:
            return
        qw, qx, qy, qz = q
        if self._post is not None:  # imu_tools output options (stateless, yaw offset, gravity, debug topics)
            mx, my, mz, use_mag = self._last_mag_used
            qw, qx, qy, qz = self._post(msg, qw, qx, qy, qz, a.x, a.y, a.z, mx, my, mz, use_mag)
            q = (qw, qx, qy, qz)
        # imu/data = the input message with the orientation filled in (the received message is ours; publish()
        # serialises it synchronously)
        o = msg.orientation
        o.x, o.y, o.z, o.w = qx, qy, qz, qw
        msg.orientation_covariance = self._q_cov
        self.pub_imu.publish(msg)
        r = self._rpy_msg
        r.header = header
        v = r.vector
        v.x, v.y, v.z = quat_to_rpy_scalar(qw, qx, qy, qz)
        self.pub_rpy.publish(r)
        if self.pub_tf is not None:
            self.pub_tf.publish(TFMessage(transforms=[self.transform(header.stamp, header.frame_id, np.array(q))]))
        counts = self.counts
        counts["published"] += 1
        if counts["skipped"] and now - self._last_skip_wall < 0.05:
            self.diag.check_level_change()

    def _step(self, now: float, t: float, gx: float, gy: float, gz: float, ax: float, ay: float, az: float):
        """Count, validate, handle stamp gaps / reversals, run the filter; the orientation (w, x, y, z) to
        publish, or None (sample skipped and counted)."""
        counts = self.counts
        counts["received"] += 1
        self._last_rx = now
        self._rx_times.append(now)
        isfinite = math.isfinite
        if not (
            isfinite(gx)
            and isfinite(gy)
            and isfinite(gz)
            and isfinite(ax)
            and isfinite(ay)
            and isfinite(az)
            and isfinite(t)
        ):
            self._skip("nonfinite")
            return None
        plaus = self.plaus
        if not (plaus.gyro_ok(gx, gy, gz) and plaus.acc_ok(ax, ay, az)):
            self._skip("implausible")  # a finite but absurd value never reaches the filter or the calibration
            self.diag.check_level_change()
            return None
        if not ax * ax + ay * ay + az * az > 0.0:  # the squared norm is > 0 exactly when the norm is
            self._skip("zero_norm")
            return None
        npar = self._npar
        last_t = self._last_t
        if last_t is not None:
            if t < last_t:
                if npar.max_gap > 0.0 and last_t - t <= npar.max_gap:
                    # a small step back (one late / reordered sample): drop it, keep the state
                    self._skip("out_of_order")
                    return None
                self._reset(f"stamp went backwards by {last_t - t:.6f} s", "resets_backwards")
                last_t = None
            elif npar.max_gap > 0.0 and t - last_t > npar.max_gap:
                self._reset(f"stamp gap of {t - last_t:.3f} s > max_gap {npar.max_gap:g} s", "resets_gap")
                last_t = None
        # a driver that never sets stamps (all zero) or repeats them: Δt from the receive times instead
        self._frozen_stamps = self._frozen_stamps + 1 if (t == 0.0 or t == last_t) else 0
        if npar.constant_dt > 0.0:
            dt = npar.constant_dt
        elif self._frozen_stamps >= FROZEN_STAMPS:
            dt = self.receive_interval()
            counts["dt_from_receive_time"] += 1
            first = now - self._last_fallback_wall > 2.0
            self._last_fallback_wall = now
            if first:
                self.diag.check_level_change()
        else:
            dt = 0.0 if last_t is None else t - last_t
        self._last_t = t
        use_mag = False
        mx = my = mz = 0.0
        if npar.use_mag and self._mag_t is not None:
            if npar.mag_timeout <= 0.0 or abs(t - self._mag_t) <= npar.mag_timeout:
                use_mag = True
                mx, my, mz = self._mag_xyz
        status = self.filter.update_scalar(gx, gy, gz, ax, ay, az, mx, my, mz, use_mag, dt)
        q = self.filter.orientation()
        qw, qx, qy, qz = q
        if status == "skipped" or not (
            isfinite(qw)
            and isfinite(qx)
            and isfinite(qy)
            and isfinite(qz)
            and qw * qw + qx * qx + qy * qy + qz * qz > 0.0
        ):
            self._skip("nonfinite")
            self.filter.reset(recalibrate=False)
            self.tilt.reset()
            return None
        self.tilt.update(ax, ay, az, qw, qx, qy, qz, dt)
        if self.tilt.warning != self._tilt_warning:
            self._tilt_warning = not self._tilt_warning
            self.diag.check_level_change()
        if self._post is not None:  # only the imu_tools output options (_on_imu) need it: not on the hot path
            self._last_mag_used = (mx, my, mz, use_mag)
        return q

    def transform(self, stamp, child_frame: str, q) -> TransformStamped:
        """TF for orientation ``q``: world -> sensor, or sensor -> world with ``reverse_tf``.

        With ``tf_child_frame_id`` (e.g. base_link, whose static mount carries the sensor frame) the child is
        that frame: q_world_child = q_world_sensor ⊗ q_child_sensor⁻¹ (``tf_mount_rpy`` = the sensor's mount)."""
        npar: NodeParams = self.params.get(NodeParams)
        if npar.tf_child_frame_id:
            child_frame = npar.tf_child_frame_id
            q = quat_mul(np.asarray(q, dtype=float), quat_conj(quat_from_rpy(*npar.tf_mount_rpy)))
        ts = TransformStamped()
        ts.header.stamp = stamp
        if npar.reverse_tf:
            ts.header.frame_id, ts.child_frame_id = child_frame, npar.world_frame_id
        else:
            ts.header.frame_id, ts.child_frame_id = npar.world_frame_id, child_frame
        ts.transform.rotation = quat_to_msg(tf_rotation(q, reverse=npar.reverse_tf))
        return ts

    # ---- imu_tools output options ---------------------------------------------------------------------
    def _setup_compat(self, npar: NodeParams) -> None:
        """imu_filter_madgwick's output options: publish_debug_topics, stateless, remove_gravity_vector,
        yaw_offset/declination (the per-sample work is only done when one of them is on)."""
        self.pub_rpy_filtered = self.pub_rpy_raw = None
        if npar.publish_debug_topics:
            self.pub_rpy_filtered = self.create_publisher(Vector3Stamped, "imu/rpy/filtered", 5)
            self.pub_rpy_raw = self.create_publisher(Vector3Stamped, "imu/rpy/raw", 5)
        self._update_post(npar)

    def _update_post(self, npar: NodeParams) -> None:
        active = (
            npar.stateless
            or npar.publish_debug_topics
            or npar.remove_gravity_vector
            or npar.yaw_offset != 0.0
            or npar.declination != 0.0
        )
        self._post = self._compat_output if active else None

    def _compat_output(self, msg, qw, qx, qy, qz, ax, ay, az, mx, my, mz, use_mag):
        npar = self._npar
        frame = self.params.get(CommonParams).world_frame
        raw = None
        if npar.stateless or self.pub_rpy_raw is not None:  # the acc (+mag) orientation of this sample
            raw = convert_world_frame(quat_from_acc_mag([ax, ay, az], [mx, my, mz] if use_mag else None), frame)
            if not np.all(np.isfinite(raw)):
                raw = None
        if npar.stateless and raw is not None:
            qw, qx, qy, qz = (float(v) for v in raw)
        off = npar.yaw_offset - npar.declination  # imu_tools: yaw_offset_total = yaw_offset - declination
        if off != 0.0:
            qw, qx, qy, qz = (
                float(v) for v in quat_normalize(quat_mul(quat_from_rpy(0.0, 0.0, off), [qw, qx, qy, qz]))
            )
        if npar.remove_gravity_vector:  # specific force of gravity in the sensor frame, from the orientation
            f_world = np.array([0.0, 0.0, -GRAVITY if frame.upper() == "NED" else GRAVITY])
            g = quat_rotate(quat_conj([qw, qx, qy, qz]), f_world)
            la = msg.linear_acceleration
            la.x, la.y, la.z = ax - float(g[0]), ay - float(g[1]), az - float(g[2])
        if self.pub_rpy_filtered is not None:
            r = Vector3Stamped()
            r.header = msg.header
            r.vector.x, r.vector.y, r.vector.z = quat_to_rpy_scalar(qw, qx, qy, qz)
            self.pub_rpy_filtered.publish(r)
            if raw is not None:
                r2 = Vector3Stamped()
                r2.header = msg.header
                r2.vector.x, r2.vector.y, r2.vector.z = quat_to_rpy_scalar(*(float(v) for v in raw))
                self.pub_rpy_raw.publish(r2)
        return qw, qx, qy, qz

    def _first_frame(self, frame_id: str) -> None:
        """The first sample's frame_id keys the bias state file: start from the bias stored for this sensor."""
        self._bias_key = frame_id
        path = self._npar.bias_state_file
        if not path:
            return
        try:
            b = load_bias(path, frame_id)
        except BiasStoreError as e:
            self.counts["bias_state_errors"] += 1
            self._bias_state_msg = str(e)
            self.get_logger().warning(f"{e}: starting from bias 0")
            return
        if b is not None:
            self.filter.set_bias(b)
            self._bias_saved = tuple(b)
            self.get_logger().info(f"gyro bias of {frame_id!r} from {path}: {b} rad/s (until the next rest)")

    def _save_bias(self) -> None:
        path = self._npar.bias_state_file
        if not (path and self._bias_key is not None and self.filter.bias_calibrated):
            return
        b = tuple(float(v) for v in self.filter.bias)
        if self._bias_saved is not None and max(abs(x - y) for x, y in zip(b, self._bias_saved)) < 1e-7:
            return
        try:
            save_bias(path, self._bias_key, b)
            self._bias_saved = b
        except OSError as e:
            self.counts["bias_state_errors"] += 1
            self._bias_state_msg = f"bias state file {path}: {' '.join(str(e).split())}"
            self.get_logger().warning(self._bias_state_msg)

    def _on_recalibrate(self, request, response):
        self.filter.restart_calibration()
        self.counts["calibrations"] += 1
        c = self.filter.config
        response.success = True
        if c.record.nmni_startup == K.STARTUP_THESIS:
            response.message = f"bias calibration restarted: keep the sensor still for {c.n_bias + c.n_window} samples"
        else:
            response.message = (
                "bias calibration restarted: a new bias is adopted at the next rest of "
                f"{c.n_bias + c.n_window} samples (the filter keeps running)"
            )
        self.get_logger().info(response.message)
        return response

    # ---- diagnostics ---------------------------------------------------------------------------------
    def receive_interval(self) -> float:
        """Mean interval between the samples received in the last second (wall clock), 0 before two; the
        documented Δt source when header stamps are unset (zero) or do not advance."""
        rx = self._rx_times
        if len(rx) < 2:
            return 0.0
        n = min(len(rx), 200)
        return (rx[-1] - rx[-n]) / (n - 1)

    def input_rate(self) -> float:
        now = time.monotonic()
        while self._rx_times and now - self._rx_times[0] > 1.0:
            self._rx_times.popleft()
        return float(len(self._rx_times))

    def _status(self):
        npar: NodeParams = self.params.get(NodeParams)
        now = time.monotonic()
        self._save_bias()
        thesis_start = self.filter.config.record.nmni_startup == K.STARTUP_THESIS
        kv = {
            "algorithm": npar.algorithm,
            "nmni": npar.nmni,
            "use_mag": npar.use_mag,
            "input_rate_hz": self.input_rate(),
            "calibrating": self.filter.calibrating,
        }
        kv.update(jit_fallback.status())  # kernels: compiled / pure-python (compiling); same output either way
        stat = self.filter.stationary
        th = self.filter.threshold
        bias = self.filter.bias
        for i, ax in enumerate("xyz"):
            kv[f"{ax}_state"] = "stationary" if stat[i] else "moving"
            kv[f"{ax}_omega_th_rad_s"] = float(th[i])
            kv[f"{ax}_omega_bias_rad_s"] = float(bias[i])
        kv.update({k: int(v) for k, v in sorted(self.counts.items())})
        kv["bias_calibrated"] = self.filter.bias_calibrated
        kv["tilt_disagreement_deg"] = float(self.tilt.angle)
        kv["tilt_disagreement_max_deg"] = float(self.tilt.max_angle)
        kv["tilt_warnings"] = self.tilt.warnings
        kv["held_samples"] = self.filter.held_samples
        kv["calibration_restarts"] = self.filter.calibration_restarts
        kv["calibration_outliers"] = self.filter.calibration_outliers
        implausible, implausible_msg, pkv = self.plaus.status()
        kv.update(pkv)
        hi = self.filter.hard_iron if npar.use_mag else None
        tau = self.filter.heading_tau if npar.use_mag else None
        if tau is not None:
            kv["mag_heading_tau_s"] = float(tau)
        mref = self.filter.mag_reference if npar.use_mag else None
        if mref is not None:
            kv["mag_reference"] = mref
        if hi is not None:
            kv["mag_hard_iron_state"] = hi["state"]
            kv["mag_offset_norm"] = float(np.linalg.norm(hi["offset"]))
            kv["mag_disturbances"] = hi["disturbances"]
            kv["mag_samples_compensated"] = hi["compensated"]
            kv["mag_samples_rejected"] = hi["rejected"]
        ref = self._last_rx if self._last_rx is not None else self._start_wall
        if now - ref > npar.stale_timeout:
            level, msg = (
                ERROR,
                ("no input on imu/data_raw" if self._last_rx is None else f"input stale for {now - ref:.1f} s"),
            )
        elif implausible:
            level, msg = WARN, implausible_msg
        elif self.tilt.warning:
            level, msg = WARN, self.tilt.message()
        elif now - self._last_fallback_wall < 2.0:
            level, msg = (
                WARN,
                (f"header stamps unset or not advancing: Δt from receive times ({self.receive_interval():.4g} s)"),
            )
        elif thesis_start and self.filter.calibrating and self.filter.calibration_restarts > 0:
            level, msg = (
                WARN,
                (
                    f"thesis start-up: motion during the assumed rest, calibration restarted "
                    f"{self.filter.calibration_restarts} times; the output holds until still"
                ),
            )
        elif now - self._last_skip_wall < 2.0:
            why = ", ".join(f"{k[8:]} {v}" for k, v in sorted(self.counts.items()) if k.startswith("skipped_") and v)
            level, msg = WARN, f"skipping bad samples ({self.counts['skipped']} so far: {why})"
        elif hi is not None and hi["state"] == "rejecting":
            level, msg = (
                WARN,
                (f"magnetic disturbance: heading on the gyro for {hi['rejecting_s']:.1f} s (magnetometer rejected)"),
            )
        elif self._bias_state_msg:
            level, msg = WARN, self._bias_state_msg
        elif thesis_start and self.filter.calibrating:
            level, msg = OK, "thesis start-up: calibrating the gyro bias (keep still)"
        elif self.filter.config.nmni and not self.filter.bias_calibrated:
            level, msg = (
                OK,
                (
                    "ok (gyro bias not calibrated yet: "
                    + ("the stored bias is used" if self._bias_saved is not None else "from 0")
                    + " until the first rest)"
                ),
            )
        elif self.filter.calibration_outliers > 0 and self.filter.config.nmni:
            level, msg = (
                OK,
                (f"ok (gyro bias calibration screened out {self.filter.calibration_outliers} outlier samples)"),
            )
        elif hi is not None and hi["state"] == "compensating":
            level, msg = (
                OK,
                (
                    f"ok (magnetometer offset of {np.linalg.norm(hi['offset']):.3g} compensated: a "
                    "magnet moves with the sensor)"
                ),
            )
        else:
            level, msg = OK, "ok"
        if self.params.notes:  # imu_tools parameters accepted but not reproduced exactly (e.g. zeta > 0)
            kv["imu_tools_not_reproduced"] = "; ".join(sorted(self.params.notes))
            if level == OK:
                level, msg = WARN, "imu_tools parameter(s) not reproduced: " + ", ".join(sorted(self.params.notes))
        return [("", level, msg, kv)]


def main(args=None) -> int:
    """Console script ``nmni-fusion``: spin until Ctrl-C/SIGTERM; a bad start-up parameter is one line, exit 2."""
    from imu_driver.common.node_main import run_node

    return run_node(FusionNode, args, prog="nmni-fusion")


if __name__ == "__main__":
    main()


class ImuFilterMadgwickNode(FusionNode):
    """Drop-in for imu_filter_madgwick's node: our FusionNode with imu_tools' defaults (plain Madgwick, 9D,
    TF odom -> frame_id) and exactly its parameter set under its names (gain, zeta, fixed_frame, ...); the
    suite's other parameters as nmni.<name> (nmni_fusion.imu_tools_compat)."""

    DEFAULTS = MADGWICK_DEFAULTS
    ALIASES = MADGWICK_ALIASES
    ROS_NAME = staticmethod(dropin_ros_name)

    def __init__(self, node_name: str = "imu_filter_madgwick", **kwargs):
        super().__init__(node_name, **kwargs)


class ImuComplementaryFilterNode(FusionNode):
    """Drop-in for imu_complementary_filter's node: our FusionNode with imu_tools' defaults (per-axis
    complementary filter, 6D, no TF) and exactly its parameter set under its names (gain_acc, fixed_frame,
    do_bias_estimation, ...); the suite's other parameters as nmni.<name> (nmni_fusion.imu_tools_compat)."""

    DEFAULTS = COMPLEMENTARY_DEFAULTS
    ALIASES = COMPLEMENTARY_DROPIN_ALIASES
    ROS_NAME = staticmethod(complementary_ros_name)

    def __init__(self, node_name: str = "complementary_filter_gain_node", **kwargs):
        super().__init__(node_name, **kwargs)


def main_imu_filter_madgwick(args=None) -> int:
    """Console script ``imu-filter-madgwick``."""
    from imu_driver.common.node_main import run_node

    return run_node(ImuFilterMadgwickNode, args, prog="imu-filter-madgwick")


def main_imu_complementary_filter(args=None) -> int:
    """Console script ``imu-complementary-filter``."""
    from imu_driver.common.node_main import run_node

    return run_node(ImuComplementaryFilterNode, args, prog="imu-complementary-filter")
