"""The real-time benchmark (scripts/bench.sh): writes out/bench/bench.json and
prints a table. Not part of the test suite: it measures this machine.

1. The floor: the graph's processes and control topics with the control maths and
   the physics replaced by nothing (coord_bringup.bench_floor), lockstep steps/s.
   And the other half, the maths without the messages: the nodes' cores called in one
   process as the direct runner wires them (coord_bringup.direct_run), the median time
   per step of the control (every arm module and the coordinator, states in, torques
   applied) and of the physics. Lockstep runs them one after the other, so a graph
   whose messages cost the floor's cannot step faster than 1 / (1 / floor + control +
   physics): `ratio_bound`, the best ratio to the floor these maths allow. With the
   control taken to nothing but the simulator's own work (its state reads, torque writes
   and step): `ratio_bound_simulator_alone`.
2. The graph in lockstep: the core loop alone (no recorder) and the full demo with
   its report: steps/s, and the ratio to the floor of the same run (the floor's
   processes are one per node). With 2 arms also composed: `controllers`, `driver`.
3. The graph in realtime at dt = 2 ms and 1 ms: achieved step rate, the age of the
   command applied (steps between the state it answers and the step it acts on:
   p50, p99, max, the fraction more than one step old), tracking RMS against lockstep
   at the same dt. One process per node, and composed (launch_graph.sh --compose):
   `controllers` (the coordinator and the arm modules in one process, as beside a real
   driver) and, with 2 arms, `driver` (the arm modules in the bridge's process).
4. CPU per step of each node, from its process CPU time: all of it (`cpu_us_per_step`), the
   part after start-up (`cpu_loop_us_per_step`: imports, models and the simulator excluded;
   a short run's total is mostly its start-up), and of that the main thread's (the Python
   callbacks and rclpy; the rest is the DDS threads').
5. Scaling: 2, 3 and 4 arms (two_arm_transport, three_arm_ring, four_arm_ring).
6. Multi-rate: coordinator.period_steps 1, 2, 4 at dt = 1 ms in realtime, one process
   per node and `controllers` composed.
7. Faults under load (issue 15; not in the default set, `--only flood,cpu_hog`), on
   two_arm_transport in lockstep after a quiet run of it:
   - `flood`: a flooder process (coord_bringup.flood) publishes bad messages
     (coord_bringup.bad_input) on every subscribed topic at `--flood-rates` messages/s
     in all (per topic with `--flood-per-topic`): the rate reached, missed steps,
     tracking against the quiet run, each node's per-topic rejections, and the time
     series against the quiet run's;
   - `cpu_hog`: `--hogs` busy-loop processes run beside the graph: its recorded time
     series (every topic of the bag but /diagnostics) against the quiet run's, bit for
     bit (coord_eval.series): the number of differing samples and the largest difference.
8. Driver profiles (issue 13; `--only drivers`): two_arm_transport in realtime at dt =
   1 ms behind `driver_profile` ideal, franka (1 kHz) and ur (500 Hz), one process per
   node and `controllers` composed: RMS and max error, saturation, RMS against ideal's.

    python -m coord_bringup.bench [--duration 4.0] [--out out/bench] [--only floor,lockstep,...] [--repeat N]

With `--repeat N` each realtime and multi-rate configuration runs N times: its row is the
median run by late commands, `repeats` in bench.json holds every run's figures, and a
table gives the spread.
    python -m coord_bringup.bench --only flood,cpu_hog [--flood-rates 10000,1000] [--hogs 2]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time

SCALING = {2: "two_arm_transport", 3: "three_arm_ring", 4: "four_arm_ring"}
ARMS = {2: ["left", "right"], 3: ["left", "right", "front"], 4: ["left", "right", "front", "back"]}
DEFAULT_PARTS = ("floor", "lockstep", "realtime", "scaling", "multirate")
# Not in the default set: faults under load (issue 15), two_arm_transport in lockstep; the
# driver profiles (issue 13).
PARTS = (*DEFAULT_PARTS, "flood", "cpu_hog", "drivers")
COMPOSITIONS = ("none", "controllers", "driver")  # launch_graph.sh --compose
HOG = "while True: pass"  # a busy loop: one core's worth of load per process


def repo_root() -> str:
    return os.environ.get("COORD_ROOT") or os.getcwd()


def _wait4(p: subprocess.Popen, timeout_s: float) -> float:
    """Wait for a child; returns its CPU seconds (user + system)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        pid, status, ru = os.wait4(p.pid, os.WNOHANG)
        if pid:
            p.returncode = os.waitstatus_to_exitcode(status)
            return ru.ru_utime + ru.ru_stime
        time.sleep(0.05)
    p.kill()
    raise TimeoutError(f"{p.args} did not finish within {timeout_s} s")


def floor(n_arms: int, steps: int) -> dict:
    """Item 1: the bare message loop."""
    arms = ARMS[n_arms]
    py = [sys.executable, "-m", "coord_bringup.bench_floor", "--arms", ",".join(arms), "--steps", str(steps)]
    procs = {"coordinator": subprocess.Popen([*py, "--role", "coordinator"], stdout=subprocess.PIPE, text=True)}
    for a in arms:
        procs[f"arm_{a}"] = subprocess.Popen([*py, "--role", "arm", "--arm", a], stdout=subprocess.PIPE, text=True)
    procs["bridge"] = subprocess.Popen([*py, "--role", "bridge"], stdout=subprocess.PIPE, text=True)
    cpu = {name: _wait4(p, 600) for name, p in procs.items()}
    outs = {name: json.loads(p.stdout.read().strip().splitlines()[-1]) for name, p in procs.items()}
    return {
        "arms": n_arms,
        "steps": steps,
        "steps_per_s": outs["bridge"]["steps_per_s"],
        "cpu_us_per_step": {k: 1e6 * v / steps for k, v in cpu.items()},
        # without the start-up (imports, node): the loop's own CPU, and its main thread's share
        "cpu_loop_us_per_step": {k: 1e6 * (v - outs[k]["cpu_startup_s"]) / steps for k, v in cpu.items()},
        "cpu_main_thread_loop_us_per_step": {
            k: 1e6 * (outs[k]["cpu_main_thread_s"] - outs[k]["cpu_startup_s"]) / steps for k in cpu
        },
    }


def maths_only(scenario: str, duration: float) -> dict:
    """Item 1, the other half: the control and the physics per step, without middleware."""
    from coord_bringup.direct_run import DirectGraph
    from coord_common.scenario_checks import load_checked_scenario

    g = DirectGraph(load_checked_scenario(scenario, []))
    steps = g.clock.steps_in(duration)
    try:
        for _ in range(steps):
            g.step()
    finally:
        g.close()
    control, physics, io = g.cycles.percentile_us(50), g.physics.percentile_us(50), g.sim_io.percentile_us(50)
    return {
        "scenario": os.path.basename(scenario),
        "steps": steps,
        "control_median_us": control,  # of it, the simulator's state reads and torque writes:
        "simulator_io_median_us": io,
        "physics_median_us": physics,
        "steps_per_s": 1e6 / (control + physics),  # the maths alone, one step after the other
        "simulator_steps_per_s": 1e6 / (io + physics),  # PyBullet's part alone: what the bridge must do
    }


def graph(
    scenario: str,
    sets: list[str],
    timing: str,
    record: bool,
    out_dir: str,
    allow_failure: bool = False,
    compose: str = "none",
) -> dict:
    """Items 2-4: one run of the multi-process graph through scripts/launch_graph.sh.
    `allow_failure`: a run that failed (exit 3: a node died) is measured as far as it
    got (`exit_code`, `failure`), not raised. `compose`: launch_graph.sh --compose."""
    stats = os.path.join(out_dir, "stats")
    os.makedirs(stats, exist_ok=True)
    cmd = ["bash", os.path.join(repo_root(), "scripts", "launch_graph.sh"), scenario, "--out", out_dir]
    cmd += ["--timing", timing] + [x for s in sets for x in ("--set", s)] + ([] if record else ["--no-record"])
    cmd += ["--compose", compose]
    env = {**os.environ, "COORD_STATS_DIR": stats}
    t0 = time.monotonic()
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800)
    if res.returncode not in (0, 1) and not (allow_failure and res.returncode == 3):
        # 1: the run worked, its verdict failed (recorded below)
        raise RuntimeError(f"{' '.join(cmd)} failed ({res.returncode}):\n{res.stderr[-2000:]}")
    sim_file = os.path.join(out_dir, "logs", "sim_bridge.json")  # summary_file, in the params file
    sim = {"steps": 0, "wall_time_s": float("nan"), "missed_steps": None}  # the bridge did not finish
    if os.path.exists(sim_file):
        with open(sim_file) as f:
            sim = json.load(f)
    steps = sim["steps"]
    cpu, loop, main, gc_pauses = {}, {}, {}, {}
    for f in os.listdir(stats):
        with open(os.path.join(stats, f)) as fh:
            s = json.load(fh)
        cpu[s["node"]] = 1e6 * s["cpu_s"] / max(steps, 1)
        gc_pauses[s["node"]] = s.get("gc_pauses")
        if s.get("cpu_startup_s") is not None:  # the node's CPU once built (models, simulator, imports excluded)
            loop[s["node"]] = 1e6 * (s["cpu_s"] - s["cpu_startup_s"]) / max(steps, 1)
            main[s["node"]] = 1e6 * (s["cpu_main_thread_s"] - s["cpu_startup_s"]) / max(steps, 1)
    r = {
        "scenario": os.path.basename(scenario),
        "timing": timing,
        "compose": compose,
        "record": record,
        "sets": sets,
        "steps": steps,
        "wall_time_s": sim["wall_time_s"],
        "steps_per_s": steps / sim["wall_time_s"] if steps else None,
        "exit_code": res.returncode,
        "launch_wall_s": time.monotonic() - t0,
        "missed_steps": sim["missed_steps"],
        "out": out_dir,
        "command_age_steps": sim.get("command_age_steps"),
        "cpu_us_per_step": cpu,
        "cpu_loop_us_per_step": loop,
        "cpu_main_thread_loop_us_per_step": main,
        "gc_pauses": gc_pauses,  # per process: collections per generation, their total and longest (s)
    }
    if res.returncode == 3:
        r["failure"] = [ln for ln in (res.stdout + res.stderr).splitlines() if "FAILED" in ln or "[launch]" in ln][-3:]
    report = os.path.join(out_dir, "report.json")
    if record and os.path.exists(report):
        with open(report) as f:
            rep = json.load(f)
        r.update(
            rms_position_error_m=rep["rms_position_error_m"],
            max_position_error_m=rep["max_position_error_m"],
            rms_orientation_error_rad=rep["rms_orientation_error_rad"],
            torque_saturation_fraction=rep["torque_saturation_fraction"],
            real_time_factor=rep["real_time_factor"],
            verdict_passed=rep.get("verdict", {}).get("passed"),
            rejected_commands=rep.get("rejected_commands"),
            steps_evaluated=rep.get("steps"),
        )
    return r


def _compared(bag_a: str, bag_b: str) -> dict:
    """Two runs' bags bit for bit (coord_eval.series): every topic but /diagnostics (wall-time figures)."""
    from coord_eval.series import compare_bags
    from coord_ros.bag import bag_topics

    if not (os.path.isdir(bag_a) and os.path.isdir(bag_b)):
        return {"differing": None, "max_abs_diff": None, "note": "a bag is missing"}
    topics = sorted((set(bag_topics(bag_a)) | set(bag_topics(bag_b))) - {"/diagnostics"})
    return compare_bags(bag_a, bag_b, topics)


def _stop(p: subprocess.Popen, wait_s: float) -> None:
    """Let a child of ours finish for `wait_s`, then SIGINT it, then kill it."""
    for sig, t in ((None, wait_s), (signal.SIGINT, 10.0), (signal.SIGKILL, 5.0)):
        if sig is not None and p.poll() is None:
            p.send_signal(sig)
        try:
            p.wait(timeout=t)
            return
        except subprocess.TimeoutExpired:
            continue


def flood_run(scenario: str, sets: list[str], rate: float, per_topic: bool, out_dir: str, clean: dict) -> dict:
    """A lockstep run with a flooder (coord_bringup.flood) publishing bad messages on every
    subscribed topic at `rate` (in all, or per topic): the run's figures against a clean one."""
    from coord_eval.series import last_rejections

    os.makedirs(out_dir, exist_ok=True)
    summary = os.path.join(out_dir, "flooder.json")
    cmd = [sys.executable, "-m", "coord_bringup.flood", scenario, "--rate", f"{rate:g}", "--out", summary]
    cmd += [x for s in sets for x in ("--set", s)] + (["--per-topic"] if per_topic else [])
    with open(os.path.join(out_dir, "flooder.log"), "w") as log:
        flooder = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        try:
            r = graph(scenario, sets, "lockstep", True, out_dir, allow_failure=True)
        finally:
            _stop(flooder, 15.0)
    if os.path.exists(summary):
        with open(summary) as f:
            r["flooder"] = json.load(f)
    bag = os.path.join(out_dir, "bag")
    r["rejected_by_node"] = last_rejections(bag) if os.path.isdir(bag) else None
    for k in ("rms_position_error", "max_position_error"):
        if r.get(f"{k}_m") is not None and clean.get(f"{k}_m"):
            r[f"{k}_ratio_to_clean"] = r[f"{k}_m"] / clean[f"{k}_m"]
    r["series_vs_clean"] = _compared(os.path.join(clean["out"], "bag"), bag)
    r["strict_topics"] = (
        "modes, membership, grasps, capacities: a stranger's messages are ignored by design while it "
        "publishes (coord_ros.peers.TopicSpeakers), and so are the owner's"
    )
    return r


def cpu_hog_run(scenario: str, sets: list[str], hogs: int, out_dir: str, quiet: dict) -> dict:
    """A lockstep run with `hogs` busy-loop processes running: its bag against a quiet run's."""
    procs = [subprocess.Popen([sys.executable, "-c", HOG]) for _ in range(hogs)]
    try:
        r = graph(scenario, sets, "lockstep", True, out_dir, allow_failure=True)
    finally:
        for p in procs:
            p.kill()
            p.wait()
    r["hogs"] = hogs
    r["series_vs_quiet"] = _compared(os.path.join(quiet["out"], "bag"), os.path.join(out_dir, "bag"))
    return r


def repeated(n: int, scenario: str, sets: list[str], out_dir: str, compose: str) -> dict:
    """A realtime graph run n times: the median run by the fraction of late commands (its worst
    arm), with every run's figures in `repeats` (the realtime figures move from run to run)."""
    if n == 1:
        return graph(scenario, sets, "realtime", True, out_dir, compose=compose)
    runs = [graph(scenario, sets, "realtime", True, f"{out_dir}_{i}", compose=compose) for i in range(n)]
    late = [_ages(r)[3] for r in runs]
    order = sorted(range(n), key=lambda i: late[i] if late[i] is not None else float("inf"))
    median = dict(runs[order[(n - 1) // 2]])
    median["repeats"] = [
        {
            "older_than_one_step_fraction": late[i],
            "steps_per_s": r.get("steps_per_s"),
            "rms_position_error_m": r.get("rms_position_error_m"),
        }
        for i, r in enumerate(runs)
    ]
    return median


def _ages(r: dict) -> tuple:
    a = r.get("command_age_steps") or {}
    if not a:
        return (None, None, None, None)
    worst = max(a.values(), key=lambda x: x["older_than_one_step_fraction"] or 0.0)
    return worst["age_p50"], worst["age_p99"], worst["age_max"], worst["older_than_one_step_fraction"]


def _faults_table(result: dict) -> None:
    """The flood and CPU-hog runs against the quiet one (issue 15)."""
    if not (result.get("flood") or result.get("cpu_hog")):
        return
    quiet = result.get("quiet", {}).get("2_arms", {})
    print("\nfaults under load (two_arm_transport, lockstep, multi-process)")
    head = ("run", "exit", "steps", "missed", "RMS mm", "max mm", "RMS x", "max x", "flood Hz", "differing")
    print("{:24s} {:>4s} {:>6s} {:>6s} {:>8s} {:>8s} {:>6s} {:>6s} {:>9s} {:>10s}".format(*head))

    def f(x, fmt):
        return (fmt % x) if x is not None else "-".rjust(len(fmt % 0))

    runs = [("quiet", quiet)] + [(f"cpu_hog {k}", r) for k, r in result.get("cpu_hog", {}).items()]
    runs += [(f"flood {k}", r) for k, r in result.get("flood", {}).items()]
    for name, r in runs:
        rms, mx = r.get("rms_position_error_m"), r.get("max_position_error_m")
        fl = (r.get("flooder") or {}).get("run_window_aggregate_hz")
        cmp = r.get("series_vs_quiet") or r.get("series_vs_clean") or {}
        print(
            f"{name:24s} {f(r.get('exit_code'), '%4d')} {f(r.get('steps_evaluated', r.get('steps')), '%6d')} "
            f"{f(r.get('missed_steps'), '%6d')} {f(rms and rms * 1e3, '%8.4f')} {f(mx and mx * 1e3, '%8.4f')} "
            f"{f(r.get('rms_position_error_ratio_to_clean'), '%6.2f')} "
            f"{f(r.get('max_position_error_ratio_to_clean'), '%6.2f')} {f(fl, '%9.0f')} "
            f"{f(cmp.get('differing'), '%10d')}"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=4.0, help="simulated seconds per graph run")
    ap.add_argument("--floor-steps", type=int, default=3000)
    ap.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="realtime and multi-rate: runs of each configuration (the table shows the median run by late "
        "commands, and the spread over all)",
    )
    ap.add_argument("--out", default=os.path.join("out", "bench"))
    ap.add_argument(
        "--only",
        default=",".join(DEFAULT_PARTS),
        help=f"comma-separated subset of {', '.join(PARTS)} (default {','.join(DEFAULT_PARTS)})",
    )
    ap.add_argument("--flood-rates", default="10000", help="flood: messages/s, comma-separated, one run each")
    ap.add_argument("--flood-per-topic", action="store_true", help="flood: the rates are per topic, not in all")
    ap.add_argument("--hogs", type=int, default=2, help="cpu_hog: busy-loop processes")
    args = ap.parse_args(argv)
    parts = set(args.only.split(","))
    if parts - set(PARTS):
        print(f"error: --only takes {', '.join(PARTS)}", file=sys.stderr)
        return 2
    if args.repeat < 1:
        print("error: --repeat must be at least 1", file=sys.stderr)
        return 2
    if "scaling" in parts and not parts & {"floor", "lockstep", "realtime"}:  # it only adds 3 and 4 arms to those
        print("error: --only scaling runs nothing alone: add floor, lockstep or realtime", file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    scn_dir = os.path.join(repo_root(), "config", "scenarios")
    dur = f"duration={args.duration}"
    result: dict = {
        "machine": {
            "cpus": os.cpu_count(),
            "platform": platform.platform(),
            "python": platform.python_version(),
            "load_average_at_start": os.getloadavg(),
        },
        "duration_s": args.duration,
    }
    rows = []

    def note(section, name, r):
        result.setdefault(section, {})[name] = r
        with open(os.path.join(args.out, "bench.json"), "w") as f:
            json.dump(result, f, indent=2)
        p50, p99, mx, frac = _ages(r)
        rows.append((section, name, r.get("steps_per_s"), r.get("rms_position_error_m"), p50, p99, mx, frac))
        print(f"[bench] {section} {name}: {r.get('steps_per_s') or 0:.0f} steps/s", file=sys.stderr, flush=True)

    tmp = tempfile.mkdtemp(prefix="bench-", dir=args.out)
    ks = (2, 3, 4) if "scaling" in parts else (2,)
    if "floor" in parts or "lockstep" in parts:
        for k in ks:
            fl = floor(k, args.floor_steps)
            note("floor", f"{k}_arms", fl)
            m = maths_only(os.path.join(scn_dir, f"{SCALING[k]}.yaml"), args.duration)
            m["ratio_bound"] = 1.0 / (1.0 + fl["steps_per_s"] / m["steps_per_s"])  # floor / (floor + maths)
            # With no control at all: the floor's messages and the simulator's own work per step.
            m["ratio_bound_simulator_alone"] = 1.0 / (1.0 + fl["steps_per_s"] / m["simulator_steps_per_s"])
            note("maths_only", f"{k}_arms", m)
    if "lockstep" in parts:
        for k in ks:
            scn = os.path.join(scn_dir, f"{SCALING[k]}.yaml")
            floor_sps = result["floor"][f"{k}_arms"]["steps_per_s"]
            for compose in COMPOSITIONS if k == 2 else COMPOSITIONS[:1]:
                tag = "" if compose == "none" else f"_{compose}"
                core = graph(scn, [dur], "lockstep", False, os.path.join(tmp, f"lock_core_{k}{tag}"), compose=compose)
                core["ratio_to_floor"] = core["steps_per_s"] / floor_sps
                note("lockstep_core", f"{k}_arms{tag}", core)
                full = graph(scn, [dur], "lockstep", True, os.path.join(tmp, f"lock_full_{k}{tag}"), compose=compose)
                full["ratio_to_floor"] = full["steps_per_s"] / floor_sps
                note("lockstep_full", f"{k}_arms{tag}", full)
    if "realtime" in parts:
        for k in ks:
            scn = os.path.join(scn_dir, f"{SCALING[k]}.yaml")
            # The lockstep figure at each dt, for the realtime runs' RMS ratio.
            locks = {0.001: result.get("lockstep_full", {}).get(f"{k}_arms")}
            lock2 = graph(scn, [dur, "dt=0.002"], "lockstep", True, os.path.join(tmp, f"lock_full_{k}_2ms"))
            note("lockstep_full", f"{k}_arms_dt_2ms", lock2)
            locks[0.002] = lock2
            for compose in COMPOSITIONS if k == 2 else COMPOSITIONS[:2]:
                for dt in (0.002, 0.001):
                    out = os.path.join(tmp, f"rt_{k}_{dt}_{compose}")
                    r = repeated(args.repeat, scn, [dur, f"dt={dt}"], out, compose)
                    lock = locks.get(dt)
                    if lock and lock.get("rms_position_error_m") and r.get("rms_position_error_m") is not None:
                        r["rms_ratio_to_lockstep"] = r["rms_position_error_m"] / lock["rms_position_error_m"]
                    tag = "" if compose == "none" else f"_{compose}"
                    note("realtime", f"{k}_arms_dt_{dt * 1e3:g}ms{tag}", r)
    if "multirate" in parts:
        scn = os.path.join(scn_dir, f"{SCALING[2]}.yaml")
        for compose in COMPOSITIONS[:2]:
            for n in (1, 2, 4):
                sets = [dur, f"coordinator.period_steps={n}"]
                out = os.path.join(tmp, f"mr_{n}_{compose}")
                r = repeated(args.repeat, scn, sets, out, compose)
                note("multirate_dt_1ms", f"period_{n}" + ("" if compose == "none" else f"_{compose}"), r)
    if "drivers" in parts:  # issue 13: each profile at its rate, against ideal's
        scn = os.path.join(scn_dir, f"{SCALING[2]}.yaml")
        for compose in COMPOSITIONS[:2]:
            ideal = None
            for profile in ("ideal", "franka", "ur"):
                sets = [dur, f"driver_profile={profile}"]
                out = os.path.join(tmp, f"drv_{profile}_{compose}")
                r = graph(scn, sets, "realtime", True, out, allow_failure=True, compose=compose)
                ideal = r if profile == "ideal" else ideal
                if ideal and ideal.get("rms_position_error_m") and r.get("rms_position_error_m") is not None:
                    r["rms_ratio_to_ideal"] = r["rms_position_error_m"] / ideal["rms_position_error_m"]
                note("drivers_dt_1ms", profile + ("" if compose == "none" else f"_{compose}"), r)
    if "flood" in parts or "cpu_hog" in parts:  # issue 15: two_arm_transport in lockstep, quiet, then loaded
        scn = os.path.join(scn_dir, f"{SCALING[2]}.yaml")
        quiet = graph(scn, [dur], "lockstep", True, os.path.join(tmp, "quiet"))
        note("quiet", "2_arms", quiet)
        if "cpu_hog" in parts:
            r = cpu_hog_run(scn, [dur], args.hogs, os.path.join(tmp, "cpu_hog"), quiet)
            note("cpu_hog", f"{args.hogs}_busy_loops", r)
        if "flood" in parts:
            for rate in (float(x) for x in args.flood_rates.split(",")):
                name = f"{rate:g}_hz" + ("_per_topic" if args.flood_per_topic else "")
                r = flood_run(scn, [dur], rate, args.flood_per_topic, os.path.join(tmp, f"flood_{name}"), quiet)
                note("flood", name, r)
    print(f"\nbench ({os.cpu_count()} cores; {args.duration:g} s simulated per graph run)")
    head = ("section", "run", "steps/s", "RMS mm", "age p50", "p99", "max", ">1 step")
    print("{:18s} {:22s} {:>8s} {:>8s} {:>8s} {:>5s} {:>5s} {:>8s}".format(*head))
    for sec, name, sps, rms, p50, p99, mx, frac in rows:
        f = lambda x, fmt: (fmt % x) if x is not None else "-"  # noqa: E731
        print(
            f"{sec:18s} {name:22s} {f(sps, '%8.0f'):>8s} {f(rms * 1e3 if rms is not None else None, '%8.4f'):>8s} "
            f"{f(p50, '%8.0f'):>8s} {f(p99, '%5.0f'):>5s} {f(mx, '%5d'):>5s} {f(frac, '%8.4f'):>8s}"
        )
    spread = [
        (sec, name, [x["older_than_one_step_fraction"] for x in r["repeats"]])
        for sec, runs in result.items()
        if isinstance(runs, dict)
        for name, r in runs.items()
        if isinstance(r, dict) and r.get("repeats")
    ]
    if spread:
        print("\nrealtime over repeated runs: commands > 1 step old, worst arm, each run (min / median / max)")
        for sec, name, fractions in spread:
            fr = sorted(x for x in fractions if x is not None)
            if not fr:
                continue
            cells = " ".join(f"{x:.4f}" for x in fr)
            print(f"{sec:18s} {name:22s} {cells}   ({fr[0]:.4f} / {fr[(len(fr) - 1) // 2]:.4f} / {fr[-1]:.4f})")
    if result.get("lockstep_core"):
        # The bound holds for one process per node, as the floor runs; a composed graph crosses
        # fewer processes per step than the floor does.
        print("\nlockstep core loop, ratio to the floor (one process per node: at best floor / (floor + maths))")
        for name, r in result["lockstep_core"].items():
            m = result.get("maths_only", {}).get(name)
            bound = (
                f"at best {m['ratio_bound']:.2f}; with no control at all, PyBullet's part alone: "
                f"{m['ratio_bound_simulator_alone']:.2f}"
                if m
                else "composed: fewer crossings than the floor's"
            )
            print(f"{'lockstep_core':18s} {name:22s} {r['ratio_to_floor']:8.2f}   {bound}")
    print("\nCPU per step, us (all / after start-up / its main thread)")
    for sec, runs in result.items():
        if not isinstance(runs, dict):
            continue
        for name, r in runs.items():
            if not isinstance(r, dict) or "cpu_us_per_step" not in r:
                continue
            loop, main = r.get("cpu_loop_us_per_step", {}), r.get("cpu_main_thread_loop_us_per_step", {})
            cells = [
                f"{k} {v:.0f}/{loop.get(k, float('nan')):.0f}/{main.get(k, float('nan')):.0f}"
                for k, v in sorted(r["cpu_us_per_step"].items())
            ]
            print(f"{sec:18s} {name:10s} " + ", ".join(cells))
    _faults_table(result)
    print(f"\nwritten: {os.path.join(args.out, 'bench.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
