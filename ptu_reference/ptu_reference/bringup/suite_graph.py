"""The suite's node graph: one registry shared by the bringup, the launch files' sync test and the docs.

Pure python (no ROS import).  Each :class:`NodeEntry` names the node class ("module:Class", instantiated by
``suite-bringup`` in one process), the console script of the same node (``ros2 launch`` / ``ros2 run``), its
node name, namespace, remappings, per-instance parameter defaults, the shipped parameter file and whether it
is optional (added only when its package is importable).
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "NodeEntry",
    "SUITE_NODES",
    "FUSION_INSTANCES",
    "record_topics",
    "BENCH_REMAPS",
    "EXTRA_RECORD_TOPICS",
    "param_file_path",
    "instance_defaults",
    "launch_plan",
]

#: recorded besides every node's outputs (absolute: diagnostics and TF are global topics)
EXTRA_RECORD_TOPICS = ("/diagnostics", "/tf", "/tf_static")

# namespaced sensors read the bench topics at the root
BENCH_REMAPS = {"ptu/truth": "/ptu/truth", "bench/temperature": "/bench/temperature"}


@dataclass(frozen=True)
class NodeEntry:
    name: str
    cls: str  # "module:Class"
    package: str
    executable: str  # console script in <package>/setup.py ENTRY_POINTS
    namespace: str = ""
    remaps: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    param_file: str | None = None  # "<package>/config/<file>.yaml" shipped parameter file (spec-generated)
    optional: bool = False
    outputs: tuple = ()  # topics (relative to the root) worth recording / showing
    lifecycle: bool = False  # a managed (lifecycle) node: taken to active by the bringup / launch

    @property
    def full_name(self) -> str:
        ns = self.namespace.strip("/")
        return f"/{ns}/{self.name}" if ns else f"/{self.name}"


#: The bench's four filters are the thesis' comparison (Madgwick and Mahony, each with and without NMNI), so they
#: run the thesis' filter settings (``nmni_fusion.params.THESIS_FILTER``, spelled out here: the graph must not
#: import an optional package), not the node's recommended defaults.
_THESIS_FILTER = dict(variant="thesis", beta=0.40)
FUSION_INSTANCES = {
    "madgwick": dict(algorithm="madgwick", nmni=False, **_THESIS_FILTER),
    "nmni_madgwick": dict(algorithm="madgwick", nmni=True, **_THESIS_FILTER),
    "mahony": dict(algorithm="mahony", nmni=False, **_THESIS_FILTER),
    "nmni_mahony": dict(algorithm="mahony", nmni=True, **_THESIS_FILTER),
}

SUITE_NODES: list[NodeEntry] = (
    [
        NodeEntry(
            "ptu_bench",
            "ptu_reference.bench.node:BenchNode",
            "ptu_reference",
            "ptu-sim-bench",
            param_file="ptu_reference/config/ptu_bench.yaml",
            outputs=("ptu/orientation", "ptu/rpy", "bench/temperature"),
            lifecycle=True,
        ),
        NodeEntry(
            "lsm9ds1_sim",
            "imu_driver.sim.node:Lsm9ds1SimNode",
            "imu_driver",
            "imu-lsm9ds1-sim",
            param_file="imu_driver/config/lsm9ds1_sim.yaml",
            outputs=("imu/data_raw", "imu/mag", "imu/temperature"),
        ),
        NodeEntry(
            "lis2dw12_sim",
            "imu_driver.sim.node:Lis2dw12SimNode",
            "imu_driver",
            "imu-lis2dw12-sim",
            namespace="channel_a",
            remaps=BENCH_REMAPS,
            params=dict(frame_id="channel_a_link", seed=11),
            param_file="imu_driver/config/lis2dw12_sim.yaml",
            outputs=("channel_a/imu/data_raw", "channel_a/imu/temperature"),
        ),
        NodeEntry(
            "lis2dw12_sim",
            "imu_driver.sim.node:Lis2dw12SimNode",
            "imu_driver",
            "imu-lis2dw12-sim",
            namespace="channel_b",
            remaps=BENCH_REMAPS,
            params=dict(frame_id="channel_b_link", seed=12),
            param_file="imu_driver/config/lis2dw12_sim.yaml",
            outputs=("channel_b/imu/data_raw", "channel_b/imu/temperature"),
        ),
    ]
    + [
        NodeEntry(
            inst,
            "nmni_fusion.node:FusionNode",
            "nmni_fusion",
            "nmni-fusion",
            remaps={"imu/data": f"{inst}/imu/data", "imu/rpy": f"{inst}/imu/rpy"},
            params=dict(p),
            optional=True,
            param_file="nmni_fusion/config/nmni_fusion.yaml",
            outputs=(f"{inst}/imu/data", f"{inst}/imu/rpy"),
        )
        for inst, p in FUSION_INSTANCES.items()
    ]
    + [
        NodeEntry(
            "inclinometer",
            "oacp_inclinometer.node:InclinometerNode",
            "oacp_inclinometer",
            "oacp-inclinometer",
            namespace=ch,
            optional=True,
            param_file="oacp_inclinometer/config/inclinometer.yaml",
            outputs=(f"{ch}/inclination",),
        )
        for ch in ("channel_a", "channel_b")
    ]
    + [
        NodeEntry(
            "monitor",
            "redundancy_monitor.node:MonitorNode",
            "redundancy_monitor",
            "redundancy-monitor",
            optional=True,
            param_file="redundancy_monitor/config/redundancy_monitor.yaml",
            outputs=("inclination/voted", "monitor/rest_request", "monitor/counters"),
        ),
        NodeEntry(
            "recorder",
            "imu_driver.bags.recorder:RecorderNode",
            "imu_driver",
            "imu-record",
            param_file="imu_driver/config/recorder.yaml",
        ),
    ]
)


def record_topics(entries) -> list[str]:
    """The topics the recorder records for a set of running entries (+ /diagnostics, /tf, /tf_static)."""
    out = []
    for e in entries:
        for t in e.outputs:
            if t not in out:
                out.append(t)
    return out + [t for t in EXTRA_RECORD_TOPICS if t not in out]


_ROOT = Path(__file__).resolve().parents[3]


def param_file_path(entry: NodeEntry) -> Path | None:
    """The entry's shipped parameter file: the source tree (pip -e) or ``share/<package>/`` (colcon install)."""
    if not entry.param_file:
        return None
    src = _ROOT / entry.param_file
    if src.is_file():
        return src
    try:
        from ament_index_python.packages import get_package_share_directory

        pkg, rel = entry.param_file.split("/", 1)
        return Path(get_package_share_directory(pkg)) / rel
    except Exception:  # noqa: BLE001 - no ament index: fall back to the source path (reported when loaded)
        return src


def instance_defaults(entry: NodeEntry, running=None, *, autostart: bool = False) -> dict:
    """Per-instance defaults of a node (after its package file, before the user's config files).
    ``autostart``: a managed node configures and activates itself (the launch files: one process per node,
    no in-process bringup to trigger the transitions)."""
    vals = {"use_sim_time": True}
    if autostart and entry.lifecycle:
        vals["autostart"] = True
    vals.update(entry.params)
    if entry.name == "recorder":
        vals["topics"] = ",".join(record_topics(SUITE_NODES if running is None else running))
    return vals


def _resolved_paths(entry, param_files) -> dict:
    """File parameters (``calibration_file``) that the files give relative to the config folder, made absolute
    (:func:`ptu_reference.bringup.paths.resolve_config_paths`, as ``suite-bringup`` does)."""
    from imu_driver.common.rcl_params import load_param_file, resolve

    from ptu_reference.bringup.paths import resolve_config_paths

    vals = resolve(entry.full_name, [load_param_file(f) for f in param_files])
    fixed = resolve_config_paths(vals)
    return {k: v for k, v in fixed.items() if v != vals.get(k)}


def launch_plan(config_files, overrides: dict | None = None, tmpdir: str | None = None) -> list[dict]:
    """What ``ros2 launch ptu_reference suite.launch.py`` starts, one dict per node of :data:`SUITE_NODES`.

    ``parameters`` lists parameter files in the order rcl merges them, the same sources as ``suite-bringup``
    (see :func:`ptu_reference.bringup.run.overrides_for`): the package file, the instance defaults (written to a
    file keyed by the node's full name), the config files, then ``overrides`` ({full name: {param: value}},
    the launch arguments).  Managed (lifecycle) nodes get ``autostart: true``: each configures and activates
    itself (a failed configure leaves it in unconfigured, reported on /diagnostics; ``suite lifecycle`` retries).
    """
    from imu_driver.common.rcl_params import dump_param_file

    tmp = Path(tmpdir or tempfile.mkdtemp(prefix="suite_launch_"))
    out = []
    for i, e in enumerate(SUITE_NODES):
        params = []
        pf = param_file_path(e)
        if pf is not None:
            params.append(str(pf))
        params.append(
            str(
                dump_param_file(
                    tmp / f"{i:02d}_{e.name}_defaults.yaml", e.full_name, instance_defaults(e, autostart=True)
                )
            )
        )
        params += [str(c) for c in config_files]
        paths = _resolved_paths(e, params)  # relative calibration files, resolved as the bringup does
        if paths:
            params.append(str(dump_param_file(tmp / f"{i:02d}_{e.name}_paths.yaml", e.full_name, paths)))
        extra = (overrides or {}).get(e.full_name)
        if extra:
            params.append(str(dump_param_file(tmp / f"{i:02d}_{e.name}_args.yaml", e.full_name, extra)))
        out.append(
            dict(
                package=e.package,
                executable=e.executable,
                name=e.name,
                namespace=e.namespace or "",
                remappings=list(e.remaps.items()),
                parameters=params,
            )
        )
    return out


# ---- route one inclinometer channel through CANopen (device -> bus -> reader) ------------------
CANOPEN_CHANNELS = ("channel_a", "channel_b")


def with_canopen_route(
    entries, channel: str, *, interface: str = "virtual", bus_channel: str = "suite_canopen", node_id: int = 10
) -> list:
    """``entries`` with ``channel``'s inclinometer output sent across CANopen before anyone reads it.

    The channel's ``InclinometerNode`` publishes ``<channel>/inclination_local`` (remapped); the suite's CiA 410
    device (``CanopenDeviceNode``) sends it as TPDO1 (one per sample) on ``bus_channel``; the reader
    (``CanopenInclinometerNode``) publishes what crossed the bus on ``<channel>/inclination``, which the
    redundancy monitor compares with the other channel.  The sample time crosses the bus too (0x1013 mapped
    into TPDO1, ``device_time_stamp``): the monitor pairs the two channels by stamp, and a receive-time stamp
    would lag the sample by the transport latency plus the /clock step of sim time (40-80 ms on the bench), and
    the channels of a moving arm would disagree.
    ``channel`` "" returns ``entries`` unchanged.
    """
    if not channel:
        return list(entries)
    if channel not in CANOPEN_CHANNELS:
        raise ValueError(
            f"canopen_channel {channel!r} is not allowed; allowed values: "
            + ", ".join(repr(c) for c in CANOPEN_CHANNELS)
        )
    bus = dict(interface=interface, channel=bus_channel, node_id=node_id)
    out = []
    for e in entries:
        if e.name == "inclinometer" and e.namespace == channel:
            e = NodeEntry(
                e.name,
                e.cls,
                e.package,
                e.executable,
                namespace=e.namespace,
                remaps=dict(e.remaps, inclination="inclination_local"),
                params=dict(e.params),
                param_file=e.param_file,
                optional=e.optional,
                outputs=(f"{channel}/inclination_local",),
            )
            out.append(e)
            out.append(
                NodeEntry(
                    "canopen_device",
                    "oacp_inclinometer.canopen_device_node:CanopenDeviceNode",
                    "oacp_inclinometer",
                    "oacp-canopen-device",
                    namespace=channel,
                    remaps={"inclination": "inclination_local"},
                    params=dict(bus),
                    param_file="oacp_inclinometer/config/canopen_device.yaml",
                )
            )
            out.append(
                NodeEntry(
                    "canopen_inclinometer",
                    "imu_driver.canbus.reader_node:CanopenInclinometerNode",
                    "imu_driver",
                    "canopen-inclinometer",
                    namespace=channel,
                    params=dict(
                        bus,
                        frame_id=f"{channel}_link",
                        event_timer_ms=0,
                        transmission_type=254,
                        heartbeat_ms=100,
                        device_time_stamp=True,
                    ),
                    param_file="imu_driver/config/canopen_inclinometer.yaml",
                    outputs=(f"{channel}/inclination",),
                    lifecycle=True,
                )
            )
            continue
        out.append(e)
    return out


# ---- the sensors as real driver code against emulated chips (``sensors: emulated``) ---------------
# the same graph with the simulated sensor nodes replaced by the hardware driver nodes (imu_driver.hw.node) with
# ``bus: emulated``: the driver code that runs on the robot reads register-level emulated chips that play the
# bench truth (same error model and seeds), so everything downstream is unchanged.
SENSOR_MODES = ("sim", "emulated")
DRIVER_SENSOR_NODES = {
    "/lsm9ds1_sim": NodeEntry(
        "lsm9ds1",
        "imu_driver.hw.node:Lsm9ds1Node",
        "imu_driver",
        "imu-lsm9ds1",
        params=dict(bus="emulated"),
        outputs=("imu/data_raw", "imu/mag", "imu/temperature"),
        lifecycle=True,
    ),
    "/channel_a/lis2dw12_sim": NodeEntry(
        "lis2dw12",
        "imu_driver.hw.node:Lis2dw12Node",
        "imu_driver",
        "imu-lis2dw12",
        namespace="channel_a",
        remaps=BENCH_REMAPS,
        params=dict(bus="emulated", frame_id="channel_a_link", seed=11),
        outputs=("channel_a/imu/data_raw", "channel_a/imu/temperature"),
        lifecycle=True,
    ),
    "/channel_b/lis2dw12_sim": NodeEntry(
        "lis2dw12",
        "imu_driver.hw.node:Lis2dw12Node",
        "imu_driver",
        "imu-lis2dw12",
        namespace="channel_b",
        remaps=BENCH_REMAPS,
        params=dict(bus="emulated", frame_id="channel_b_link", seed=12),
        outputs=("channel_b/imu/data_raw", "channel_b/imu/temperature"),
        lifecycle=True,
    ),
}


def with_sensors(entries, sensors: str | None = "sim") -> list:
    """``entries`` with the simulated sensor nodes swapped for the emulated-chip driver nodes when
    ``sensors == 'emulated'`` (ValueError naming the allowed values otherwise)."""
    sensors = sensors or "sim"
    if sensors not in SENSOR_MODES:
        raise ValueError(
            f"parameter 'sensors': {sensors!r} is not allowed; allowed values: "
            + ", ".join(repr(s) for s in SENSOR_MODES)
        )
    if sensors == "sim":
        return list(entries)
    return [DRIVER_SENSOR_NODES.get(e.full_name, e) for e in entries]
