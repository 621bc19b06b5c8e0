"""Several of the graph's nodes in one process, on one executor, as a component container
holds them: messages between them cost a few µs instead of a DDS hop to another process
(docs/interfaces.md "Composed processes").

  compose NODE [NODE ...] --ros-args --params-file FILE [more ROS args]

NODE: sim_bridge, coordinator, sequencer, arm_module_<arm>. Each node takes its own
section of the params file by its name (no `__node:=` remap: it would rename them all).
The process ends when the bridge has run the scenario, if it holds the bridge; else when
every node in it has ended (the driver lost), or on SIGINT/SIGTERM.

  scripts/launch_graph.sh SCENARIO --compose controllers   # coordinator + arm modules
  scripts/launch_graph.sh SCENARIO --compose driver        # the arm modules in the bridge's
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from functools import partial

from rclpy.task import Future

USAGE = __doc__
NODES = "sim_bridge, coordinator, sequencer, arm_module_<arm>"


def node_factories(names: list[str]) -> list[tuple[str, Callable]]:
    """A builder for each named node (called with the Node's keyword arguments); ValueError
    for a name that is none of the graph's. The in-process runner builds its nodes so too."""
    if not names:
        raise ValueError(f"no node named ({NODES})")
    if len(set(names)) != len(names):
        raise ValueError(f"a node named twice: {' '.join(names)}")
    out = []
    for name in names:
        if name == "sim_bridge":
            from coord_sim_bridge.bridge_node import SimBridgeNode

            out.append((name, SimBridgeNode))
        elif name == "coordinator":
            from coord_coordinator.coordinator_node import CoordinatorNode

            out.append((name, CoordinatorNode))
        elif name == "sequencer":
            from coord_bringup.sequencer_node import SequencerNode

            out.append((name, SequencerNode))
        elif name.startswith("arm_module_") and len(name) > len("arm_module_"):
            from coord_arm_module.arm_node import ArmModuleNode

            out.append((name, partial(ArmModuleNode, name)))
        else:
            raise ValueError(f"{name!r} is not a node of the graph ({NODES})")
    return out


def process_finished(nodes: list) -> Future:
    """The bridge's end if it is here; else the end of every node that can end (`finished`)."""
    for n in nodes:
        if n.get_name() == "sim_bridge":
            return n.finished
    done = Future()
    ends = [n.finished for n in nodes if hasattr(n, "finished")]
    if not ends:
        return done  # until SIGINT/SIGTERM

    def check(_=None) -> None:
        if all(e.done() for e in ends) and not done.done():
            done.set_result(True)

    for e in ends:
        e.add_done_callback(check)
    return done


def main(argv: list[str] | None = None) -> int:
    from coord_ros.node_main import spin_nodes

    args = sys.argv if argv is None else argv
    ros = args.index("--ros-args") if "--ros-args" in args else len(args)
    names = args[1:ros]
    if any(a in ("-h", "--help") for a in names):
        print(USAGE)
        return 0
    try:
        factories = node_factories(names)
    except ValueError as exc:
        print(f"compose: {exc}\n{USAGE}", file=sys.stderr)
        return 2
    return spin_nodes(factories, [args[0], *args[ros:]], process_finished)


if __name__ == "__main__":
    sys.exit(main())
