"""A shared ``main()`` for the suite's nodes: init, construct, spin, clean exit on Ctrl-C / SIGTERM.

A bad parameter (``ValueError`` from the constructor) prints ``<prog>: error: <message>`` and exits 2, never
a traceback.  If the node has a ``close()`` method it is called before shutdown (e.g. the recorder
finalises its bag there).
"""

from __future__ import annotations

import os
import signal
import sys

__all__ = ["run_node", "split_ros_args", "one_line", "node_help", "parameters_help"]

ROS_USAGE = "[--ros-args [-p NAME:=VALUE]... [--params-file FILE]... [-r FROM:=TO]...]"


def parameters_help(specs, defaults=None, aliases=(), ros_name=None) -> str:
    """One line per parameter of ``specs``: name, default, unit, range, description (from the ParamSpecs);
    ``ros_name(name)``: the ROS name the node declares it under (default: the same)."""
    from imu_driver.common.params import yaml_scalar

    lines = []
    for spec in specs:
        lines.append(f"{spec.__name__}:")
        for i in spec.infos():
            d = (defaults or {}).get(i.name, i.default)
            unit = f" [{i.unit}]" if i.unit else ""
            ro = ", read-only" if i.read_only else ""
            name = ros_name(i.name) if ros_name is not None else i.name
            lines.append(f"  {name} = {yaml_scalar(d)}{unit}  ({i.range_text()}{ro})  {i.description}")
    if aliases:
        lines.append("imu_tools names:")
        for a in aliases:
            lines.append(f"  {a.name} = {yaml_scalar(a.default)}  {a.description}")
    return "\n".join(lines)


def node_help(cls, prog: str) -> str:
    """``--help`` of a node executable: usage, what it is, and every parameter (generated from its specs)."""
    doc = (cls.__doc__ or "").strip().split("\n\n")[0]
    specs = cls.param_specs() if hasattr(cls, "param_specs") else ()
    text = [f"usage: {prog} [-h] {ROS_USAGE}", ""]
    if doc:
        text += [" ".join(doc.split()), ""]
    text += [
        "parameters (set with -p NAME:=VALUE or a --params-file; see ros2 param describe):",
        parameters_help(
            specs, getattr(cls, "DEFAULTS", None), getattr(cls, "ALIASES", ()), getattr(cls, "ROS_NAME", None)
        ),
    ]
    return "\n".join(text)


def run_node(cls, args=None, prog: str | None = None) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    prog = prog or os.path.basename(sys.argv[0]) or cls.__name__
    argv = sys.argv if args is None else args
    own, _ros = split_ros_args(list(argv[1:]))
    if any(a in ("-h", "--help") for a in own):  # answer before rclpy starts: nothing is published
        print(node_help(cls, prog))
        return 0
    if own:
        print(
            f"{prog}: error: unrecognized arguments: {' '.join(own)} (node parameters go after --ros-args; "
            f"see {prog} --help)",
            file=sys.stderr,
        )
        return 2
    try:
        _init_quietly(rclpy, argv)
    except Exception as e:  # RCLError: a missing / corrupt --params-file, a bad remap rule (-r __node:=bad-name)
        print(f"{prog}: error: {one_line(e)}", file=sys.stderr)
        return 2
    stop = {"flag": False}

    def _sig(_signum, _frame):
        stop["flag"] = True

    old_int = signal.signal(signal.SIGINT, _sig)
    old_term = signal.signal(signal.SIGTERM, _sig)
    node = None
    rc = 0
    try:
        from rclpy.exceptions import (
            InvalidNamespaceException,
            InvalidNodeNameException,
            InvalidTopicNameException,
            ParameterException,
        )

        try:
            node = cls()
        except (
            ValueError,
            ParameterException,
            InvalidNodeNameException,
            InvalidNamespaceException,
            InvalidTopicNameException,
            OSError,
        ) as e:
            print(f"{prog}: error: {one_line(e)}", file=sys.stderr)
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


def _init_quietly(rclpy, argv) -> None:
    """``rclpy.init``; when it fails, rcl's own log line ("[rcl]: Failed to parse global arguments", written
    to fd 2 by the C library) is dropped: the caller prints the one error line (with the reason).  On success
    whatever rcl wrote is passed on."""
    import tempfile

    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        ok = False
        try:
            rclpy.init(args=argv, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
            ok = True
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            if ok:
                tmp.seek(0)
                text = tmp.read()
                if text:
                    sys.stderr.write(text.decode(errors="replace"))
                    sys.stderr.flush()


def one_line(e: BaseException) -> str:
    """The first line of an exception's message without rcl's C source locations (", at /project/src/...")."""
    import re

    text = " ".join(ln.strip() for ln in str(e).splitlines() if ln.strip()) or type(e).__name__
    return re.sub(r",? at /\S+\.c:\d+", "", text).strip()


def split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """``(cli_args, ros_args)``: everything from ``--ros-args`` on is left to rclpy."""
    argv = list(argv)
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[:i], argv[i:]
    return argv, []
