"""The node graph of a scenario: its ROS parameters file (for the multi-process
launch script) and an in-process runner (all nodes in one process on one
EventsExecutor, for tests and fast batch runs; in lockstep it gives the same
results as the multi-process graph).

    python -m coord_sim_bridge.graph params SCENARIO --out DIR [--set k=v ...]  # writes DIR/params.yaml
    python -m coord_sim_bridge.graph run SCENARIO --out DIR [--set k=v ...]     # in-process run
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import yaml

from coord_common.config import ConfigError, load_scenario


def node_parameters(
    scenario_file: str,
    overrides: list[str],
    out_dir: str,
    timing: str = "lockstep",
    wait_for_recorder: bool = True,
    publish_truth: bool = True,
) -> dict:
    """Parameters of every node, keyed as in a ROS 2 params file."""
    scn = load_scenario(scenario_file, overrides)  # validate before anything starts
    common = {"scenario_file": os.path.abspath(scenario_file), "overrides": list(overrides) or [""]}
    params = {
        "/sim_bridge": {
            "ros__parameters": {
                **common,
                "timing": timing,
                "publish_truth": publish_truth,
                "wait_for_subscribers": (["/object/odom_truth"] if wait_for_recorder else [])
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
) -> dict:
    """Run the whole graph in this process; returns the recorder's report.
    `extra` maps a node key (as in node_parameters) to more parameters."""
    import rclpy
    from rclpy.parameter import Parameter

    from coord_arm_module.arm_node import ArmModuleNode
    from coord_common.node_main import make_executor
    from coord_coordinator.coordinator_node import CoordinatorNode
    from coord_coordinator.sequencer_node import SequencerNode
    from coord_sim_bridge.bridge_node import SimBridgeNode
    from coord_sim_bridge.recorder_node import RecorderNode

    params = node_parameters(scenario_file, overrides, out_dir, timing)
    for key, more in (extra or {}).items():
        params[key]["ros__parameters"].update(more)

    def overrides_of(key):
        return [Parameter(k, value=v) for k, v in params[key]["ros__parameters"].items()]

    context = rclpy.Context()
    rclpy.init(context=context)
    nodes = []
    try:
        kw = {"context": context}
        recorder = RecorderNode(parameter_overrides=overrides_of("/recorder"), **kw)
        nodes.append(recorder)
        nodes.append(CoordinatorNode(parameter_overrides=overrides_of("/coordinator"), **kw))
        for key in params:
            if key.endswith("/arm_module"):
                ns = key.rsplit("/", 1)[0]
                nodes.append(ArmModuleNode(parameter_overrides=overrides_of(key), namespace=ns, **kw))
        if "/sequencer" in params:
            nodes.append(SequencerNode(parameter_overrides=overrides_of("/sequencer"), **kw))
        bridge = SimBridgeNode(parameter_overrides=overrides_of("/sim_bridge"), **kw)
        nodes.append(bridge)
        executor = make_executor(context)
        for n in nodes:
            executor.add_node(n)
        executor.spin_until_future_complete(recorder.finished, timeout_sec=timeout_s)
        if not recorder.done:
            raise TimeoutError(f"the graph did not finish within {timeout_s} s (step {bridge.k})")
        return recorder.report
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.shutdown(context=context)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("action", choices=("params", "run", "arms", "has_schedule"))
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
        scn = load_scenario(args.scenario, args.overrides)
    except ConfigError as exc:
        print(f"error: bad scenario {args.scenario}: {exc}", file=sys.stderr)
        return 2
    out = args.out or os.path.join("out", scn.name)
    if args.action == "arms":
        print(" ".join(scn.arm_names))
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
