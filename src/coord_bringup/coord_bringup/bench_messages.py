"""Which standard message type is cheapest for one hop of the control path?

Two processes ping-pong a message over DDS (reliable, volatile, as the control
topics): the ping side publishes, the echo side takes it and publishes it back.
Per round trip that is two sends and two receives; the CPU time of both
processes over the round trips gives the cost per message event.

    python -m coord_bringup.bench_messages [--n 3000] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

CANDIDATES = {
    # name: (module, type, what it would carry)
    "Float64MultiArray": ("std_msgs.msg", "Float64MultiArray", "12 floats, no header (the floor)"),
    "JointState": ("sensor_msgs.msg", "JointState", "header, 13 names, 13 positions"),
    "JointState_unnamed": ("sensor_msgs.msg", "JointState", "header, 13 positions, no names"),
    "JointState_raw": ("sensor_msgs.msg", "JointState", "the same JointState as serialized bytes (raw=True)"),
    "MultiDOFJointState": ("sensor_msgs.msg", "MultiDOFJointState", "header, 1 name, transform, twist"),
    "Odometry": ("nav_msgs.msg", "Odometry", "header, pose and twist with covariances"),
    "AccelStamped": ("geometry_msgs.msg", "AccelStamped", "header, 6 floats (one of a pair)"),
}


def _make(name: str):
    import importlib

    mod, typ, _ = CANDIDATES[name]
    cls = getattr(importlib.import_module(mod), typ)
    msg = cls()
    if name == "Float64MultiArray":
        msg.data = [0.1] * 12
    elif name == "JointState":
        msg.name = [f"v{i}" for i in range(13)]
        msg.position = [0.1] * 13
    elif name == "JointState_unnamed":
        msg.position = [0.1] * 13
    elif name == "JointState_raw":
        from rclpy.serialization import serialize_message

        msg.name = [f"v{i}" for i in range(13)]
        msg.position = [0.1] * 13
        msg = serialize_message(msg)
    elif name == "MultiDOFJointState":
        from geometry_msgs.msg import Transform, Twist

        msg.joint_names = ["tool"]
        msg.transforms = [Transform()]
        msg.twist = [Twist()]
    return cls, msg


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _run(role: str, name: str, n: int) -> dict:
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from coord_ros.node_main import make_executor

    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=200,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )
    rclpy.init()
    node = rclpy.create_node(f"bench_{role}")
    cls, msg = _make(name)
    out_topic, in_topic = ("ping", "pong") if role == "ping" else ("pong", "ping")
    pub = node.create_publisher(cls, f"/bench/{out_topic}", qos)
    got = [0]

    def on_msg(m):
        got[0] += 1
        if role == "echo":
            pub.publish(m)

    node.create_subscription(cls, f"/bench/{in_topic}", on_msg, qos, raw=name.endswith("_raw"))
    ex = make_executor()
    ex.add_node(node)
    deadline = time.monotonic() + 20.0
    while (pub.get_subscription_count() < 1 or node.count_publishers(f"/bench/{in_topic}") < 1) and (
        time.monotonic() < deadline
    ):
        ex.spin_once(timeout_sec=0.05)
    time.sleep(0.3)
    result = {}
    if role == "ping":
        for _ in range(200):  # warm-up
            pub.publish(msg)
            target = got[0] + 1
            while got[0] < target:
                ex.spin_once(timeout_sec=1.0)
        got[0] = 0
        c0, t0 = _cpu_s(), time.perf_counter()
        for i in range(n):
            pub.publish(msg)
            while got[0] <= i:
                ex.spin_once(timeout_sec=1.0)
        wall = time.perf_counter() - t0
        result = {"round_trips_per_s": n / wall, "ping_cpu_s": _cpu_s() - c0}
        pub.publish(msg)  # tells the echo side to stop below
    else:
        c0 = None
        while got[0] < n + 201:
            ex.spin_once(timeout_sec=5.0)
            if got[0] == 200 and c0 is None:
                c0 = _cpu_s()
        result = {"echo_cpu_s": _cpu_s() - (c0 or 0.0)}
    node.destroy_node()
    rclpy.shutdown()
    return result


def measure(name: str, n: int) -> dict:
    echo = subprocess.Popen(
        [sys.executable, "-m", "coord_bringup.bench_messages", "--role", "echo", "--type", name, "--n", str(n)],
        stdout=subprocess.PIPE,
        text=True,
    )
    ping = _run("ping", name, n)
    out, _ = echo.communicate(timeout=120)
    ping.update(json.loads(out.strip().splitlines()[-1]))
    events = 4 * n  # per round trip: two sends, two receives
    ping["cpu_us_per_message_event"] = 1e6 * (ping["ping_cpu_s"] + ping["echo_cpu_s"]) / events
    ping["carries"] = CANDIDATES[name][2]
    return ping


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=3000)
    ap.add_argument("--json", default=None)
    ap.add_argument("--role", choices=("ping", "echo"), default=None, help=argparse.SUPPRESS)
    ap.add_argument("--type", choices=tuple(CANDIDATES), default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.role == "echo":
        print(json.dumps(_run("echo", args.type, args.n)))
        return 0
    results = {}
    for name in CANDIDATES:
        results[name] = r = measure(name, args.n)
        print(
            f"{name:20s} {r['round_trips_per_s']:7.0f} round trips/s  "
            f"{r['cpu_us_per_message_event']:6.1f} us CPU per message sent or received  ({r['carries']})",
            file=sys.stderr,
        )
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
