"""After a run of the graph: merge every node's recording into one rosbag2
(out/<scenario>/bag/) and compute report.json, timeseries.csv and the plots from it.

Each node records what it publishes, and the bridge the evaluation-only truth, in
its own process (coord_ros.recording), so evaluation costs the control loop no
message; this reads them back in stamp order and feeds the shared evaluator
(coord_eval.evaluator). A node that died leaves a cut recording: the report says
which, and evaluates what is there.

    python -m coord_eval.evaluate OUT_DIR        # the scenario from OUT_DIR/params.yaml

It ends with a one-line verdict (coord_eval.verdict) on stdout, and exits 0 when
the run passed, 1 when a bound of the scenario's `verdict` section was exceeded,
2 on a malformed params file or scenario, 3 when the run itself failed (a node
died, `--failure` given, the run ended early, the recording is cut) or no report
could be written.
"""

from __future__ import annotations

import argparse
import heapq
import json
import os
import sys

import numpy as np
import yaml

from coord_common.config import ConfigError, Scenario
from coord_common.modes import IN_GROUP, LOST
from coord_eval.evaluator import Evaluator
from coord_eval.report import build_report, write_outputs
from coord_eval.series import status_rejections
from coord_eval.stamp_map import StampMap, driver_clock_is_sim
from coord_eval.verdict import EXIT_RUN_FAILED, EXIT_USAGE, exit_code, verdict_line
from coord_ros.bag import bag_topics, merge_recordings, read_bag
from coord_ros.cdr import JointStateDecoder
from coord_ros.config_files import load_resolved_scenario
from coord_ros.ros_io import (
    JUNCTION_PREDICTION,
    decode_command,
    junction_wrench_topic,
    msg_to_group,
    msg_to_pose,
    msg_to_vec6,
)

RECORDING = "recording"
BAG = "bag"


def scenario_of(out_dir: str) -> Scenario:
    """The scenario a run used, from the params file the launch wrote."""
    with open(os.path.join(out_dir, "params.yaml")) as f:
        params = yaml.safe_load(f)
    common = params["/**"]["ros__parameters"]
    return load_resolved_scenario(common["scenario_file"], [o for o in common["overrides"] if o])


def _sim_stats(out_dir: str, evaluator: Evaluator) -> dict:
    """The bridge's counters (logs/sim_bridge.json), or what can be said without them."""
    path = os.path.join(out_dir, "logs", "sim_bridge.json")
    if os.path.exists(path):
        with open(path) as f:
            return json.load(f)
    n = len(evaluator.log.t)
    return {  # the bridge did not finish: its counters are lost
        "steps": n,
        "missed_steps": None,
        "rejected_commands": None,
        "saturated_steps": None,
        "torque_limit_margin_min": None,
        "wall_time_s": 0.0,
        "cycle_median_us": float("nan"),
        "cycle_p99_us": float("nan"),
    }


def _timing_of(out_dir: str) -> str:
    """The run's timing, from the params file the launch wrote (lockstep without one)."""
    try:
        with open(os.path.join(out_dir, "params.yaml")) as f:
            params = yaml.safe_load(f)
        return params["/**/sim_bridge"]["ros__parameters"].get("timing", "lockstep")
    except (OSError, KeyError, TypeError, yaml.YAMLError):
        return "lockstep"


def evaluate_run(
    out_dir: str,
    scenario: Scenario,
    runner: str = "graph",
    failures: list[str] | None = None,
    timing: str | None = None,
) -> dict:
    """Merge out_dir/recording into out_dir/bag and write the report beside it. In
    realtime a wrench is compared with the newest command in force (no exact lag).
    `failures`: what the launcher saw go wrong (a node that died), for the verdict."""
    stale = os.path.join(out_dir, "report.json")
    if os.path.exists(stale):  # never leave an earlier run's report beside this run's outputs
        os.remove(stale)
    merged = merge_recordings(os.path.join(out_dir, RECORDING), os.path.join(out_dir, BAG), overwrite=True)
    ev = Evaluator(scenario, newest_command=(timing or _timing_of(out_dir)) == "realtime")
    names = scenario.arm_names
    decoders = {a: JointStateDecoder() for a in names}
    js_decoders = {a: JointStateDecoder() for a in names}
    wanted = {
        "/object/odom_truth": "truth",
        "/coordinator/internal_force": "fi",
        "/coordinator/group": "group",
        "/sequencer/events": "events",
        "/object/joint_states_truth": "joints",
        "/coordinator/object_estimate": "estimate",
        "/diagnostics": "diagnostics",  # the arm modules' counters (their last status: slew cuts, grasp holds)
    }
    junctions = scenario.object.tree.junction_names
    for j in junctions:
        wanted["/" + junction_wrench_topic(j)] = ("junction", j)
    if junctions:
        wanted["/" + JUNCTION_PREDICTION] = "prediction"
    for a in names:
        wanted[f"/{a}/grasp_wrench_truth"] = ("wrench", a)
        wanted[f"/{a}/command"] = ("command", a)
        wanted[f"/{a}/grasp_state"] = ("grasp", a)
        wanted[f"/{a}/mode"] = ("mode", a)
        wanted[f"/{a}/joint_states"] = ("effort", a)
    as_bytes = ("command", "effort", "joints", "estimate", "prediction")  # JointStates: decoded here, not by rclpy
    raw = {t for t, w in wanted.items() if (w[0] if isinstance(w, tuple) else w) in as_bytes}
    object_decoders = {k: JointStateDecoder() for k in ("joints", "estimate", "prediction")}
    sensed: dict[int, dict[str, np.ndarray]] = {}  # each stamp's junction wrenches, until all have come
    m = len(junctions)
    switches, events, modes = [], [], {}
    arm_status: dict[str, dict[str, str]] = {}  # each arm module's newest /diagnostics values
    rejections: dict[str, dict[str, int]] = {}  # per node (its status name): rejected messages per topic
    lost, holds, lost_now = [], [], set()  # lost arms and path holds, from the group notices
    last_stamp = None
    present = bag_topics(merged.bag_dir)
    # A bag recorded before the junction sensors existed: evaluate it without them.
    ev.expect_junctions = bool(junctions) and all(
        any(t.endswith("/" + junction_wrench_topic(j)) for t in present) for j in junctions
    )
    # Behind a driver's own clock the nodes' stamps are the driver's: back to k·dt.
    smap = None if driver_clock_is_sim(scenario) else _stamp_map(merged.bag_dir, names)
    # What the arm modules and the coordinator write:
    driver_time = {"fi", "group", "estimate", "command", "mode", "prediction"}
    for topic, _, stamp, msg in _messages(merged.bag_dir, wanted, raw, smap, driver_time):
        if last_stamp is not None and stamp != last_stamp:
            ev.drain()  # every message of the previous stamp is in
        last_stamp = stamp
        what = wanted[topic]
        kind, arm = what if isinstance(what, tuple) else (what, None)
        if kind == "truth":
            twist = msg_to_vec6(msg.twist.twist.linear, msg.twist.twist.angular)
            ev.add_truth(stamp, msg_to_pose(msg.pose.pose), twist)
        elif kind == "wrench":
            ev.add_grasp_wrench(stamp, arm, msg_to_vec6(msg.wrench.force, msg.wrench.torque))
        elif kind == "command":
            ns, _, f_s, path_t = decode_command(decoders[arm], msg)
            ev.add_command(smap(ns) if smap else ns, arm, f_s, path_t)
        elif kind == "fi":
            ev.add_internal_force(stamp, np.asarray(msg.position, dtype=float))
        elif kind == "group":
            ns, group = msg_to_group(msg)
            ns = smap(ns) if smap else ns
            ev.add_group(ns, tuple(a for a in names if group.get(a, {}).get("status") in IN_GROUP))
            for a in names:
                st = group.get(a, {})
                if st.get("status") == LOST and a not in lost_now:
                    lost.append({"time": ns * 1e-9, "arm": a, "note": st.get("note", "")})
                held = st.get("note", "").startswith("holding") and st.get("status") in IN_GROUP
                if held and not holds or held and holds[-1]["note"] != st["note"]:
                    holds.append({"time": ns * 1e-9, "note": st["note"]})
            lost_now = {a for a in names if group.get(a, {}).get("status") == LOST}
        elif kind == "grasp":
            ev.set_attached(arm, msg.data, from_ns=stamp)
        elif kind == "effort":
            ev.add_applied_torque(stamp, arm, js_decoders[arm].decode(msg)[5])
        elif kind == "mode":
            before = modes.get(arm)
            modes[arm] = msg.data
            if before is not None and before != msg.data:
                switches.append({"time": stamp * 1e-9, "arm": arm, "from": before, "to": msg.data})
        elif kind == "events":
            events.extend(_events(msg))
        elif kind == "diagnostics":
            for st in msg.status:
                rejections[st.name] = status_rejections(st)  # each node's last status: its counters
                if st.name.endswith(": arm module"):
                    kv = {v.key: v.value for v in st.values}
                    if kv.get("arm") in names:
                        arm_status[kv["arm"]] = kv
        elif kind == "joints":
            _, _, _, q, v, _ = object_decoders[kind].decode(msg)
            ev.add_object_joints(stamp, q, v)
        elif kind == "estimate":
            _, _, _, x, xd, _ = object_decoders[kind].decode(msg)
            ev.add_object_estimate(stamp, x, xd)
        elif kind == "junction":
            sensed.setdefault(stamp, {})[arm] = msg_to_vec6(msg.wrench.force, msg.wrench.torque)
            if len(sensed[stamp]) == m:
                ev.add_junction_wrenches(stamp, np.array([sensed.pop(stamp)[j] for j in junctions]))
        elif kind == "prediction":
            _, _, _, values, _, _ = object_decoders[kind].decode(msg)
            values = np.asarray(values, dtype=float)
            ev.add_junction_prediction(stamp, values[: 6 * m].reshape(m, 6), values[6 * m :])
    ev.drain()
    recording = {
        "bag": os.path.relpath(merged.bag_dir, out_dir),
        "messages": merged.message_count,
        "complete": not merged.incomplete,
        "cut": [r.describe() for r in merged.incomplete],
    }
    sim = _sim_stats(out_dir, ev)
    sim["arm_modules"] = {a: _arm_counters(kv) for a, kv in arm_status.items()}
    report = build_report(scenario, ev, runner, sim, switches, events, recording, failures=failures or ())
    report["rejections"] = rejections  # (the coordinator's last status is up to its period old)
    if abs(ev.path_delay_s) > 1e-9:  # a held or resumed path: x_d as commanded (path_t of the commands)
        report["path_delay_s"] = round(ev.path_delay_s, 6)
    if lost:  # an arm lost mid-run (docs/modes.md): which, when, what was done
        report["lost_arms"] = lost
        report.setdefault("group_history", ev.group_history())
    if lost or holds:  # the path held for a lost arm, or brought to rest while a member stalled
        report["path_holds"] = holds
    write_outputs(out_dir, ev.log, report, scenario)
    return report


def _arm_counters(kv: dict[str, str]) -> dict:
    """An arm module's /diagnostics values as coord_arm_module.arm_module.arm_module_counters gives them."""

    def num(key: str, kind=int):
        v = kv.get(key)
        try:
            return kind(v) if v not in (None, "none") else None
        except ValueError:
            return None

    holds = num("grasp_holds")
    last = None
    if holds:
        last = {
            "from_s": num("grasp_hold_last_from_s", float),
            "to_s": num("grasp_hold_last_to_s", float),
            "steps": num("grasp_hold_last_steps"),
            "reason": kv.get("grasp_hold_last_reason"),
        }
    return {
        "slew_limited_steps": num("slew_limited_steps"),
        "grasp_holds": holds,
        "grasp_hold_steps": num("grasp_hold_steps"),
        "grasp_hold_last": last,
    }


def _stamp_map(bag_dir: str, arms: list[str]) -> StampMap:
    """Each joint state's driver stamp (header) -> its k·dt (the bridge's log time)."""
    topics = [t for t in bag_topics(bag_dir) if any(t.endswith(f"/{a}/joint_states") for a in arms)]
    decoder = JointStateDecoder()
    return StampMap({decoder.decode(m.msg)[0]: m.log_time_ns for m in read_bag(bag_dir, topics, decode="raw")})


def _messages(bag_dir: str, wanted: dict, raw: set[str], smap: StampMap | None = None, driver_time: set = frozenset()):
    """The wanted topics in log-time order (named as in `wanted`): the control path's
    as CDR bytes, the rest decoded. With `smap`, the log times of the `driver_time`
    kinds are mapped to k·dt first (and all sorted again)."""

    present = bag_topics(bag_dir)
    # The bag has fully qualified names: a cell namespace prefixes each wanted topic.
    name = {t: next((w for w in wanted if t == w or t.endswith(w)), None) for t in present}
    typed = [t for t, w in name.items() if w is not None and w not in raw]
    raws = [t for t, w in name.items() if w is not None and w in raw]
    streams = [read_bag(bag_dir, typed, decode="rclpy"), read_bag(bag_dir, raws, decode="raw")]
    merged = heapq.merge(*streams, key=lambda m: m.log_time_ns)
    if not smap:
        for m in merged:
            yield name[m.topic], m.type, m.log_time_ns, m.msg
        return

    def kind(topic: str) -> str:
        w = wanted[name[topic]]
        return w[0] if isinstance(w, tuple) else w

    mapped = [
        (smap(m.log_time_ns) if kind(m.topic) in driver_time else m.log_time_ns, i, m) for i, m in enumerate(merged)
    ]
    mapped.sort(key=lambda x: (x[0], x[1]))
    for t, _, m in mapped:
        yield name[m.topic], m.type, t, m.msg


def _events(msg) -> list[dict]:
    out = []
    for st in msg.status:
        kv = {v.key: v.value for v in st.values}
        try:
            t = float(kv.get("time", "nan"))
        except ValueError:
            continue
        out.append(
            {
                "time": t,
                "arm": st.name,
                "action": kv.get("action", ""),
                "value": kv.get("value", ""),
                "expect": kv.get("expect", ""),
                "success": kv.get("success") == "true",
                "message": st.message,
            }
        )
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out_dir")
    ap.add_argument("--runner", default="graph", help="the runner's label in the report")
    ap.add_argument(
        "--failure",
        action="append",
        default=[],
        metavar="TEXT",
        help="what went wrong outside the report (e.g. a node that died): fails the verdict, exit 3",
    )
    args = ap.parse_args(argv)
    try:
        scenario = scenario_of(args.out_dir)
    except (OSError, KeyError, yaml.YAMLError) as exc:
        print(f"error: {args.out_dir}: no readable params.yaml of a run ({exc})", file=sys.stderr)
        return EXIT_USAGE
    except ConfigError as exc:
        print(f"error: {exc.one_line()}", file=sys.stderr)
        return EXIT_USAGE
    try:
        report = evaluate_run(args.out_dir, scenario, args.runner, args.failure)
    except (FileNotFoundError, RuntimeError) as exc:  # no recording, or nothing evaluated in it
        why = "; ".join(args.failure + [str(exc)])
        print(f"FAILED {scenario.name}: no report: {why}")
        return EXIT_RUN_FAILED
    rec = report["recording"]
    state = "complete" if rec["complete"] else "CUT: " + "; ".join(rec["cut"])
    bag = os.path.join(args.out_dir, rec["bag"])
    print(f"[evaluate] {rec['messages']} messages in {bag} ({state})", file=sys.stderr)
    print(verdict_line(report))
    return exit_code(report["verdict"])


if __name__ == "__main__":
    sys.exit(main())
