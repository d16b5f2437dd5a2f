"""Node-side helpers shared by every node of the suite (needs rclpy).

* :func:`declare_spec` declares a :class:`~imu_driver.common.params.ParamSpec` as ROS parameters with
  descriptors (description + unit, ranges, read-only), validates start-up values and reports unknown
  parameter overrides.
* :class:`SpecParameters` keeps the live, validated spec instance and applies run-time changes:
  validation in the pre-set callback (a rejected value names the parameter and the allowed range),
  application in the post-set callback.
* :class:`DiagnosticsPublisher` publishes ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics`` at a
  fixed period and immediately on a change of level; at each period it also looks for another node with the
  same fully qualified name in the graph (:class:`DuplicateNameCheck`: log + WARN ``"<fqn>: node name"``).
* :func:`sensor_qos_kwargs` gives sensor-data QoS that users can override through ``qos_overrides``.
* :func:`publisher_qos` gives a subscriber QoS that matches a topic's publishers as ``ros2 topic echo`` does
  (transient local for latched topics such as ``/tf_static``).
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any, Callable, Iterable, Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.qos_overriding_options import QoSOverridingOptions

from imu_driver.common.params import Alias, ParamError, ParamInfo, ParamSpec

__all__ = [
    "declare_spec",
    "SpecParameters",
    "DiagnosticsPublisher",
    "DuplicateNameCheck",
    "sensor_qos_kwargs",
    "OK",
    "WARN",
    "ERROR",
    "STALE",
    "level_name",
    "status_name",
    "hardware_id",
    "publish_static_mount",
    "publisher_qos",
    "is_latched",
]

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE
_LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}


def level_name(level: int) -> str:
    want = int.from_bytes(level, "little") if isinstance(level, bytes) else int(level)
    for k, v in _LEVEL_NAMES.items():
        if _level_int(k) == want:
            return v
    return "?"


_PTYPE = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
    tuple: ParameterType.PARAMETER_DOUBLE_ARRAY,
    list: ParameterType.PARAMETER_DOUBLE_ARRAY,
}


def descriptor_for(info: ParamInfo, dynamic_typing: bool = False) -> ParameterDescriptor:
    unit = f" [{info.unit}]" if info.unit else ""
    d = ParameterDescriptor(
        name=info.name, type=_PTYPE[info.type], description=f"{info.description}{unit}", read_only=info.read_only
    )
    d.dynamic_typing = dynamic_typing
    if info.choices is not None:
        d.additional_constraints = "one of: " + ", ".join(str(c) for c in info.choices)
    elif info.type is float and (info.min is not None or info.max is not None):
        d.floating_point_range = [
            FloatingPointRange(
                from_value=float(info.min if info.min is not None else -1e308),
                to_value=float(info.max if info.max is not None else 1e308),
                step=0.0,
            )
        ]
    elif info.type is int and (info.min is not None or info.max is not None):
        d.integer_range = [
            IntegerRange(
                from_value=int(info.min if info.min is not None else -(2**62)),
                to_value=int(info.max if info.max is not None else 2**62),
                step=1,
            )
        ]
    elif info.type in (tuple, list) and (info.min is not None or info.max is not None):
        d.additional_constraints = f"each element in {info.range_text()}"
    return d


def _ros_value(info: ParamInfo, v: Any) -> Any:
    if info.type in (tuple, list):
        return [float(x) for x in v]
    return v


def _same(a: Any, b: Any) -> bool:
    """Same parameter value and type (an integer 1 and a double 1.0 are not: the alias is re-set as a double)."""
    if isinstance(a, (list, tuple)) or hasattr(a, "tolist"):
        a = list(a.tolist() if hasattr(a, "tolist") else a)
        return isinstance(b, (list, tuple)) and a == list(b)
    return type(a) is type(b) and a == b


def unknown_overrides(node: Node, known: Iterable[str]) -> list[str]:
    """Parameter overrides given to the node (YAML, ``-p``) that no spec declares."""
    known = set(known) | {"use_sim_time", "qos_overrides"}
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    # only qos_overrides has sub-names (qos_overrides./topic.subscription.depth); any other dotted name must be
    # declared as it is (the drop-ins' nmni.<name>), so nmni.beta is unknown on a node that declares nmni
    return sorted(k for k in overrides if k not in known and k.split(".")[0] != "qos_overrides")


def declare_spec(
    node: Node,
    spec: type[ParamSpec],
    *,
    prefix: str = "",
    defaults: Mapping[str, Any] | None = None,
    ros_name: Callable[[str], str] | None = None,
) -> ParamSpec:
    """Declare every field of ``spec`` as a ROS parameter and return the validated values.

    Raises ``ValueError`` (naming the parameter and allowed values) when a start-up value is invalid.
    ``defaults`` overrides spec defaults (e.g. per-instance presets) before user overrides apply.
    ``ros_name(name)`` (default: ``prefix + name``) is the ROS name of field ``name``.
    """
    values = {}
    for info in spec.infos():
        default = (defaults or {}).get(info.name, info.default)
        name = ros_name(info.name) if ros_name is not None else prefix + info.name
        if node.has_parameter(name):
            p = node.get_parameter(name)
        else:
            p = node.declare_parameter(name, _ros_value(info, default), descriptor_for(info))
        v = p.value
        if info.type in (tuple, list) and v is not None:
            v = tuple(v)
        values[info.name] = v
    try:
        return spec.from_dict(values)
    except ParamError as e:
        raise ValueError(f"{node.get_name()}: {e}") from None


class SpecParameters:
    """Live parameter values of a node, validated against one or more specs.

    ``on_change(new_values: dict)`` runs in the post-set callback with the full validated values of
    every spec after an accepted change.  ``ros_name(name)`` maps a field to the ROS parameter name it is
    declared under (default: the same name; the imu_tools drop-in prefixes the suite's extras).

    An :class:`~imu_driver.common.params.Alias` with an ``inverse`` and its parameter(s) are one value under two
    names: after any accepted change (of either), every ROS parameter whose value differs from the validated
    values is set to it (one ``set_parameters`` call from the post-set callback), so both names always read the
    same.
    """

    def __init__(
        self,
        node: Node,
        specs: Iterable[type[ParamSpec]],
        *,
        on_change: Callable[[dict[str, ParamSpec]], None] | None = None,
        defaults: Mapping[str, Any] | None = None,
        aliases: Iterable[Alias] = (),
        ros_name: Callable[[str], str] | None = None,
    ):
        self.node = node
        self.specs = list(specs)
        self.values: dict[str, ParamSpec] = {}
        self.aliases = {a.name: a for a in aliases}
        self.notes: dict[str, str] = {}
        self._syncing = False
        defaults = dict(defaults or {})
        overrides = getattr(node, "_parameter_overrides", {}) or {}
        ours = {n for s in self.specs for n in s.names()}
        self.to_ros = {n: (ros_name(n) if ros_name is not None else n) for n in ours}
        self.from_ros = {r: n for n, r in self.to_ros.items()}
        for name, alias in self.aliases.items():  # another package's names given at start-up -> ours
            if name in overrides:
                value = overrides[name].value
                try:
                    mapped = alias.convert(value)
                except (ValueError, TypeError) as e:
                    raise ValueError(f"{node.get_name()}: parameter '{name}': {e}") from None
                for k, v in mapped.items():
                    if self.to_ros.get(k, k) in overrides:
                        node.get_logger().warning(
                            f"'{name}' ({alias.description}) ignored: '{self.to_ros.get(k, k)}' is given too"
                        )
                    else:
                        defaults[k] = v
                note = alias.note(value) if alias.note else None
                if note:
                    self.notes[name] = note
                    node.get_logger().warning(f"parameter '{name}': {note}")
        for s in self.specs:
            self.values[s.__name__] = declare_spec(node, s, defaults=defaults, ros_name=self.to_ros.get)
        flat = self.flat()
        for name, alias in self.aliases.items():
            if name not in ours and not node.has_parameter(name):
                if alias.inverse is not None:  # the same value as the parameter it names
                    value = alias.inverse(flat)
                else:
                    value = overrides[name].value if name in overrides else alias.default
                d = ParameterDescriptor(name=name, description=alias.description, dynamic_typing=True)
                node.declare_parameter(name, value, d)
        self.unknown = unknown_overrides(node, list(self.from_ros) + list(self.aliases))
        for k in self.unknown:
            node.get_logger().warning(f"unknown parameter '{k}' ignored; known: " + ", ".join(sorted(self.from_ros)))
        self.rejected_sets = 0
        self._on_change = on_change
        self._pending: dict[str, ParamSpec] | None = None
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def get(self, spec: type[ParamSpec]):
        return self.values[spec.__name__]

    def flat(self) -> dict[str, Any]:
        """Our name -> value of every parameter of every spec."""
        out: dict[str, Any] = {}
        for v in self.values.values():
            out.update(v.to_dict())
        return out

    def _sync(self) -> None:
        """Set every ROS parameter (ours and the aliases with an inverse) that differs from the validated values."""
        if self._syncing:
            return
        flat = self.flat()
        todo = []
        for s in self.specs:
            for info in s.infos():
                rn = self.to_ros[info.name]
                if not self.node.has_parameter(rn):
                    continue
                want = _ros_value(info, flat[info.name])
                if not _same(self.node.get_parameter(rn).value, want):
                    todo.append(Parameter(rn, value=want))
        for name, alias in self.aliases.items():
            if alias.inverse is None or name in self.to_ros or not self.node.has_parameter(name):
                continue
            want = alias.inverse(flat)
            if not _same(self.node.get_parameter(name).value, want):
                todo.append(Parameter(name, value=want))
        if todo:
            self._syncing = True
            try:
                self.node.set_parameters(todo)
            finally:
                self._syncing = False

    def _owner(self, name: str):
        """The spec of our parameter ``name`` (our name, not the ROS name)."""
        for s in self.specs:
            if name in s.names():
                return s
        return None

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        new = dict(self.values)
        expanded = []
        for p in params:  # an alias sets our parameter(s)
            alias = self.aliases.get(p.name)
            if alias is None or p.name in self.from_ros:
                expanded.append(SimpleNamespace(name=self.from_ros.get(p.name, p.name), value=p.value, ros=p.name))
                continue
            try:
                mapped = alias.convert(p.value)
            except (ValueError, TypeError) as e:
                self.rejected_sets += 1
                return SetParametersResult(successful=False, reason=f"parameter '{p.name}': {e}")
            expanded += [SimpleNamespace(name=k, value=v, ros=self.to_ros.get(k, k)) for k, v in mapped.items()]
            note = alias.note(p.value) if alias.note else None
            if note:
                self.notes[p.name] = note
            else:
                self.notes.pop(p.name, None)
        for p in expanded:
            if p.ros in ("use_sim_time",) or p.ros.startswith("qos_overrides"):
                continue
            owner = self._owner(p.name) if p.name in self.to_ros else None
            if owner is None:
                self.rejected_sets += 1
                return SetParametersResult(successful=False, reason=f"unknown parameter '{p.ros}'")
            info = owner.info(p.name)
            if info.read_only:
                self.rejected_sets += 1
                return SetParametersResult(successful=False, reason=f"parameter '{p.ros}' is read-only")
            v = p.value
            if info.type in (tuple, list) and v is not None:
                v = tuple(v)
            try:
                new[owner.__name__] = new[owner.__name__].replace(**{p.name: v})
            except ParamError as e:
                self.rejected_sets += 1
                return SetParametersResult(successful=False, reason=str(e))
        self._pending = new
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        if self._pending is None:
            return
        self.values = self._pending
        self._pending = None
        if self._on_change is not None and not self._syncing:
            self._on_change(self.values)
        self._sync()


class DiagnosticsPublisher:
    """Publishes one or more ``DiagnosticStatus`` on ``/diagnostics`` every ``period`` s and on a level change.

    ``status_fn()`` returns a list of ``(task, level, message, {key: value})``; ``task`` "" means the node's
    main task (``task=``).  Names follow diagnostic_updater with its ``use_fqn`` option
    (ros/diagnostics, ``diagnostic_updater/_diagnostic_updater.py``): ``"<fully qualified node>: <task>"``,
    e.g. ``/channel_a/inclinometer: inclination``, so two nodes of the same name in different namespaces are
    told apart.  ``hardware_id`` names the device or channel (:func:`hardware_id`); default: the node's
    fully qualified name.
    """

    def __init__(
        self,
        node: Node,
        status_fn: Callable[[], list[tuple[str, int, str, Mapping[str, Any]]]],
        *,
        hardware_id: str = "",
        period: float = 1.0,
        topic: str = "/diagnostics",
        task: str = "status",
    ):
        self.node = node
        self.status_fn = status_fn
        self.fqn = node.get_fully_qualified_name()
        self.task = task
        self.hardware_id = hardware_id or self.fqn
        self.rates: list = []  # FrequencyStatus checks (imu_driver.common.rate), one status "<fqn>: <name>" each
        self.pub = node.create_publisher(DiagnosticArray, topic, 10)
        self._last_levels: tuple | None = None
        # a wall-clock (steady) heartbeat: with use_sim_time and no /clock a node-clock timer never fires, and
        # the node would go silent exactly when something is wrong
        self.timer = node.create_timer(period, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.last: DiagnosticArray | None = None
        self.names = DuplicateNameCheck(node)

    def publish(self) -> DiagnosticArray:
        arr = DiagnosticArray()
        arr.header.stamp = self.node.get_clock().now().to_msg()
        levels = []
        self.names.update()
        for suffix, level, message, kv in self.status_fn() + _clock_status(self.node) + self.names.status:
            st = DiagnosticStatus()
            st.level = bytes([_level_int(level)])
            st.name = status_name(self.node, suffix or self.task)
            st.message = message
            st.hardware_id = self.hardware_id
            st.values = [KeyValue(key=str(k), value=_fmt(v)) for k, v in kv.items()]
            arr.status.append(st)
            levels.append(_level_int(level))
        self._last_levels = tuple(levels)
        if self.rates:
            t = self.node.get_clock().now().nanoseconds * 1e-9
            for r in self.rates:
                level, message, kv = r.run(t)
                st = DiagnosticStatus(
                    level=bytes([level]),
                    name=status_name(self.node, r.name),
                    message=message,
                    hardware_id=self.hardware_id,
                )
                st.values = [KeyValue(key=str(k), value=_fmt(v)) for k, v in kv.items()]
                arr.status.append(st)
        self.pub.publish(arr)
        self.last = arr
        return arr

    def add_rate(
        self,
        name: str,
        count_fn,
        *,
        min_hz: float,
        max_hz: float | None = None,
        tolerance: float = 0.1,
        window: int = 5,
        quiet_until_first: bool = True,
    ):
        """Add a FrequencyStatus check on a message counter (status ``"<fqn>: <name>"``); returns it."""
        from imu_driver.common.rate import FrequencyStatus

        r = FrequencyStatus(
            name,
            count_fn,
            min_hz=min_hz,
            max_hz=max_hz,
            tolerance=tolerance,
            window=window,
            quiet_until_first=quiet_until_first,
        )
        self.rates.append(r)
        return r

    def check_level_change(self) -> None:
        """Call after state updates; publishes at once when any level differs from the last publish."""
        levels = tuple(_level_int(s[1]) for s in self.status_fn() + _clock_status(self.node) + self.names.status)
        if levels != self._last_levels:
            self.publish()


class DuplicateNameCheck:
    """Another node with this node's fully qualified name in the ROS graph (two launches of one node, a
    forgotten ``__node:=``): their topics, services, parameters and /diagnostics statuses collide.

    :meth:`update` (called at each diagnostics period, a bounded local graph query) counts the graph's nodes
    with this name and namespace.  While there is more than one, :attr:`status` is WARN ``"<fqn>: node name"``
    naming the duplicate (logged once per episode); once a duplicate has been seen the status stays
    published (OK when it is gone), so consumers that keep the last level per status name see it clear."""

    TASK = "node name"

    def __init__(self, node: Node):
        self.node = node
        self.count = 1
        self.seen = False
        self.status: list = []

    def update(self) -> list:
        try:
            graph = self.node.get_node_names_and_namespaces()
        except Exception:  # noqa: BLE001 - context shutting down: nothing to report
            return self.status
        name, ns = self.node.get_name(), self.node.get_namespace()
        n = sum(1 for a, b in graph if a == name and b == ns)
        fqn = self.node.get_fully_qualified_name()
        if n > 1:
            if self.count <= 1:
                self.node.get_logger().warning(
                    f"duplicate node name {fqn}: {n} nodes in the graph have it (topics, services and "
                    "diagnostics collide); give each a unique name (--ros-args -r __node:=NAME) or namespace"
                )
            self.seen = True
            self.status = [
                (
                    self.TASK,
                    WARN,
                    f"duplicate node name {fqn}: {n} nodes in the graph have it",
                    {"nodes_with_this_name": n},
                )
            ]
        elif self.seen:
            self.status = [(self.TASK, OK, "node name unique in the graph", {"nodes_with_this_name": n})]
        self.count = n
        return self.status


def _clock_status(node: Node) -> list:
    """The ``clock`` status of a node on sim time: WARN while no /clock has arrived (its ROS clock reads zero),
    then OK.  Published on every report while ``use_sim_time`` is true, never dropped: a status that vanished
    after its WARN would stay WARN in every consumer that keeps the last level per status name (the
    suite-bringup status line showed ``diag WARN <node> +N`` for the whole run, N = the nodes whose first
    heartbeat came before the first /clock, a start-up race that depends on how fast the nodes are created)."""
    try:
        sim = bool(node.get_parameter("use_sim_time").value)
    except Exception:  # parameter not declared (never in rclpy >= Humble)
        return []
    if not sim:
        return []
    if node.get_clock().now().nanoseconds == 0:
        return [("clock", WARN, "use_sim_time is true but no /clock received: node time is stopped", {})]
    return [("clock", OK, "sim time from /clock", {})]


def publish_static_mount(node: Node, frame_id: str, mount):
    """Publish ``mount`` (:class:`~imu_driver.common.mount.MountParams`) once on ``/tf_static`` as
    ``mount_parent_frame_id -> frame_id`` (reliable, transient local, depth 1: tf2_ros' static broadcaster QoS).
    Returns the publisher (keep it alive), or None when the parent is '' or tf2_msgs is not installed."""
    if not mount.mount_parent_frame_id or not frame_id:
        return None
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError:
        node.get_logger().warning(
            "tf2_msgs is not installed (scripts/setup.sh builds it; needs cmake and a "
            "compiler): no static mounting transform on /tf_static"
        )
        return None
    from geometry_msgs.msg import TransformStamped
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from imu_driver.common.mount import mount_quaternion

    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = node.create_publisher(TFMessage, "/tf_static", qos)
    ts = TransformStamped()
    ts.header.stamp = node.get_clock().now().to_msg()
    ts.header.frame_id = mount.mount_parent_frame_id
    ts.child_frame_id = frame_id
    t = ts.transform.translation
    t.x, t.y, t.z = (float(v) for v in mount.mount_xyz)
    w, x, y, z = (float(v) for v in mount_quaternion(mount))
    r = ts.transform.rotation
    r.w, r.x, r.y, r.z = w, x, y, z
    pub.publish(TFMessage(transforms=[ts]))
    return pub


def status_name(node: Node, task: str) -> str:
    """diagnostic_updater-style status name ``"<fully qualified node>: <task>"``."""
    return f"{node.get_fully_qualified_name()}: {task}"


def hardware_id(node: Node, device: str) -> str:
    """One hardware_id per device or channel: ``"<device>@<fully qualified node>"`` (e.g.
    ``lis2dw12-sim@/channel_a/lis2dw12_sim``): the namespace (the channel) is part of it."""
    return f"{device}@{node.get_fully_qualified_name()}"


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def sensor_qos_kwargs(depth: int | None = None) -> dict:
    """``create_subscription`` kwargs: sensor-data QoS, overridable via ``qos_overrides.<topic>.subscription``."""
    # always a fresh profile: rclpy applies qos_overrides to the object in place, so handing out the
    # shared qos_profile_sensor_data would leak one node's override into every node of the process
    qos = QoSProfile(
        depth=qos_profile_sensor_data.depth if depth is None else depth,
        reliability=qos_profile_sensor_data.reliability,
        durability=qos_profile_sensor_data.durability,
        history=qos_profile_sensor_data.history,
    )
    return {"qos_profile": qos, "qos_overriding_options": QoSOverridingOptions.with_default_policies()}


def _level_int(level) -> int:
    """OK/WARN/ERROR/STALE are ``bytes`` in rclpy (DiagnosticStatus.OK == b'\\x00'); accept bytes or int."""
    if isinstance(level, (bytes, bytearray)):
        return int.from_bytes(level, "little")
    return int(level)


def publisher_qos(node: Node, topic: str, depth: int = 10) -> QoSProfile:
    """A subscription QoS that receives what ``topic``'s current publishers send, chosen as ros2cli does:
    reliable when every publisher is reliable (else best effort), transient local when every publisher is
    transient local (else volatile: a latched subscription matches no volatile publisher).  A latched topic
    (``/tf_static``, ``monitor/rest_request``) then delivers the publishers' last messages to a late subscriber.
    Without publishers: best effort, volatile (matches any publisher that appears later)."""
    infos = node.get_publishers_info_by_topic(topic)
    qos = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST)
    if not infos:
        qos.reliability = ReliabilityPolicy.BEST_EFFORT
        qos.durability = DurabilityPolicy.VOLATILE
        return qos
    rel = [i.qos_profile.reliability for i in infos]
    dur = [i.qos_profile.durability for i in infos]
    qos.reliability = (
        ReliabilityPolicy.RELIABLE
        if all(r == ReliabilityPolicy.RELIABLE for r in rel)
        else ReliabilityPolicy.BEST_EFFORT
    )
    qos.durability = (
        DurabilityPolicy.TRANSIENT_LOCAL
        if all(d == DurabilityPolicy.TRANSIENT_LOCAL for d in dur)
        else DurabilityPolicy.VOLATILE
    )
    return qos


def is_latched(qos: QoSProfile) -> bool:
    return qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
