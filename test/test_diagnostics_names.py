"""Diagnostics follow diagnostic_updater (use_fqn): status names "<fully qualified node>: <task>", and one
hardware_id per device or channel, so the two LIS2DW12 and the two inclinometers in channel_a/channel_b (same
node names) are told apart."""

from rclpy.node import Node

from imu_driver.common.ros_testing import ros_context
from ptu_reference.bringup import run as B
from ptu_reference.bringup.suite_graph import SUITE_NODES


def _status(node):
    arr = node.diag.publish()
    return [(s.name, s.hardware_id) for s in arr.status]


def test_every_suite_node_names_its_status_with_its_full_name_and_a_distinct_hardware_id():
    files = [B.load_param_file(B.DEFAULT_CONFIG)]
    with ros_context() as ctx:
        b = B.Bringup(context=ctx, files=files, options={"record": False}, log=lambda m: None)
        b.create()
        try:
            assert len(b.nodes) == len(SUITE_NODES) - 1  # everything but the recorder
            names, hwids = {}, {}
            for fqn, node in b.nodes.items():
                st = _status(node)
                assert st, fqn
                for name, hw in st:
                    assert name.startswith(fqn + ": ") and len(name) > len(fqn) + 2, name
                    names[name] = fqn
                    hwids.setdefault(hw, set()).add(fqn)
            # each hardware_id belongs to exactly one node (device / channel)
            assert all(len(v) == 1 for v in hwids.values()), hwids
            for ch in ("channel_a", "channel_b"):
                assert f"/{ch}/lis2dw12_sim: sensor" in names
                assert f"/{ch}/inclinometer: inclination" in names
            # FrequencyStatus checks on every output/input with an expected rate
            for n in (
                "/lsm9ds1_sim: imu/data_raw rate",
                "/lsm9ds1_sim: imu/mag rate",
                "/channel_b/lis2dw12_sim: imu/data_raw rate",
                "/nmni_madgwick: imu/data_raw rate",
                "/nmni_madgwick: imu/data rate",
                "/channel_a/inclinometer: inclination rate",
                "/monitor: channel_b/inclination rate",
            ):
                assert n in names, n
            hw_a = {h for h, v in hwids.items() if "/channel_a/lis2dw12_sim" in v}
            hw_b = {h for h, v in hwids.items() if "/channel_b/lis2dw12_sim" in v}
            assert hw_a == {"lis2dw12-sim@/channel_a/lis2dw12_sim"} and hw_b != hw_a
        finally:
            b.destroy()


def test_status_line_names_node_and_channel_and_fits_80_columns():
    with ros_context() as ctx:
        node = Node("status_probe", context=ctx)
        try:
            sl = B.StatusLine(node, SUITE_NODES)
            from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

            arr = DiagnosticArray()
            for name, lv in (
                ("/channel_a/inclinometer: inclination", DiagnosticStatus.ERROR),
                ("/channel_b/inclinometer: inclination", DiagnosticStatus.WARN),
                ("/nmni_madgwick: orientation filter", DiagnosticStatus.OK),
            ):
                arr.status.append(DiagnosticStatus(name=name, level=lv, message="x"))
            sl._diag(arr)
            for t in list(sl.counts):
                sl.counts[t] = 100
            line = sl.line(12.0, 2.0)
            assert len(line) <= 80, line
            assert "ERROR" in line and "channel_a/inclinometer" in line.replace("ch_a", "channel_a")
            assert "1 WARN" in line
        finally:
            node.destroy_node()
