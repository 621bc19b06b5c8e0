#!/usr/bin/env bash
# Start a scenario's node graph, one process per node, and stop it cleanly.
#   scripts/launch_graph.sh SCENARIO [--out DIR] [--set key=value ...] [--timing lockstep|realtime] [--no-record]
#                           [--use-sim-time] [--namespace /cell1]
# Uses `ros2 run` where the ros2 CLI exists, else the same installed executables
# (install/lib/<pkg>/<exe>); each node in a process group of its own, stopped on
# exit or Ctrl-C with SIGINT, then SIGTERM, then SIGKILL to the whole group. It returns
# when the bridge has run the scenario and every node has stopped; then (unless
# --no-record) it merges the nodes' recordings into DIR/bag/ and writes the report
# from it (coord_eval.evaluate), which ends with a one-line verdict. A node that exits
# before the bridge has finished (at start-up or later) fails the run at once: its name
# and its log's last lines on stderr, the other nodes stopped. Node logs: DIR/logs/.
# --namespace runs every node in a cell namespace (/clock remapped into it), so that two
# cells share one domain.
# Exit codes: 0 the run passed its verdict; 1 a verdict bound was exceeded; 2 a
# malformed scenario or command line (nothing started); 3 the run failed (a node died
# or did not start, or no report was written); 130/143 interrupted (SIGINT/SIGTERM).
set -euo pipefail
scenario="${1:?usage: launch_graph.sh SCENARIO [--out DIR] [--set key=value ...] [--timing MODE] [--no-record] [--use-sim-time] [--namespace NS]}"
shift
# A file relative to the caller's folder stays that file after the cd below; anything
# else is an installed scenario's name, resolved through the ament index by `graph plan`.
[ -e "$scenario" ] && scenario="$(realpath -- "$scenario")"
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
coord_bootstrap
cd "$COORD_ROOT"
out="" timing="lockstep" record=1 sets=() simtime=() namespace=""
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    --timing) timing="$2"; shift 2 ;;
    --no-record) record=0; shift ;;
    --use-sim-time) simtime=(--use-sim-time); shift ;;
    --namespace) namespace="$2"; shift 2 ;;
    *) echo "launch_graph.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
norec=() outarg=()
[ "$record" = 1 ] || norec=(--no-record)
[ -n "$out" ] && outarg=(--out "$out")
# One validation of the scenario: a bad one stops here with a one-line error (exit 2).
plan="$(python -m coord_bringup.graph plan "$scenario" "${outarg[@]}" --timing "$timing" "${norec[@]}" \
  "${simtime[@]}" --namespace "$namespace" "${sets[@]}")" \
  || exit 2
name="" params="" schedule="no" arms=() nsargs=()
while IFS='=' read -r key value; do
  case "$key" in
    name) name="$value" ;;
    out) out="$value" ;;
    params) params="$value" ;;
    arms) read -r -a arms <<<"$value" ;;
    schedule) schedule="$value" ;;
    ros_args) read -r -a nsargs <<<"$value" ;;
  esac
done <<<"$plan"
mkdir -p "$out/logs"

# Each node runs in a session and process group of its own (setsid, which execs in
# place: the PID is the group's), so a stop reaches everything in it: `ros2 run`'s
# Python wrapper and the node it runs. The wrapper ignores SIGINT when started in the
# background and dies alone on SIGTERM/SIGKILL, which orphaned the nodes before.
pids=() names=()
run_node() {  # run_node LOGNAME PKG EXE [ros args...]
  local node="$1" log="$out/logs/$1.log" pkg="$2" exe="$3"; shift 3
  if command -v ros2 >/dev/null 2>&1; then
    setsid ros2 run "$pkg" "$exe" --ros-args --params-file "$params" "${nsargs[@]}" "$@" >"$log" 2>&1 &
  else
    setsid "$COORD_ROOT/install/lib/$pkg/$exe" --ros-args --params-file "$params" "${nsargs[@]}" "$@" >"$log" 2>&1 &
  fi
  pids+=($!) names+=("$node")
}

node_of() {  # node_of PID: its log name
  local i
  for i in "${!pids[@]}"; do [ "${pids[$i]}" = "$1" ] && { echo "${names[$i]}"; return 0; }; done
  echo "pid $1"
}

groups_alive() {
  local p
  for p in "${pids[@]}"; do kill -0 -- "-$p" 2>/dev/null && return 0; done
  return 1
}

signal_groups() {  # signal_groups SIGNAL SECONDS: signal every node's group, wait for them to end
  local p
  for p in "${pids[@]}"; do kill "-$1" -- "-$p" 2>/dev/null || true; done
  for _ in $(seq "$(( $2 * 10 ))"); do groups_alive || return 0; sleep 0.1; done
  return 1
}

progress_pid=""
stop_all() {
  trap '' INT TERM  # a second Ctrl-C must not cut the clean stop short
  if [ -n "$progress_pid" ]; then pkill -P $$ -f "tail -n \+1 -f $out/logs" 2>/dev/null || true; fi
  [ "${#pids[@]}" -gt 0 ] || return 0
  groups_alive || return 0
  # SIGINT as a terminal's Ctrl-C: rclpy shuts down cleanly; then SIGTERM; then SIGKILL.
  signal_groups INT 5 && return 0
  echo "[launch] nodes still running 5 s after SIGINT: SIGTERM" >&2
  signal_groups TERM 2 && return 0
  echo "[launch] nodes still running after SIGTERM: SIGKILL" >&2
  signal_groups KILL 2 || true
}
trap stop_all EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# A recording is one run's: never merge another's parts, nor leave another's report.
rm -rf "$out/recording" "$out/bag" "$out/report.json"
run_node coordinator coord_coordinator coordinator
for a in "${arms[@]}"; do run_node "arm_$a" coord_arm_module arm_module -r "__node:=arm_module_$a"; done
[ "$schedule" = yes ] && run_node sequencer coord_bringup sequencer
run_node sim_bridge coord_sim_bridge sim_bridge -p "summary_file:=$out/logs/sim_bridge.json"
bridge_pid="${pids[-1]}"
echo "[launch] $name: ${#pids[@]} processes (domain $ROS_DOMAIN_ID${namespace:+, namespace $namespace}, $timing); logs in $out/logs" >&2

# Progress: the bridge logs every tenth of the run.
tail -n +1 -f "$out/logs/sim_bridge.log" --pid="$bridge_pid" 2>/dev/null \
  | grep --line-buffered -E "t = |done|ERROR|FATAL" | sed -u 's/^/[sim_bridge] /' >&2 &
progress_pid=$!
# Wait for the bridge to run the scenario, or for the first node to exit before it
# does (wait -n: no polling). A node that dies would leave the others waiting for it
# forever (the bridge steps on without its commands, or waits for a peer at start-up).
status=0 failure=""
while [ -z "$failure" ]; do
  dead="" code=0
  wait -n -p dead "${pids[@]}" || code=$?
  if [ -z "$dead" ]; then failure="lost track of the nodes (wait exited $code)"; break; fi
  [ "$dead" = "$bridge_pid" ] && [ "$code" = 0 ] && break  # the run is over
  how="exited with code $code"
  [ "$code" -gt 128 ] && how="was killed by signal $((code - 128))"
  failure="node $(node_of "$dead") $how before the run ended"
  log="$out/logs/$(node_of "$dead").log"
  echo "[launch] $failure; the end of ${log#"$COORD_ROOT"/}:" >&2
  tail -n 15 "$log" 2>/dev/null | sed 's/^/  | /' >&2 || true
done
stop_all  # every node closes its recording
[ -n "$failure" ] && status=3
if [ "$record" = 1 ]; then
  # A node that died: the report still says what was recorded, and the verdict why it failed.
  fail_args=()
  [ -n "$failure" ] && fail_args=(--failure "$failure")
  evaluated=0
  python -m coord_eval.evaluate "$out" "${fail_args[@]}" || evaluated=$?
  [ "$status" != 0 ] || status="$evaluated"
elif [ -n "$failure" ]; then
  echo "FAILED $name: $failure"
fi
exit "$status"
