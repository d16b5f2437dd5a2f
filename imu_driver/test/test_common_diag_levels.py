"""DiagnosticsPublisher accepts the bytes level constants (OK/WARN/ERROR are bytes in rclpy)."""
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from imu_driver.common.ros_node import ERROR, OK, WARN, DiagnosticsPublisher, level_name
from imu_driver.common.ros_testing import ros_context


def test_bytes_levels_publish():
    with ros_context() as ctx:
        node = Node("diag_levels", context=ctx)
        state = {"level": OK}
        d = DiagnosticsPublisher(node, lambda: [("x", state["level"], "m", {"k": 1.5})])
        arr = d.publish()
        assert arr.status[0].level == OK and level_name(arr.status[0].level) == "OK"
        state["level"] = ERROR
        d.check_level_change()
        assert d.last.status[0].level == ERROR
        state["level"] = 1
        assert d.publish().status[0].level == WARN
        node.destroy_node()
