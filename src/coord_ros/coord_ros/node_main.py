"""One `main` for every node executable: --help from the node's parameter table,
init, spin on the EventsExecutor
(on the transport graph: real-time factor 0.32 against 0.21 for the
SingleThreadedExecutor), clean shutdown on
SIGINT/SIGTERM, exit code 2 on a bad parameter or scenario, and exit code 1 with a
FATAL line (after the traceback, so it is the log's last line) when the node cannot
start or fails while running: the launch script shows a dead node's last lines."""

from __future__ import annotations

import gc
import json
import os
import sys
import time
import traceback
from collections.abc import Callable

import rclpy
import rclpy.logging
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.task import Future

from coord_ros.params import help_text, wants_help


def make_executor(context=None):
    """The EventsExecutor, unless COORD_EXECUTOR=single asks for rclpy's
    SingleThreadedExecutor (for comparison)."""
    if os.environ.get("COORD_EXECUTOR") == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    except ImportError:  # older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)


def spin_node(node_cls, argv: list[str] | None = None, until: Callable | None = None, linger_s: float = 1.0) -> int:
    """Run one node. `until(node)` returns an rclpy Future that ends the run when
    done (the executor's own loop waits on it: no Python polling per event).
    -h/--help prints the node's parameter table (node_cls.PARAMETERS) before rclpy starts."""
    args = sys.argv if argv is None else argv
    table = getattr(node_cls, "PARAMETERS", None)
    if table is not None and wants_help(args):
        print(help_text(table))
        return 0
    name = _node_name(node_cls, args)
    return spin_nodes([(name, node_cls)], args, (lambda nodes: until(nodes[0])) if until else None, linger_s)


def spin_nodes(
    factories: list[tuple[str, Callable]],
    args: list[str],
    until: Callable | None = None,
    linger_s: float = 1.0,
) -> int:
    """Run several nodes in this process on one executor (`factories`: (name for the
    logs, a callable that builds the node once rclpy is up)). `until(nodes)` returns an
    rclpy Future that ends the run; none: until shutdown."""
    rclpy.init(args=args)
    nodes: list = []
    current = factories[0][0]  # the node being built, for a start-up failure's FATAL line
    try:
        try:
            for name, build in factories:
                current = name
                nodes.append(build())
        except SystemExit as exc:
            return int(exc.code or 2)
        except Exception as exc:  # e.g. no IK solution for the start pose: say so, not only a traceback
            if not rclpy.ok():  # interrupted while starting: a clean stop
                return 0
            return _fatal(current, "start-up failed", exc)
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        # spin_once with a timeout, in a Python loop: the EventsExecutor's blocking
        # spin(), spin_until_future_complete() without a timeout and spin_once(None)
        # never fired this node's timers when it ran in a process of its own (rclpy
        # 7.1.6, seen here). With a timeout it does; on the command age it made no
        # difference measured here (2026-12-22, 2 realtime runs each of 3 graphs).
        finished = until(nodes) if until is not None else Future()
        global _cpu_at_spin, _gc_pauses
        # What start-up built lives to the end: collected once now, then left out of every
        # later collection (a middle-generation one of it took 1.8-2.8 ms mid-run, a
        # stalled realtime cycle).
        gc.collect()
        gc.freeze()
        _cpu_at_spin = time.process_time()  # the nodes are built: the rest is their run
        if os.environ.get("COORD_STATS_DIR"):
            _gc_pauses = GcPauses()
            gc.callbacks.append(_gc_pauses)
        while rclpy.ok() and not finished.done():
            executor.spin_once(timeout_sec=0.1)
        end = time.monotonic() + linger_s  # so that latched results reach late subscribers
        while rclpy.ok() and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except _rclpy.RCLError as exc:
        # A callback that ran on into a shutdown (Ctrl-C mid-publish) is a clean stop.
        if not rclpy.ok():
            return 0
        return _fatal(_names(nodes, current), "failed while running", exc)
    except Exception as exc:  # a callback raised: the process is dead, and its log must say why
        return _fatal(_names(nodes, current), "failed while running", exc)
    finally:
        if nodes:
            _write_stats(_names(nodes, current))
        for node in nodes:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


def _names(nodes: list, fallback: str) -> str:
    """The nodes of this process, for its FATAL line and its stats: `a+b+c`."""
    return "+".join(n.get_name() for n in nodes) if nodes else fallback


def _node_name(node_cls, args: list[str]) -> str:
    """The node's name before it exists: a `__node:=` remap, else its table's name."""
    for a in args:
        if a.startswith("__node:="):
            return a.split(":=", 1)[1]
    table = getattr(node_cls, "PARAMETERS", None)
    return table.node if table is not None else node_cls.__name__


def _fatal(name: str, what: str, exc: BaseException) -> int:
    """The traceback, then one FATAL line naming the node and the error; exit code 1."""
    traceback.print_exc()
    sys.stderr.flush()
    rclpy.logging.get_logger(name).fatal(f"{what}: {type(exc).__name__}: {exc}")
    return 1


_cpu_at_spin: float | None = None  # process CPU seconds when the node started spinning


class GcPauses:
    """The cyclic garbage collector's pauses, per generation (count, total and longest,
    in seconds). A full collection of a node's heap (40,000 objects after the imports) took
    11 ms here, eleven steps at 1 kHz; the benchmark runs showed none, and young ones of
    0.1-0.3 ms, a few per run."""

    def __init__(self) -> None:
        self.count = [0, 0, 0]
        self.total_s = [0.0, 0.0, 0.0]
        self.max_s = [0.0, 0.0, 0.0]
        self._t0 = 0.0

    def __call__(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._t0 = time.perf_counter()
            return
        g, d = info["generation"], time.perf_counter() - self._t0
        self.count[g] += 1
        self.total_s[g] += d
        self.max_s[g] = max(self.max_s[g], d)

    def summary(self) -> dict:
        return {"count": self.count, "total_s": self.total_s, "max_s": self.max_s}


_gc_pauses: GcPauses | None = None


def _write_stats(name: str) -> None:
    """With COORD_STATS_DIR set (the benchmark), the process's CPU time at exit, the part
    of it spent before the node spun (imports, models, the simulator: `cpu_startup_s`),
    and the main thread's (the Python callbacks and rclpy; the rest is DDS's threads)."""
    folder = os.environ.get("COORD_STATS_DIR")
    if not folder:
        return
    stats = {
        "node": name,
        "cpu_s": time.process_time(),
        "cpu_startup_s": _cpu_at_spin,
        "cpu_main_thread_s": time.thread_time(),
        "pid": os.getpid(),
        "gc_pauses": _gc_pauses.summary() if _gc_pauses is not None else None,
    }
    with open(os.path.join(folder, f"{name}.json"), "w") as f:
        json.dump(stats, f)
