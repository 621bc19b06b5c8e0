"""Every node's main (coord_ros.node_main.spin_node): a node that cannot start, or
whose callback raises, ends with exit code 1 and a FATAL line naming it and the
error, after the traceback, so that the last lines of its log say why."""

from __future__ import annotations

import rclpy
from rclpy.node import Node

from coord_ros.node_main import spin_node


class CannotStart(Node):
    def __init__(self):
        raise ValueError("arms.left: no inverse kinematics solution near the seed (residual 1.2e-01)")


class FailsWhileRunning(Node):
    def __init__(self):
        super().__init__("fails_while_running")
        self.create_timer(0.01, self._tick)

    def _tick(self):
        raise RuntimeError("the law gave a non-finite torque")


def _last_line(text: str) -> str:
    return [line for line in text.splitlines() if line.strip()][-1]


def test_a_node_that_cannot_start_says_so_in_a_fatal_line(capfd):
    code = spin_node(CannotStart, ["node", "--ros-args", "-r", "__node:=arm_module_left"])
    err = capfd.readouterr().err
    assert code == 1
    assert "Traceback" in err
    last = _last_line(err)
    assert "[FATAL]" in last and "[arm_module_left]" in last
    assert "start-up failed: ValueError: arms.left: no inverse kinematics solution" in last
    assert not rclpy.ok()  # shut down: the next node can init


def test_a_callback_that_raises_ends_the_node_with_a_fatal_line(capfd):
    code = spin_node(FailsWhileRunning, ["node"])
    last = _last_line(capfd.readouterr().err)
    assert code == 1
    assert "[FATAL]" in last and "[fails_while_running]" in last
    assert "failed while running: RuntimeError: the law gave a non-finite torque" in last


def test_the_gc_pauses_are_counted_per_generation():
    """The benchmark's per-process stats (COORD_STATS_DIR) count the collector's pauses."""
    import gc

    from coord_ros.node_main import GcPauses

    pauses = GcPauses()
    gc.callbacks.append(pauses)
    try:
        gc.collect(0)
        gc.collect(2)
    finally:
        gc.callbacks.remove(pauses)
    s = pauses.summary()
    assert s["count"][0] >= 1 and s["count"][2] >= 1
    assert s["total_s"][2] >= s["max_s"][2] > 0.0
