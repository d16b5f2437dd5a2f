"""imu_tools drop-in: imu_filter_madgwick's own shipped configuration (imu_filter_madgwick/config/imu_filter.yaml,
CCNYRoboticsLab/imu_tools branch rolling, commit c8a27cd, copied unchanged to data/) and launch arguments run
through our node give imu_filter_madgwick's behaviour: plain Madgwick with gain β, 9D, TF odom -> imu_link, no
unknown parameter; imu_complementary_filter's launch parameters map to our complementary filter; every
imu_tools output option (yaw_offset/declination, mag bias, remove_gravity_vector, stateless, debug topics,
lowercase world_frame) does what imu_tools does."""

import math
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.parameter import Parameter  # noqa: E402

from imu_driver.common.msg_conv import make_imu, make_mag, msg_to_quat, ns_to_stamp  # noqa: E402
from imu_driver.common.quaternion import (  # noqa: E402
    quat_angle,
    quat_conj,
    quat_from_rpy,
    quat_mul,
    quat_rotate,  # noqa: E402
    quat_to_rpy,
)
from imu_driver.common.ros_testing import ros_context  # noqa: E402
from nmni_fusion.batch import estimate  # noqa: E402
from nmni_fusion.params import RECOMMENDED  # noqa: E402
from nmni_fusion.node import FusionNode, ImuComplementaryFilterNode, ImuFilterMadgwickNode  # noqa: E402

DATA = Path(__file__).resolve().parent / "data"
RATE = 100.0
M_ENU = np.array([0.0, 2.0e-5, -4.0e-5])  # tesla


def _motion(n=300, wz=0.5, tilt=(0.1, -0.2)):
    """Ideal sensor: a constant tilt, then yaw rotation at wz rad/s; gyr, acc (m/s²), mag (T), q_true (ENU)."""
    t = np.arange(n) / RATE
    q = np.array([quat_mul(quat_from_rpy(0.0, 0.0, wz * ti), quat_from_rpy(*tilt, 0.0)) for ti in t])
    gyr = np.array([quat_rotate(quat_conj(qi), [0.0, 0.0, wz]) for qi in q])
    acc = np.array([quat_rotate(quat_conj(qi), [0.0, 0.0, 9.80665]) for qi in q])
    mag = np.array([quat_rotate(quat_conj(qi), M_ENU) for qi in q])
    return t, gyr, acc, mag, q


class _Capture:
    def __init__(self, pub):
        self.msgs = []
        pub.publish = lambda m: self.msgs.append(m)


def _feed(node, t, gyr, acc, mag=None, mag_offset=(0.0, 0.0, 0.0)):
    """Call the node's callbacks directly (the code that runs on the robot, without DDS timing)."""
    out = _Capture(node.pub_imu)
    tf = _Capture(node.pub_tf) if node.pub_tf is not None else None
    for i in range(len(t)):
        st = ns_to_stamp(int(round((10.0 + t[i]) * 1e9)))
        if mag is not None:
            node._on_mag(make_mag(st, "imu_link", mag[i] + np.asarray(mag_offset)))
        node._on_imu(make_imu(st, "imu_link", gyr[i], acc[i]))
    return out.msgs, (tf.msgs if tf else [])


def _quats(msgs):
    return np.array([msg_to_quat(m.orientation) for m in msgs])


def test_imu_tools_shipped_config_runs_through_our_node_as_imu_filter_madgwick():
    yaml_file = DATA / "imu_tools_imu_filter.yaml"
    # the imu_tools launch file names the node imu_filter and passes only this file
    with ros_context(["x", "--ros-args", "--params-file", str(yaml_file)]) as ctx:
        node = ImuFilterMadgwickNode("imu_filter", context=ctx)
        try:
            assert node.params.unknown == []  # every name is known
            from nmni_fusion.params import MadgwickParams, NodeParams, CommonParams

            npar = node.params.get(NodeParams)
            assert node.params.get(MadgwickParams).beta == 0.1  # gain
            assert npar.use_mag and npar.publish_tf and not npar.reverse_tf and npar.world_frame_id == "odom"
            assert node.params.get(CommonParams).world_frame == "enu" and npar.orientation_stddev == 0.0
            assert node.filter.config.algorithm == "madgwick" and not node.filter.config.nmni
            assert node.get_parameter("gain").value == 0.1 and node.get_parameter("zeta").value == 0.0
            t, gyr, acc, mag, q_true = _motion()
            msgs, tfs = _feed(node, t, gyr, acc, mag)
        finally:
            node.destroy_node()
    q_node = _quats(msgs)
    # the drop-in runs imu_tools' (Madgwick 2010's) closed-form gradients
    q_batch = estimate(
        gyr,
        acc,
        mag,
        rate=RATE,
        algorithm="madgwick",
        nmni=False,
        beta=0.1,
        acc_gradient="published",
        mag_gradient="published",
    )
    np.testing.assert_allclose(np.abs(np.sum(q_node * q_batch, axis=1)), 1.0, atol=1e-9)  # same filter
    err = np.degrees([quat_angle(quat_mul(a, quat_conj(b))) for a, b in zip(q_node[-50:], q_true[-50:])])
    assert err.max() < 2.0
    assert len(tfs) == len(msgs)
    tr = tfs[-1].transforms[0]
    assert tr.header.frame_id == "odom" and tr.child_frame_id == "imu_link"
    assert np.allclose(msg_to_quat(tr.transform.rotation), q_node[-1])
    assert all(c == 0.0 for c in msgs[-1].orientation_covariance)  # orientation_stddev 0


def test_launch_argument_names_and_runtime_gain():
    """`gain:=` / `world_frame:=ned` / `fixed_frame:=` / mag_bias_* as launch arguments, and `gain` at run time."""
    with ros_context() as ctx:
        node = FusionNode(
            "f",
            context=ctx,
            parameter_overrides=[
                Parameter("gain", value=0.05),
                Parameter("world_frame", value="ned"),
                Parameter("nmni", value=False),
                Parameter("fixed_frame", value="map"),
                Parameter("use_mag", value=True),
                Parameter("mag_bias_x", value=1e-5),
                Parameter("mag_bias_z", value=-3e-6),
            ],
        )
        try:
            from nmni_fusion.params import MadgwickParams, NodeParams

            assert node.params.unknown == [] and node.params.get(MadgwickParams).beta == 0.05
            assert node.params.get(NodeParams).world_frame_id == "map"
            t, gyr, acc, mag, _ = _motion(200)
            msgs, _ = _feed(node, t, gyr, acc, mag, mag_offset=(1e-5, 0.0, -3e-6))  # hard iron removed
            # the full node ships the recommended settings (RECOMMENDED); gain is its beta
            q_batch = estimate(
                gyr,
                acc,
                mag,
                rate=RATE,
                algorithm="madgwick",
                nmni=False,
                **dict(RECOMMENDED, beta=0.05),
                world_frame="NED",
            )
            np.testing.assert_allclose(np.abs(np.sum(_quats(msgs) * q_batch, axis=1)), 1.0, atol=1e-9)
            r = node.set_parameters([Parameter("gain", value=0.3)])
            assert r[0].successful and node.params.get(MadgwickParams).beta == 0.3
            assert node.filter.config.values()["beta"] == 0.3
            assert not node.set_parameters([Parameter("gain", value="high")])[0].successful
        finally:
            node.destroy_node()


def test_output_options_yaw_offset_gravity_stateless_debug():
    off, decl = 0.3, 0.1
    with ros_context() as ctx:
        node = FusionNode(
            "f",
            context=ctx,
            parameter_overrides=[
                Parameter("nmni", value=False),
                Parameter("yaw_offset", value=off),
                Parameter("declination", value=decl),
                Parameter("remove_gravity_vector", value=True),
                Parameter("publish_debug_topics", value=True),
            ],
        )
        ref = FusionNode("ref", context=ctx, parameter_overrides=[Parameter("nmni", value=False)])
        try:
            t, gyr, acc, _mag, _ = _motion(150, wz=0.0)
            raw = _Capture(node.pub_rpy_raw)
            filt = _Capture(node.pub_rpy_filtered)
            msgs, _ = _feed(node, t, gyr, acc)
            base, _ = _feed(ref, t, gyr, acc)
        finally:
            node.destroy_node()
            ref.destroy_node()
    yaw = np.array([quat_to_rpy(q)[2] for q in _quats(msgs)])
    yaw0 = np.array([quat_to_rpy(q)[2] for q in _quats(base)])
    np.testing.assert_allclose(np.angle(np.exp(1j * (yaw - yaw0))), off - decl, atol=1e-9)  # imu_tools' total
    la = np.array([[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z] for m in msgs])
    g_s = np.array([quat_rotate(quat_conj(q), [0.0, 0.0, 9.80665]) for q in _quats(msgs)])
    np.testing.assert_allclose(la, acc - g_s, atol=1e-9)  # gravity of the published orientation
    assert np.abs(la[-50:]).max() < 0.1  # ~0 at rest (Madgwick's limit cycle)
    assert len(raw.msgs) == len(filt.msgs) == len(msgs)
    assert abs(raw.msgs[-1].vector.x - 0.1) < 1e-9 and abs(raw.msgs[-1].vector.y + 0.2) < 1e-9
    with ros_context() as ctx:  # stateless: the acc orientation of each sample, whatever the gyro says
        node = FusionNode("s", context=ctx, parameter_overrides=[Parameter("stateless", value=True)])
        try:
            t, gyr, acc, _mag, q_true = _motion(20, wz=0.0)
            msgs, _ = _feed(node, t, np.full_like(gyr, 3.0), acc)
        finally:
            node.destroy_node()
    from imu_driver.common.quaternion import quat_from_acc_mag

    for q in _quats(msgs):  # imu_tools' StatelessOrientation: the gravity direction, yaw undefined (6D)
        assert math.degrees(quat_angle(quat_mul(q, quat_conj(quat_from_acc_mag(acc[0]))))) < 1e-6
        up = quat_rotate(q, acc[0] / np.linalg.norm(acc[0]))
        assert np.allclose(up, [0.0, 0.0, 1.0], atol=1e-9)


def test_complementary_filter_launch_parameters():
    """imu_complementary_filter's shipped launch file parameters (complementary_filter.launch.py)."""
    with ros_context() as ctx:
        node = ImuComplementaryFilterNode(
            "complementary_filter_gain_node",
            context=ctx,
            parameter_overrides=[
                Parameter("do_bias_estimation", value=True),
                Parameter("do_adaptive_gain", value=True),
                Parameter("use_mag", value=False),
                Parameter("gain_acc", value=0.01),
                Parameter("gain_mag", value=0.01),
            ],
        )
        try:
            from nmni_fusion.params import ComplementaryParams

            assert node.params.unknown == []
            assert node.params.get(ComplementaryParams).alpha == pytest.approx(0.99)
            assert node.filter.config.algorithm == "complementary"
            assert set(node.params.notes) == {"do_bias_estimation", "do_adaptive_gain", "gain_mag"}
            st = node.diag.publish().status[0]
            assert st.level == b"\x01" and "do_adaptive_gain" in st.message  # WARN: not reproduced, said so
        finally:
            node.destroy_node()


# imu_tools' own parameter sets with their defaults, transcribed from CCNYRoboticsLab/imu_tools branch rolling
# (c8a27cd): imu_filter_madgwick/src/imu_filter_ros.cpp (declare_parameter / add_parameter) and
# imu_complementary_filter/src/complementary_filter_ros.cpp (ComplementaryFilterROS::initializeParams)
IMU_TOOLS_PARAMETERS = {
    "imu_filter_madgwick": {
        "stateless": False,
        "use_mag": True,
        "publish_tf": True,
        "reverse_tf": False,
        "fixed_frame": "odom",
        "constant_dt": 0.0,
        "remove_gravity_vector": False,
        "publish_debug_topics": False,
        "yaw_offset": 0.0,
        "declination": 0.0,
        "world_frame": "enu",
        "gain": 0.1,
        "zeta": 0.0,
        "mag_bias_x": 0.0,
        "mag_bias_y": 0.0,
        "mag_bias_z": 0.0,
        "orientation_stddev": 0.0,
    },
    "imu_complementary_filter": {
        "fixed_frame": "odom",
        "use_mag": False,
        "publish_tf": False,
        "reverse_tf": False,
        "constant_dt": 0.0,
        "publish_debug_topics": False,
        "gain_acc": 0.01,
        "gain_mag": 0.01,
        "do_bias_estimation": True,
        "bias_alpha": 0.01,
        "do_adaptive_gain": True,
        "orientation_stddev": 0.0,
    },
}
#: what every rclpy node declares besides its own parameters (Jazzy)
ROS_OWN = {"use_sim_time", "start_type_description_service"}
DROPINS = {"imu_filter_madgwick": ImuFilterMadgwickNode, "imu_complementary_filter": ImuComplementaryFilterNode}


@pytest.mark.parametrize("package", sorted(DROPINS))
def test_dropin_declares_exactly_the_imu_tools_parameter_set(package):
    from nmni_fusion import imu_tools_compat as C
    from nmni_fusion.node import all_specs

    expected = IMU_TOOLS_PARAMETERS[package]
    names = {
        "imu_filter_madgwick": C.IMU_FILTER_MADGWICK_NAMES,
        "imu_complementary_filter": C.IMU_COMPLEMENTARY_FILTER_NAMES,
    }
    assert sorted(names[package]) == sorted(expected)  # the module's list is imu_tools' list
    with ros_context() as ctx:
        node = DROPINS[package](context=ctx)
        try:
            declared = {n: p.value for n, p in node._parameters.items()}
            unprefixed = {
                n for n in declared if not n.startswith(C.EXTRAS_PREFIX) and not n.startswith("qos_overrides.")
            }
            assert unprefixed == set(expected) | ROS_OWN, unprefixed ^ (set(expected) | ROS_OWN)
            for name, default in expected.items():  # imu_tools' default, of imu_tools' type
                v = declared[name]
                assert type(v) is type(default), (name, v, default)
                assert v == pytest.approx(default, abs=1e-12) if isinstance(default, float) else v == default, name
            # every other parameter of the suite is there, under nmni.<name>, and nothing else is
            ours = {n for s in all_specs() for n in s.names()}
            extras = {n[len(C.EXTRAS_PREFIX) :] for n in declared if n.startswith(C.EXTRAS_PREFIX)}
            assert extras == ours - set(expected)
            assert node.params.unknown == [] and node.params.notes == {}
        finally:
            node.destroy_node()


def _param_service(ex, client_node, node_name):
    """set(name, value) / get(*names) through the node's parameter services, as ``ros2 param set/get`` do."""
    from rcl_interfaces.srv import GetParameters, SetParameters
    from rclpy.parameter import parameter_value_to_python

    from imu_driver.common.ros_testing import spin_until

    set_cli = client_node.create_client(SetParameters, f"/{node_name}/set_parameters")
    get_cli = client_node.create_client(GetParameters, f"/{node_name}/get_parameters")
    assert spin_until(ex, lambda: set_cli.service_is_ready() and get_cli.service_is_ready(), 10.0)

    def call(cli, req):
        fut = cli.call_async(req)
        assert spin_until(ex, fut.done, 10.0), "no answer from the parameter service"
        return fut.result()

    def set_(name, value):
        (r,) = call(
            set_cli, SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        ).results
        return r

    def get(*names):
        return [parameter_value_to_python(v) for v in call(get_cli, GetParameters.Request(names=list(names))).values]

    return set_, get


def test_complementary_dropin_alias_set_through_the_parameter_service_reads_back_on_both_names():
    from rclpy.executors import SingleThreadedExecutor

    with ros_context() as ctx:
        node = ImuComplementaryFilterNode(
            "complementary_filter_gain_node",
            context=ctx,
            parameter_overrides=[Parameter("alpha", value=0.5), Parameter("gain", value=0.2)],  # not its names
        )
        cli = rclpy.create_node("param_cli", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(cli)
        try:
            # start-up: the suite's and imu_filter_madgwick's names are unknown here, ignored with a warning
            assert node.params.unknown == ["alpha", "gain"]
            assert not node.has_parameter("alpha") and not node.has_parameter("gain")
            set_, get = _param_service(ex, cli, "complementary_filter_gain_node")
            g, a = get("gain_acc", "nmni.alpha")
            assert g == pytest.approx(0.01, abs=1e-12) and a == pytest.approx(0.99, abs=1e-12)
            r = set_("gain_acc", 0.05)
            assert r.successful, r.reason
            g, a = get("gain_acc", "nmni.alpha")
            assert g == pytest.approx(0.05, abs=1e-12) and a == pytest.approx(0.95, abs=1e-12)
            assert node.filter.config.values()["alpha"] == pytest.approx(0.95, abs=1e-12)  # the filter uses it
            r = set_("nmni.alpha", 0.8)  # the other name: the alias follows
            assert r.successful, r.reason
            g, a = get("gain_acc", "nmni.alpha")
            assert g == pytest.approx(0.2, abs=1e-12) and a == pytest.approx(0.8, abs=1e-12)
            # a refused value changes neither name
            r = set_("gain_acc", 1.5)
            assert not r.successful and "gain_acc" in r.reason
            assert get("gain_acc", "nmni.alpha") == [g, a]
            # a name that is not this node's is refused, and creates nothing
            for name in ("alpha", "gain", "nmni.gain_acc"):
                r = set_(name, 0.3)
                assert not r.successful and "undeclared" in r.reason, (name, r.reason)
                assert not node.has_parameter(name)
            assert node.filter.config.values()["alpha"] == pytest.approx(0.8, abs=1e-12)
        finally:
            ex.remove_node(cli)
            cli.destroy_node()
            node.destroy_node()
