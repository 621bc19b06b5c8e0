"""A flooder: a node of its own that floods every topic the graph's nodes subscribe
to with bad messages (coord_bringup.bad_input) at a target rate, into a running graph
(scripts/launch_graph.sh). The benchmark's `flood` part runs it (coord_bringup.bench);
it is not a test.

It waits for the first joint state of every arm (the run has started; it learns the
arms' joint names, positions and a stamp from them), then publishes the plan's
messages in turn, pre-serialized, at `--rate` messages/s in all (or per topic with
`--per-topic`), as fast as it can when it cannot keep up (a backlog of more than
50 ms is dropped, not sent in a burst). It stops when the bridge's /clock has been
silent for `--quiet-s` (the run is over), on SIGINT/SIGTERM, or after `--max-s`, and
writes what it sent (per topic, and how much of it while a subscriber was matched)
and the rate it reached as JSON to `--out` (or stdout).

Strict topics (modes, membership, grasps, capacities; coord_ros.peers.TopicSpeakers)
are ignored by design while a stranger publishes on them: there the flood tests that
a node keeps working with its input ignored, not the checks of each message.

    python -m coord_bringup.flood two_arm_transport --rate 10000 --out flood.json
"""

from __future__ import annotations

import argparse
import json
import signal
import struct
import sys
import time

from coord_bringup.bad_input import FUTURE_NS, ArmSeen, flood_plan
from coord_ros.cdr import JointStateDecoder
from coord_ros.config_files import load_resolved_scenario
from coord_ros.ros_io import CONTROL_QOS, NEWEST_QOS, topic

BACKLOG_S = 0.05  # a backlog longer than this is dropped: the flood never bursts to catch up


def _clock_ns(data: bytes) -> int:
    sec, nsec = struct.unpack_from("<iI", data, 4)
    return sec * 1_000_000_000 + nsec


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", help="scenario name or file (for its arms and effort topics)")
    ap.add_argument("--set", action="append", default=[], help="scenario override key=value")
    ap.add_argument("--rate", type=float, default=10000.0, help="messages/s in all (per topic with --per-topic)")
    ap.add_argument("--per-topic", action="store_true")
    ap.add_argument("--out", default=None, help="JSON summary file (default: stdout)")
    # Longer than the bridge's lockstep_wait_limit_s (5 s): a stall the flood causes is flooded through,
    # so the run shows what the stall costs (the nodes take the flood's joint and contact states for signs
    # of a live driver; a flood that stopped early would let their driver_lost_s, 3 s, end the run).
    ap.add_argument("--quiet-s", type=float, default=8.0, help="stop when /clock has been silent this long")
    ap.add_argument("--max-s", type=float, default=1800.0, help="stop after this long (wall time)")
    ap.add_argument("--start-timeout-s", type=float, default=300.0, help="give up when no run starts in this long")
    args = ap.parse_args(argv)
    scn = load_resolved_scenario(args.scenario, args.set)

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    stop = {"why": None}

    def on_signal(signum, _frame):
        stop["why"] = signal.Signals(signum).name

    rclpy.init(args=None, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = rclpy.create_node("flooder")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    clock = {"last_wall": None, "ns": None}

    def on_clock(data: bytes) -> None:
        ns = _clock_ns(data)
        if ns < FUTURE_NS:  # not our own flood's
            clock["last_wall"], clock["ns"] = time.monotonic(), ns

    node.create_subscription(Clock, "/clock", on_clock, NEWEST_QOS, raw=True)
    seen: dict[str, ArmSeen] = {}
    subs = {}
    for a in scn.arm_names:

        def on_js(data: bytes, a=a) -> None:
            if a not in seen:
                ns, _, names, q, _, _ = JointStateDecoder().decode(data)
                seen[a] = ArmSeen(list(names), q.tolist(), ns, scn.arms[a].hardware.command_topic)

        subs[a] = node.create_subscription(JointState, topic(a, "joint_states"), on_js, CONTROL_QOS, raw=True)
    t_wait = time.monotonic()
    while len(seen) < len(subs) and stop["why"] is None:
        ex.spin_once(timeout_sec=0.05)
        if time.monotonic() - t_wait > args.start_timeout_s:
            stop["why"] = "no run started"
    for s in subs.values():
        node.destroy_subscription(s)

    plan = flood_plan(seen) if len(seen) == len(subs) else []
    pubs = [node.create_publisher(t.msg_type, t.name, t.qos) for t in plan]
    # One entry per message in turn: each topic's messages cycle, topics interleaved.
    order = []
    longest = max((len(t.messages) for t in plan), default=0)
    for i in range(longest):
        for j, t in enumerate(plan):
            order.append((j, serialize_message(t.messages[i % len(t.messages)])))
    order = order * max(1, 60 // max(1, len(order)))
    sent = [0] * len(plan)
    sent_matched = [0] * len(plan)
    matched = [False] * len(plan)
    dropped = 0
    rate = args.rate * (len(plan) if args.per_topic else 1)
    t0 = time.monotonic()
    t_start = t0  # the schedule's origin (moved on when a backlog is dropped)
    n, i = 0, 0
    next_poll = t0
    window = (t0, 0)  # (wall time, messages sent) at the newest /clock seen: the flood while the run ran
    seen_clock = None
    while plan and stop["why"] is None:
        now = time.monotonic()
        if now >= next_poll:  # the /clock, who is matched; then the stop conditions
            for _ in range(4):
                ex.spin_once(timeout_sec=0)
            matched = [p.get_subscription_count() > 0 for p in pubs]
            next_poll = now + 0.02
            last = clock["last_wall"]
            if last is not None and last != seen_clock:
                seen_clock, window = last, (now, n)
            if last is not None and now - last > args.quiet_s:
                stop["why"] = "the run is over (/clock silent)"
            elif now - t0 > args.max_s:
                stop["why"] = "max_s"
        due = int((now - t_start) * rate) - n
        if due <= 0:
            time.sleep(min(0.002, max(0.0001, (n + 1) / rate - (now - t_start))))
            continue
        if due > rate * BACKLOG_S:  # behind: drop the backlog
            dropped += due - 1
            t_start += (due - 1) / rate
            due = 1
        for _ in range(min(due, 200)):
            j, data = order[i]
            i = (i + 1) % len(order)
            pubs[j].publish(data)
            sent[j] += 1
            sent_matched[j] += matched[j]
            n += 1
    wall = time.monotonic() - t0
    total = sum(sent)
    summary = {
        "target_rate_hz": args.rate,
        "per_topic": args.per_topic,
        "target_aggregate_hz": rate,
        "topics": len(plan),
        "wall_s": wall,
        "sent": total,
        "achieved_aggregate_hz": total / wall if wall > 0 else 0.0,
        "achieved_per_topic_hz": (total / wall / len(plan)) if wall > 0 and plan else 0.0,
        "sent_while_matched": sum(sent_matched),
        # while the run ran: from the first message to the newest /clock seen
        "run_window_s": window[0] - t0,
        "run_window_sent": window[1],
        "run_window_aggregate_hz": window[1] / (window[0] - t0) if window[0] > t0 else 0.0,
        "dropped_backlog": dropped,
        "last_clock_s": None if clock["ns"] is None else clock["ns"] * 1e-9,
        "stopped": stop["why"],
        "by_topic": {
            t.name: {"sent": sent[j], "sent_while_matched": sent_matched[j], "taken_by": t.taken_by}
            for j, t in enumerate(plan)
        },
    }
    text = json.dumps(summary, indent=2)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)
    else:
        print(text)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if plan else 3


if __name__ == "__main__":
    sys.exit(main())
