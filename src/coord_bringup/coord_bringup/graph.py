"""The node graph of a scenario: its ROS parameters file (for the multi-process
launch script) and an in-process runner (all nodes in one process on one
EventsExecutor, for tests and fast batch runs; in lockstep it gives the same
results as the multi-process graph).

    python -m coord_bringup.graph params SCENARIO --out DIR [--set k=v ...]  # writes DIR/params.yaml
    (--use-sim-time: every node on /clock, as `use_sim_time:=true`)
    python -m coord_bringup.graph run SCENARIO --out DIR [--set k=v ...]     # in-process run
    python -m coord_bringup.graph resolve SCENARIO                           # scenario=FILE, name=NAME

`run` exits as coord_eval.evaluate does (0 passed, 1 a verdict bound exceeded, 2 a
malformed scenario, 3 the run itself failed).
--namespace /cell1 runs the graph in a cell namespace (every relative name moves, /clock
is remapped to /cell1/clock so that two cells' simulated times never mix; /diagnostics
stays shared, by convention): two cells run side by side on one domain.

SCENARIO is a file, or the name of an installed scenario (share/coord_bringup/config/
scenarios/NAME.yaml, found through the ament index), e.g. two_arm_transport.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
import traceback
from collections.abc import Callable

import yaml

from coord_common.config import ConfigError
from coord_ros.config_files import load_resolved_scenario, resolve_scenario


def node_parameters(
    scenario_file: str,
    overrides: list[str],
    out_dir: str,
    timing: str = "lockstep",
    record: bool = True,
    sim_time: bool = False,
) -> dict:
    """Parameters of every node, keyed as in a ROS 2 params file: what all share under
    `/**`, each node's own under `/**/<node name>`, so that a namespaced graph (a cell
    namespace) finds them too. With `record`, every node records what it publishes
    into out_dir/recording (coord_eval.evaluate makes the bag and the report of it).
    `sim_time`: `use_sim_time: true` for every node (their clocks follow /clock)."""
    scenario_file = resolve_scenario(scenario_file)
    scn = load_resolved_scenario(scenario_file, overrides)  # validate before anything starts
    out_dir = os.path.abspath(out_dir)
    common = {
        "scenario_file": os.path.abspath(scenario_file),
        "overrides": list(overrides) or [""],
        "record_dir": os.path.join(out_dir, "recording") if record else "",
    }
    if sim_time:
        common["use_sim_time"] = True
    params = {
        "/**": {"ros__parameters": common},
        "/**/sim_bridge": {
            "ros__parameters": {
                "timing": timing,
                "wait_for_subscribers": ["/clock"] if scn.schedule else [""],
                "summary_file": os.path.join(out_dir, "logs", "sim_bridge.json"),
            }
        },
        "/**/coordinator": {"ros__parameters": {"timing": timing}},
    }
    for a in scn.arm_names:
        params[f"/**/{arm_module_name(a)}"] = {"ros__parameters": {"arm": a, "timing": timing}}
    if scn.schedule:
        params["/**/sequencer"] = {"ros__parameters": {}}
    return params


def cell_namespace(namespace: str) -> str:
    """'/cell1' from 'cell1' or '/cell1'; '' for the root. ValueError on an invalid name."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    ns = namespace.strip()
    if ns in ("", "/"):
        return ""
    ns = "/" + ns.strip("/")
    try:
        validate_namespace(ns)
    except InvalidNamespaceException as exc:
        raise ValueError(f"namespace {namespace!r}: {exc}") from None
    return ns


def namespace_ros_args(namespace: str) -> list[str]:
    """The ROS arguments that move a node into the cell `namespace`: its namespace, and
    /clock remapped into it (each cell simulates its own time)."""
    ns = cell_namespace(namespace)
    return ["-r", f"__ns:={ns}", "-r", f"/clock:={ns}/clock"] if ns else []


def arm_module_name(arm: str) -> str:
    """The node name of an arm's module (nodes share the cell's namespace)."""
    return f"arm_module_{arm}"


def parameters_of(params: dict, node: str) -> dict:
    """One node's parameters from a params dict: the shared ones, then its own."""
    return {**params["/**"]["ros__parameters"], **params[f"/**/{node}"]["ros__parameters"]}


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
    record: bool = True,
    sim_time: bool = False,
    during: Callable[[dict, object], None] | None = None,
    namespace: str = "",
    probes: Callable[[object], list] | None = None,
    external: tuple[str, ...] = (),
) -> dict | None:
    """Run the whole graph in this process and return its report (evaluated from the
    nodes' recordings, as after a multi-process run; None without `record`).
    `extra` maps a node name (sim_bridge, coordinator, arm_module_<arm>, ...) to
    more parameters; `inspect`, if given, is called with the nodes by name once the
    run is over (before they are destroyed), for tests that look inside; `during`, if
    given, is called with the nodes and the executor between callbacks while the graph
    runs (a test that stops a node mid-run removes it from the executor).
    `namespace`: the cell namespace (namespace_ros_args). `probes(context)`, if given,
    returns more nodes (a test's) to spin with the graph, created before it.
    `external`: nodes (coordinator, arm_module_<arm>, sequencer) the caller runs in
    processes of their own (a test that kills one with SIGKILL); not created here."""
    import rclpy
    from rclpy.parameter import Parameter

    from coord_bringup.compose import node_factories
    from coord_eval.evaluate import RECORDING, evaluate_run
    from coord_ros.node_main import make_executor

    params = node_parameters(scenario_file, overrides, out_dir, timing, record, sim_time)
    for key, more in (extra or {}).items():
        params[f"/**/{key.strip('/')}"]["ros__parameters"].update(more)
    os.makedirs(os.path.join(out_dir, "logs"), exist_ok=True)
    shutil.rmtree(os.path.join(out_dir, RECORDING), ignore_errors=True)

    def overrides_of(node):
        return [Parameter(k, value=v) for k, v in parameters_of(params, node).items()]

    context = rclpy.Context()
    ros_args = namespace_ros_args(namespace)
    rclpy.init(context=context, args=["coord_graph", "--ros-args", *ros_args] if ros_args else None)
    nodes: dict = {}
    extra_nodes: list = []
    try:
        kw = {"context": context}
        if probes is not None:
            extra_nodes = list(probes(context))
        # The nodes of the params file (coordinator, arm modules, sequencer), the bridge last.
        names = [key[len("/**/") :] for key in params if key.startswith("/**/")]
        names = [n for n in names if n != "sim_bridge" and n not in external] + ["sim_bridge"]
        for name, build in node_factories(names):
            nodes[name] = build(parameter_overrides=overrides_of(name), **kw)
        bridge = nodes["sim_bridge"]
        executor = make_executor(context)
        for n in [*extra_nodes, *nodes.values()]:
            executor.add_node(n)
        if during is None:
            executor.spin_until_future_complete(bridge.finished, timeout_sec=timeout_s)
        else:
            end = time.monotonic() + timeout_s
            while not bridge.finished.done() and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
                during(nodes, executor)
        if not bridge.done:
            raise TimeoutError(f"the graph did not finish within {timeout_s} s (step {bridge.k})")
        end = time.monotonic() + 0.2  # the last commands and group notices
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        if inspect is not None:
            inspect(nodes)
    finally:
        for n in [*nodes.values(), *extra_nodes]:
            n.destroy_node()  # closes each node's recording
        rclpy.shutdown(context=context)
    if not record:
        return None
    return evaluate_run(out_dir, load_resolved_scenario(resolve_scenario(scenario_file), overrides), timing=timing)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("action", choices=("plan", "params", "run", "arms", "has_schedule", "name", "resolve"))
    ap.add_argument("scenario")
    ap.add_argument("--out", required=False, default=None)
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--timing", default="lockstep", choices=("lockstep", "realtime"))
    ap.add_argument("--namespace", default="", help="the cell namespace, e.g. /cell1 (default: the root)")
    ap.add_argument(
        "--no-record",
        action="store_true",
        help="plan/params: the nodes record nothing (no bag, no report)",
    )
    ap.add_argument("--use-sim-time", action="store_true", help="every node on /clock (use_sim_time: true)")
    args = ap.parse_args(argv)
    try:
        args.scenario = resolve_scenario(args.scenario)
        scn = load_resolved_scenario(args.scenario, args.overrides)
    except ConfigError as exc:
        print(f"error: {exc.in_file(args.scenario).one_line()}", file=sys.stderr)
        return 2
    try:
        namespace = cell_namespace(args.namespace)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.action == "resolve":  # for the scripts: the file, and the name
        print(f"scenario={args.scenario}\nname={scn.name}")
        return 0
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
                record=not args.no_record,
                sim_time=args.use_sim_time,
            ),
        )
        print(f"name={scn.name}\nout={out}\nparams={path}\narms={' '.join(scn.arm_names)}")
        print(f"schedule={'yes' if scn.schedule else 'no'}")
        print(f"ros_args={' '.join(namespace_ros_args(namespace))}")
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
                record=not args.no_record,
                sim_time=args.use_sim_time,
            ),
        )
        print(path)
    else:  # run: the report on stdout, the one-line verdict on stderr, its exit code
        from coord_eval.verdict import EXIT_RUN_FAILED, exit_code, verdict_line

        stale = os.path.join(out, "report.json")
        if os.path.exists(stale):  # a failed run must not leave an earlier run's report behind
            os.remove(stale)
        try:
            report = run_in_process(
                args.scenario, args.overrides, out, args.timing, sim_time=args.use_sim_time, namespace=namespace
            )
        except Exception as exc:  # a node that cannot start, a timeout, no samples: one line, exit 3
            traceback.print_exc()
            print(f"FAILED {scn.name}: the run failed: {type(exc).__name__}: {exc}", file=sys.stderr)
            return EXIT_RUN_FAILED
        print(json.dumps(report, indent=2))
        print(verdict_line(report), file=sys.stderr)
        return exit_code(report["verdict"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
