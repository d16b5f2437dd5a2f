"""imu_tools drop-in: imu_filter_madgwick's and imu_complementary_filter's parameter names on our node (pure).

Source of every name and default: CCNYRoboticsLab/imu_tools, branch ``rolling`` (Jazzy),
``imu_filter_madgwick/src/imu_filter_ros.cpp``, ``imu_filter_madgwick/config/imu_filter.yaml``,
``imu_complementary_filter/src/complementary_filter_ros.cpp``,
``imu_complementary_filter/launch/complementary_filter.launch.py``.  Names that equal ours need no alias
(``use_mag``, ``publish_tf``, ``reverse_tf``, ``constant_dt``, ``orientation_stddev``, ``world_frame`` (lowercase
accepted), ``mag_bias_x/y/z``, ``yaw_offset``, ``declination``, ``remove_gravity_vector``, ``stateless``,
``publish_debug_topics``).
The others are :class:`~imu_driver.common.params.Alias` es of ours (set at start-up or at run time).  An alias and
its parameter are one value under two names: setting either changes both, and both always read the same
(``gain`` and ``beta``, ``fixed_frame`` and ``world_frame_id``, ``gain_acc`` and 1 − ``alpha``).

Each drop-in executable declares exactly its imu_tools node's parameter set (+ ROS' ``use_sim_time`` and
``qos_overrides``) under imu_tools' names: ``imu-filter-madgwick`` :data:`IMU_FILTER_MADGWICK_NAMES`,
``imu-complementary-filter`` :data:`IMU_COMPLEMENTARY_FILTER_NAMES`.  The suite's other parameters are there as
``nmni.<name>`` (:data:`EXTRAS_PREFIX`; ``nmni.algorithm``, ``nmni.nmni``, ``nmni.beta`` = ``gain``,
``nmni.alpha`` = 1 − ``gain_acc``, ...), named by :func:`dropin_namer`.  The full node ``nmni-fusion`` declares
ours unprefixed, plus every alias (:data:`ALL_ALIASES`).

| imu_tools | ours | notes |
|---|---|---|
| `gain` (Madgwick) | `beta` | same β of Madgwick's gradient step |
| `zeta` | - | gyro drift gain: 0 (imu_tools' default) is exact; > 0 is accepted with a warning (not implemented: use `nmni` / `variant: improved` for gyro bias) |
| `fixed_frame` | `world_frame_id` | TF parent frame |
| `gain_acc` (complementary) | `alpha` = 1 − `gain_acc` | per-sample weight of the accelerometer angle |
| `gain_mag`, `bias_alpha`, `do_bias_estimation`, `do_adaptive_gain` (complementary) | - | accepted with a warning when they ask for something the per-axis complementary filter does not do |
| `use_magnetic_field_msg` (imu_filter_madgwick in ROS 1) | - | ``nmni-fusion`` only: true accepted, false refused with a warning |

:data:`MADGWICK_DEFAULTS` / :data:`COMPLEMENTARY_DEFAULTS` are imu_tools' own defaults for ours (plain filter,
no NMNI, ``use_mag``/``publish_tf`` as imu_tools); the executables ``imu-filter-madgwick`` and
``imu-complementary-filter`` start our node with them.
"""

from __future__ import annotations

from typing import Callable, Iterable

from imu_driver.common.params import Alias

__all__ = [
    "MADGWICK_ALIASES",
    "COMPLEMENTARY_ALIASES",
    "COMPLEMENTARY_DROPIN_ALIASES",
    "ALL_ALIASES",
    "MADGWICK_DEFAULTS",
    "COMPLEMENTARY_DEFAULTS",
    "mapping_table",
    "IMU_FILTER_MADGWICK_NAMES",
    "IMU_COMPLEMENTARY_FILTER_NAMES",
    "EXTRAS_PREFIX",
    "dropin_namer",
    "dropin_ros_name",
    "complementary_ros_name",
]


def _float(v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"expected a number, got {v!r}")
    return float(v)


def _bool(v) -> bool:
    if not isinstance(v, bool):
        raise ValueError(f"expected a bool, got {v!r}")
    return v


def _zeta_note(v):
    return (
        None
        if _float(v) == 0.0
        else (
            f"zeta = {v} (Madgwick gyro drift compensation) is not implemented; "
            "the output is that of zeta = 0 (use nmni:=true or variant:=improved "
            "for gyro bias)"
        )
    )


def _fixed_frame_alias() -> Alias:
    return Alias(
        "fixed_frame",
        "odom",
        "imu_tools name: world_frame_id (TF parent)",
        lambda v: {"world_frame_id": str(v)},
        inverse=lambda p: str(p["world_frame_id"]),
    )


def _madgwick_aliases() -> list[Alias]:
    return [
        Alias(
            "gain",
            0.1,
            "imu_tools name: beta (Madgwick gain)",
            lambda v: {"beta": _float(v)},
            inverse=lambda p: float(p["beta"]),
        ),
        Alias(
            "zeta", 0.0, "imu_tools gyro drift gain (0 only; see the README)", lambda v: (_float(v), {})[1], _zeta_note
        ),
        _fixed_frame_alias(),
    ]


def _ros1_aliases() -> list[Alias]:
    """imu_filter_madgwick's ROS 1 option, not a parameter of its ROS 2 node: accepted by ``nmni-fusion`` only."""
    return [
        Alias(
            "use_magnetic_field_msg",
            True,
            "imu_tools (ROS 1): the magnetometer input is sensor_msgs/MagneticField (true only)",
            lambda v: (_bool(v), {})[1],
            lambda v: (
                None
                if v
                else "use_magnetic_field_msg = false (geometry_msgs/Vector3Stamped input) is "
                "not supported: imu/mag is sensor_msgs/MagneticField"
            ),
        ),
    ]


def _complementary_aliases() -> list[Alias]:
    def gain_acc(v):
        g = _float(v)
        if not 0.0 <= g <= 1.0:
            raise ValueError(f"gain_acc must be in [0, 1], got {g}")
        return {"alpha": 1.0 - g}

    def gain_acc_of(p) -> float:
        """1 − alpha as the shortest decimal whose 1 − gain_acc is alpha again (alpha 0.99 reads gain_acc 0.01,
        not 0.010000000000000009), so the name set and the name read agree digit for digit."""
        alpha = float(p["alpha"])
        g = 1.0 - alpha
        for digits in range(1, 18):
            short = float(f"{g:.{digits}g}")
            if 1.0 - short == alpha:
                return short
        return g

    return [
        Alias(
            "gain_acc",
            0.01,
            "imu_complementary_filter name: alpha = 1 - gain_acc",
            gain_acc,
            inverse=gain_acc_of,
        ),
        Alias(
            "gain_mag",
            0.01,
            "imu_complementary_filter magnetometer gain (no heading correction in the per-axis complementary filter)",
            lambda v: (_float(v), {})[1],
            lambda v: "gain_mag has no effect: the per-axis complementary filter has no magnetometer correction",
        ),
        Alias("bias_alpha", 0.01, "imu_complementary_filter bias gain (not used)", lambda v: (_float(v), {})[1]),
        Alias(
            "do_bias_estimation",
            True,
            "imu_complementary_filter rest bias estimation: use nmni",
            lambda v: (_bool(v), {})[1],
            lambda v: "do_bias_estimation: the rest-phase bias removal here is NMNI (nmni:=true)" if v else None,
        ),
        Alias(
            "do_adaptive_gain",
            True,
            "imu_complementary_filter adaptive gain (not implemented)",
            lambda v: (_bool(v), {})[1],
            lambda v: "do_adaptive_gain is not implemented: the gain is constant" if v else None,
        ),
    ]


#: the aliases the drop-in imu-filter-madgwick declares (gain, zeta, fixed_frame)
MADGWICK_ALIASES = _madgwick_aliases()
#: imu_complementary_filter's own names (gain_acc, gain_mag, bias_alpha, do_bias_estimation, do_adaptive_gain)
COMPLEMENTARY_ALIASES = _complementary_aliases()
#: the aliases the drop-in imu-complementary-filter declares: fixed_frame (as imu_filter_madgwick) + its own
COMPLEMENTARY_DROPIN_ALIASES = [_fixed_frame_alias()] + COMPLEMENTARY_ALIASES
#: every alias, each name once: the full node nmni-fusion accepts them all
ALL_ALIASES = MADGWICK_ALIASES + _ros1_aliases() + COMPLEMENTARY_ALIASES

#: imu_filter_madgwick's defaults (imu_filter_ros.cpp) in our names: the executable imu-filter-madgwick
MADGWICK_DEFAULTS = dict(
    algorithm="madgwick",
    nmni=False,
    use_mag=True,
    publish_tf=True,
    world_frame_id="odom",
    world_frame="enu",
    beta=0.1,
    # imu_tools' madgwickAHRSupdate(IMU): Madgwick (2010)'s closed forms
    acc_gradient="published",
    mag_gradient="published",
    orientation_stddev=0.0,
    constant_dt=0.0,
)
#: imu_complementary_filter's defaults (complementary_filter_ros.cpp): the executable imu-complementary-filter
COMPLEMENTARY_DEFAULTS = dict(
    algorithm="complementary",
    nmni=False,
    use_mag=False,
    publish_tf=False,
    world_frame_id="odom",
    alpha=0.99,
    orientation_stddev=0.0,
    constant_dt=0.0,
)


#: imu_filter_madgwick's parameter set (imu_filter_ros.cpp, config/imu_filter.yaml): the names the drop-in
#: ``imu-filter-madgwick`` shows; every other parameter of the suite is declared there as ``nmni.<name>``
IMU_FILTER_MADGWICK_NAMES = (
    "gain",
    "zeta",
    "mag_bias_x",
    "mag_bias_y",
    "mag_bias_z",
    "world_frame",
    "use_mag",
    "fixed_frame",
    "publish_tf",
    "reverse_tf",
    "constant_dt",
    "publish_debug_topics",
    "stateless",
    "remove_gravity_vector",
    "orientation_stddev",
    "yaw_offset",
    "declination",
)
#: imu_complementary_filter's parameter set (complementary_filter_ros.cpp, initializeParams): the names the drop-in
#: ``imu-complementary-filter`` shows; every other parameter of the suite is declared there as ``nmni.<name>``
IMU_COMPLEMENTARY_FILTER_NAMES = (
    "fixed_frame",
    "use_mag",
    "publish_tf",
    "reverse_tf",
    "constant_dt",
    "publish_debug_topics",
    "gain_acc",
    "gain_mag",
    "do_bias_estimation",
    "bias_alpha",
    "do_adaptive_gain",
    "orientation_stddev",
)
#: prefix of the suite's own parameters on an imu_tools drop-in (``nmni.beta`` = ``gain``, ``nmni.algorithm``, ...)
EXTRAS_PREFIX = "nmni."


def dropin_namer(names: Iterable[str]) -> Callable[[str], str]:
    """``ros_name(name)`` for a drop-in that declares exactly ``names`` (an imu_tools node's parameter set): our
    parameter ``name`` keeps its name if it is one of ``names``, else it is ``nmni.<name>``."""
    plain = frozenset(names)

    def ros_name(name: str) -> str:
        return name if name in plain else EXTRAS_PREFIX + name

    return ros_name


#: our parameter ``name`` as the imu_filter_madgwick drop-in declares it
dropin_ros_name = dropin_namer(IMU_FILTER_MADGWICK_NAMES)
#: our parameter ``name`` as the imu_complementary_filter drop-in declares it
complementary_ros_name = dropin_namer(IMU_COMPLEMENTARY_FILTER_NAMES)


def mapping_table() -> str:
    """The mapping as a Markdown table (README)."""
    rows = ["| imu_tools parameter | this node | note |", "|---|---|---|"]
    for a in ALL_ALIASES:
        rows.append(f"| `{a.name}` (default `{a.default}`) | {a.description} | |")
    return "\n".join(rows) + "\n"
