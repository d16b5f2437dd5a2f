"""A shared ``main()`` for the suite's nodes: init, construct, spin, clean exit on Ctrl-C / SIGTERM.

A bad parameter (``ValueError`` from the constructor) prints ``<prog>: error: <message>`` and exits 2, never
a traceback.  If the node has a ``close()`` method it is called before shutdown (e.g. the recorder
finalises its bag there).
"""
from __future__ import annotations

import os
import signal
import sys

__all__ = ["run_node", "split_ros_args"]


def run_node(cls, args=None, prog: str | None = None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    prog = prog or os.path.basename(sys.argv[0]) or cls.__name__
    argv = sys.argv if args is None else args
    rclpy.init(args=argv, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = {"flag": False}

    def _sig(_signum, _frame):
        stop["flag"] = True

    old_int = signal.signal(signal.SIGINT, _sig)
    old_term = signal.signal(signal.SIGTERM, _sig)
    node = None
    rc = 0
    try:
        from rclpy.exceptions import ParameterException
        try:
            node = cls()
        except (ValueError, ParameterException) as e:
            print(f"{prog}: error: {str(e).splitlines()[0] if str(e) else type(e).__name__}", file=sys.stderr)
            return 2
        ex = EventsExecutor()
        ex.add_node(node)
        while not stop["flag"] and rclpy.ok():
            ex.spin_once(timeout_sec=0.05)
            if getattr(node, "finished", False):
                break
        # take what has already arrived
        for _ in range(50):
            ex.spin_once(timeout_sec=0.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        signal.signal(signal.SIGINT, old_int)
        signal.signal(signal.SIGTERM, old_term)
        if node is not None:
            close = getattr(node, "close", None)
            if callable(close):
                close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return rc


def split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """``(cli_args, ros_args)``: everything from ``--ros-args`` on is left to rclpy."""
    argv = list(argv)
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[:i], argv[i:]
    return argv, []
