"""The node graph of a scenario: its ROS parameters file (for the multi-process
launch script) and an in-process runner (all nodes in one process on one
EventsExecutor, for tests and fast batch runs; in lockstep it gives the same
results as the multi-process graph).

    python -m coord_bringup.graph params SCENARIO --out DIR [--set k=v ...]  # writes DIR/params.yaml
    python -m coord_bringup.graph run SCENARIO --out DIR [--set k=v ...]     # in-process run
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable

import yaml

from coord_common.config import ConfigError
from coord_common.scenario_checks import load_checked_scenario


def node_parameters(
    scenario_file: str,
    overrides: list[str],
    out_dir: str,
    timing: str = "lockstep",
    wait_for_recorder: bool = True,
    publish_truth: bool = True,
) -> dict:
    """Parameters of every node, keyed as in a ROS 2 params file."""
    scn = load_checked_scenario(scenario_file, overrides)  # validate before anything starts
    common = {"scenario_file": os.path.abspath(scenario_file), "overrides": list(overrides) or [""]}
    params = {
        "/sim_bridge": {
            "ros__parameters": {
                **common,
                "timing": timing,
                "publish_truth": publish_truth,
                "wait_for_subscribers": (["/object/odom_truth"] if wait_for_recorder else [])
                + (["/object/joint_states_truth"] if wait_for_recorder and scn.object.joint_names else [])
                + (["/clock"] if scn.schedule else [])
                or [""],
            }
        },
        "/coordinator": {"ros__parameters": {**common}},
        "/recorder": {"ros__parameters": {**common, "out_dir": os.path.abspath(out_dir)}},
    }
    for a in scn.arm_names:
        params[f"/{a}/arm_module"] = {"ros__parameters": {**common, "arm": a, "timing": timing}}
    if scn.schedule:
        params["/sequencer"] = {"ros__parameters": {**common}}
    return params


def write_params(path: str, params: dict) -> None:
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)

    class NoAliases(yaml.SafeDumper):  # rcl's params parser refuses YAML aliases
        def ignore_aliases(self, data):
            return True

    with open(path, "w") as f:
        yaml.dump(params, f, Dumper=NoAliases, sort_keys=False)


def run_in_process(
    scenario_file: str,
    overrides: list[str],
    out_dir: str,
    timing: str = "lockstep",
    timeout_s: float = 600.0,
    extra: dict | None = None,
    inspect: Callable[[dict], None] | None = None,
) -> dict:
    """Run the whole graph in this process; returns the recorder's report.
    `extra` maps a node key (as in node_parameters) to more parameters;
    `inspect`, if given, is called with the nodes by key once the run is over
    (before they are destroyed), for tests that look inside."""
    import rclpy
    from rclpy.parameter import Parameter

    from coord_arm_module.arm_node import ArmModuleNode
    from coord_bringup.sequencer_node import SequencerNode
    from coord_coordinator.coordinator_node import CoordinatorNode
    from coord_eval.recorder_node import RecorderNode
    from coord_ros.node_main import make_executor
    from coord_sim_bridge.bridge_node import SimBridgeNode

    params = node_parameters(scenario_file, overrides, out_dir, timing)
    for key, more in (extra or {}).items():
        params[key]["ros__parameters"].update(more)

    def overrides_of(key):
        return [Parameter(k, value=v) for k, v in params[key]["ros__parameters"].items()]

    context = rclpy.Context()
    rclpy.init(context=context)
    nodes: dict = {}
    try:
        kw = {"context": context}
        recorder = nodes["/recorder"] = RecorderNode(parameter_overrides=overrides_of("/recorder"), **kw)
        nodes["/coordinator"] = CoordinatorNode(parameter_overrides=overrides_of("/coordinator"), **kw)
        for key in params:
            if key.endswith("/arm_module"):
                ns = key.rsplit("/", 1)[0]
                nodes[key] = ArmModuleNode(parameter_overrides=overrides_of(key), namespace=ns, **kw)
        if "/sequencer" in params:
            nodes["/sequencer"] = SequencerNode(parameter_overrides=overrides_of("/sequencer"), **kw)
        bridge = nodes["/sim_bridge"] = SimBridgeNode(parameter_overrides=overrides_of("/sim_bridge"), **kw)
        executor = make_executor(context)
        for n in nodes.values():
            executor.add_node(n)
        executor.spin_until_future_complete(recorder.finished, timeout_sec=timeout_s)
        if not recorder.done:
            raise TimeoutError(f"the graph did not finish within {timeout_s} s (step {bridge.k})")
        if inspect is not None:
            inspect(nodes)
        return recorder.report
    finally:
        for n in nodes.values():
            n.destroy_node()
        rclpy.shutdown(context=context)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("action", choices=("plan", "params", "run", "arms", "has_schedule", "name"))
    ap.add_argument("scenario")
    ap.add_argument("--out", required=False, default=None)
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--timing", default="lockstep", choices=("lockstep", "realtime"))
    ap.add_argument(
        "--no-record",
        action="store_true",
        help="params: the bridge neither waits for a recorder nor publishes truth topics",
    )
    args = ap.parse_args(argv)
    try:
        scn = load_checked_scenario(args.scenario, args.overrides)
    except ConfigError as exc:
        print(f"error: {exc.in_file(args.scenario).one_line()}", file=sys.stderr)
        return 2
    out = args.out or os.path.join("out", scn.name)
    if args.action == "plan":  # everything the launch script needs, from one validation
        path = os.path.join(out, "params.yaml")
        write_params(
            path,
            node_parameters(
                args.scenario,
                args.overrides,
                out,
                args.timing,
                wait_for_recorder=not args.no_record,
                publish_truth=not args.no_record,
            ),
        )
        print(f"name={scn.name}\nout={out}\nparams={path}\narms={' '.join(scn.arm_names)}")
        print(f"schedule={'yes' if scn.schedule else 'no'}")
    elif args.action == "arms":
        print(" ".join(scn.arm_names))
    elif args.action == "name":
        print(scn.name)
    elif args.action == "has_schedule":
        print("yes" if scn.schedule else "no")
    elif args.action == "params":
        path = os.path.join(out, "params.yaml")
        write_params(
            path,
            node_parameters(
                args.scenario,
                args.overrides,
                out,
                args.timing,
                wait_for_recorder=not args.no_record,
                publish_truth=not args.no_record,
            ),
        )
        print(path)
    else:
        print(json.dumps(run_in_process(args.scenario, args.overrides, out, args.timing), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
