"""Shared fixtures: scenario files and random states."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings

from coord_common.config import load_scenario

# The property tests draw the same examples on every run, so that a suite (CI) never fails
# on a first-time find; HYPOTHESIS_PROFILE=explore draws new ones (run it after changing
# the maths: it found the path clock's division by zero of 2026-12-24).
settings.register_profile("repeatable", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENARIOS = os.path.join(REPO, "config", "scenarios")


def scenario_path(name: str) -> str:
    return os.path.join(SCENARIOS, f"{name}.yaml")


@pytest.fixture
def transport():
    return load_scenario(scenario_path("two_arm_transport"))


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def stop_node_at(name: str, step: int) -> tuple:
    """A `during` for coord_bringup.graph.run_in_process that stops node `name` at the
    bridge's `step` as a process that dies would: no callback of it runs again, and 0.1 s
    later (once the events it had queued are gone) its publishers leave the graph.
    Returns (during, state): state gets `k` and `t` (wall) of the stop."""
    import time

    state: dict = {}

    def during(nodes, executor):
        if "k" not in state and nodes["sim_bridge"].k >= step:
            state["node"] = nodes.pop(name)
            executor.remove_node(state["node"])
            state["k"], state["t"] = nodes["sim_bridge"].k, time.monotonic()
        elif "node" in state and time.monotonic() > state["t"] + 0.1:
            state.pop("node").destroy_node()

    return during, state


class NodeProcesses:
    """Nodes of a graph in processes of their own, beside run_in_process (its `external`),
    for a test that kills, stops or restarts one; their parameters are the run's. Used as
    a context manager: on leaving, every process still running is resumed (SIGCONT) and
    stopped with SIGINT, then SIGKILL after 10 s."""

    def __init__(self, out_dir, scenario: str, overrides: list[str], timing: str = "lockstep"):
        from coord_bringup.graph import node_parameters, write_params

        self.out_dir = out_dir
        self.params = out_dir / "node_params.yaml"
        write_params(str(self.params), node_parameters(scenario, overrides, str(out_dir), timing))
        self.procs: list = []

    def start(self, module: str, log_name: str, *ros_args: str):
        """`python -m module` with the run's parameters; its output in <out_dir>/<log_name>.log."""
        import subprocess
        import sys

        with open(self.out_dir / f"{log_name}.log", "w") as log:
            cmd = [sys.executable, "-m", module, "--ros-args", "--params-file", str(self.params), *ros_args]
            self.procs.append(subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT))
        return self.procs[-1]

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        import signal
        import subprocess

        running = [p for p in self.procs if p.poll() is None]
        for p in running:
            p.send_signal(signal.SIGCONT)
            p.send_signal(signal.SIGINT)
        for p in running:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
