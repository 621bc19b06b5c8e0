"""The benchmark's floor: the graph's processes and control topics with the control
maths (and the physics) replaced by nothing.

Each role is its own process, with the nodes' topic names, message types and
sizes, QoS, executor and spin loop, the same CDR bytes (raw publish and take, as the
nodes do), and the same lockstep shape: the bridge
publishes each arm's joint state, each arm module answers with a contact state
and, once the coordinator's command for the previous step has come, an effort
command; the coordinator answers a complete set of contact states with one
command per arm; the bridge steps when every arm's command is in.

    python -m coord_bringup.bench_floor --role bridge --arms left,right --steps 3000
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from coord_ros.cdr import JointStateDecoder, JointStateEncoder, encode_float64_array
from coord_ros.node_main import make_executor
from coord_ros.ros_io import COMMAND, CONTROL_QOS, command_encoder, contact_state_encoder, topic

N_JOINTS = 7
DT_NS = 1_000_000


def _spin(ex, until, timeout_s=60.0):
    end = time.monotonic() + timeout_s
    while not until() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    return until()


def bridge(node, ex, arms: list[str], steps: int) -> dict:
    pubs = {a: node.create_publisher(JointState, topic(a, "joint_states"), CONTROL_QOS) for a in arms}
    got: set[str] = set()
    subs = {}
    for a in arms:
        subs[a] = node.create_subscription(
            Float64MultiArray,
            topic(a, "effort_controller/commands"),
            lambda m, a=a: got.add(a),
            CONTROL_QOS,
            raw=True,
        )
    n = N_JOINTS
    enc = {a: JointStateEncoder("", [f"{a}_joint_{i}" for i in range(n)], n, n, n) for a in arms}
    q = [0.1] * N_JOINTS
    _spin(ex, lambda: all(s.get_publisher_count() and pubs[a].get_subscription_count() for a, s in subs.items()))
    time.sleep(1.0)

    def publish(k):
        for a in arms:
            pubs[a].publish(enc[a].encode(k * DT_NS, q, q, q))

    t0 = time.perf_counter()
    for k in range(steps):
        got.clear()
        publish(k)
        while len(got) < len(arms):
            ex.spin_once(timeout_sec=1.0)
    wall = time.perf_counter() - t0
    publish(steps)  # tells the others to stop
    # Until every arm has left: a writer destroyed at once may take the stop with it (an arm
    # then waited out its 600 s, seen here).
    _spin(ex, lambda: all(p.get_subscription_count() == 0 for p in pubs.values()), timeout_s=10.0)
    return {"steps": steps, "wall_time_s": wall, "steps_per_s": steps / wall}


def arm(node, ex, name: str, steps: int) -> dict:
    contact_pub = node.create_publisher(JointState, topic(name, "contact_state"), CONTROL_QOS)
    effort_pub = node.create_publisher(Float64MultiArray, topic(name, "effort_controller/commands"), CONTROL_QOS)
    contact, values = contact_state_encoder(), [0.0] * 6 + [1.0] + [0.0] * 6
    effort = encode_float64_array([0.0] * N_JOINTS)
    js_dec, cmd_dec = JointStateDecoder(), JointStateDecoder()
    state = {"pending": None, "commands": set(), "states": 0}

    def answer():
        ns = state["pending"]
        want = ns - DT_NS if ns else 0
        if ns is not None and want in state["commands"]:
            effort_pub.publish(effort)
            state["pending"] = None

    def on_state(data):
        ns = js_dec.decode(data)[0]
        contact_pub.publish(contact.encode(ns, values))
        state["pending"] = ns
        state["states"] += 1
        answer()

    def on_command(data):
        state["commands"].add(cmd_dec.decode(data)[0])
        answer()

    node.create_subscription(JointState, topic(name, "joint_states"), on_state, CONTROL_QOS, raw=True)
    node.create_subscription(JointState, topic(name, "command"), on_command, CONTROL_QOS, raw=True)
    _spin(ex, lambda: state["states"] > steps, timeout_s=600.0)
    return {"states": state["states"]}


def coordinator(node, ex, arms: list[str], steps: int) -> dict:
    pubs = {a: node.create_publisher(JointState, topic(a, "command"), CONTROL_QOS) for a in arms}
    cmd, zeros = command_encoder(), [0.0] * len(COMMAND)
    decoders = {a: JointStateDecoder() for a in arms}
    pending: dict[int, set[str]] = {}
    done = [0]

    def on_contact(a, data):
        ns = decoders[a].decode(data)[0]
        pending.setdefault(ns, set()).add(a)
        if len(pending[ns]) == len(arms):
            del pending[ns]
            for b in arms:
                pubs[b].publish(cmd.encode(ns, zeros))
            done[0] += 1

    for a in arms:
        node.create_subscription(
            JointState, topic(a, "contact_state"), lambda m, a=a: on_contact(a, m), CONTROL_QOS, raw=True
        )
    _spin(ex, lambda: done[0] > steps, timeout_s=600.0)
    return {"steps": done[0]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--role", choices=("bridge", "arm", "coordinator"), required=True)
    ap.add_argument("--arms", required=True, help="comma-separated arm names")
    ap.add_argument("--arm", default=None, help="this arm module's arm")
    ap.add_argument("--steps", type=int, default=3000)
    args = ap.parse_args(argv)
    arms = args.arms.split(",")
    rclpy.init()
    node = rclpy.create_node(f"floor_{args.role}" + (f"_{args.arm}" if args.arm else ""))
    ex = make_executor()
    ex.add_node(node)
    startup = time.process_time()  # CPU before the loop (imports, rclpy, the node)
    try:
        if args.role == "bridge":
            out = bridge(node, ex, arms, args.steps)
        elif args.role == "arm":
            out = arm(node, ex, args.arm, args.steps)
        else:
            out = coordinator(node, ex, arms, args.steps)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    print(json.dumps({**out, "cpu_startup_s": startup, "cpu_main_thread_s": time.thread_time()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
