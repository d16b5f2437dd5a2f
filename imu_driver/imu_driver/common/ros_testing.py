"""Helpers for in-process rclpy tests: an isolated context and bounded waits (never hang)."""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path
from typing import Callable, Iterator

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

#: the suite's five packages, each a folder of the checkout holding the Python package of the same name
PACKAGES = ("imu_driver", "nmni_fusion", "oacp_inclinometer", "redundancy_monitor", "ptu_reference")


def checkout_env(**extra: str) -> dict[str, str]:
    """The environment for a subprocess that runs this checkout's packages: their folders on PYTHONPATH, before
    the installed ones (an editable install of another checkout is found after PYTHONPATH); ``extra`` overrides."""
    root = Path(__file__).resolve().parents[3]
    env = dict(os.environ)
    dirs = [str(root / p) for p in PACKAGES if (root / p / p).is_dir()]
    env["PYTHONPATH"] = os.pathsep.join(dirs + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    env.update(extra)
    return env


@contextlib.contextmanager
def ros_context(args: list[str] | None = None) -> Iterator[Context]:
    """A fresh rclpy context, shut down at exit.  The domain comes from ROS_DOMAIN_ID (set by conftest)."""
    ctx = Context()
    rclpy.init(context=ctx, args=args)
    try:
        yield ctx
    finally:
        with contextlib.suppress(Exception):
            rclpy.shutdown(context=ctx)


def spin_until(
    executor: SingleThreadedExecutor, predicate: Callable[[], bool], timeout: float, step: float = 0.01
) -> bool:
    """Spin until ``predicate()`` is true or ``timeout`` seconds (wall) pass; returns the predicate."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        executor.spin_once(timeout_sec=step)
    return bool(predicate())


def spin_for(executor: SingleThreadedExecutor, seconds: float, step: float = 0.01) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=step)
