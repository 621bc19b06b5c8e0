"""One `main` for every node executable: init, spin on the EventsExecutor
(about twice as fast as the SingleThreadedExecutor here), clean shutdown on
SIGINT/SIGTERM, exit code 2 on a bad parameter or scenario."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException


def make_executor(context=None):
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    except ImportError:  # older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)


def spin_node(node_cls, argv: list[str] | None = None, until: Callable | None = None, linger_s: float = 1.0) -> int:
    args = sys.argv if argv is None else argv
    rclpy.init(args=args)
    node = None
    try:
        try:
            node = node_cls()
        except SystemExit as exc:
            return int(exc.code or 2)
        executor = make_executor()
        executor.add_node(node)
        done_at = None
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
            if until is not None and until(node):
                done_at = done_at or time.monotonic()
                # Linger so that latched results reach late subscribers.
                if time.monotonic() - done_at > linger_s:
                    break
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
