#!/usr/bin/env bash
# Start a scenario's node graph, one process per node, and stop it cleanly.
#   scripts/launch_graph.sh SCENARIO [--out DIR] [--set key=value ...] [--timing lockstep|realtime] [--no-record]
#                           [--namespace /cell1]
# Uses `ros2 run` where the ros2 CLI exists, else the same installed executables
# (install/lib/<pkg>/<exe>); each node in a process group of its own, stopped on
# exit or Ctrl-C with SIGINT, then SIGTERM, then SIGKILL to the whole group. It returns
# when the bridge has run the scenario and every node has stopped; then (unless
# --no-record) it merges the nodes' recordings into DIR/bag/ and writes the report
# from it (coord_eval.evaluate). Node logs: DIR/logs/. --namespace runs every node in a
# cell namespace (/clock remapped into it), so that two cells share one domain.
set -euo pipefail
scenario="${1:?usage: launch_graph.sh SCENARIO [--out DIR] [--set key=value ...] [--timing MODE] [--no-record] [--namespace NS]}"
shift
# A file relative to the caller's folder stays that file after the cd below; anything
# else is an installed scenario's name, resolved through the ament index by `graph plan`.
[ -e "$scenario" ] && scenario="$(realpath -- "$scenario")"
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
coord_bootstrap
cd "$COORD_ROOT"
out="" timing="lockstep" record=1 sets=() namespace=""
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    --timing) timing="$2"; shift 2 ;;
    --no-record) record=0; shift ;;
    --namespace) namespace="$2"; shift 2 ;;
    *) echo "launch_graph.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
norec=() outarg=()
[ "$record" = 1 ] || norec=(--no-record)
[ -n "$out" ] && outarg=(--out "$out")
# One validation of the scenario: a bad one stops here with a one-line error (exit 2).
plan="$(python -m coord_bringup.graph plan "$scenario" "${outarg[@]}" --timing "$timing" "${norec[@]}" \
  --namespace "$namespace" "${sets[@]}")" \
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
pids=()
run_node() {  # run_node LOGNAME PKG EXE [ros args...]
  local log="$out/logs/$1.log" pkg="$2" exe="$3"; shift 3
  if command -v ros2 >/dev/null 2>&1; then
    setsid ros2 run "$pkg" "$exe" --ros-args --params-file "$params" "${nsargs[@]}" "$@" >"$log" 2>&1 &
  else
    setsid "$COORD_ROOT/install/lib/$pkg/$exe" --ros-args --params-file "$params" "${nsargs[@]}" "$@" >"$log" 2>&1 &
  fi
  pids+=($!)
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

rm -rf "$out/recording" "$out/bag"  # a recording is one run's: never merge another's parts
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
status=0
wait "$bridge_pid" || status=$?
if [ "$status" != 0 ]; then
  echo "[launch] the bridge failed (exit $status); its log:" >&2
  tail -n 20 "$out/logs/sim_bridge.log" >&2
fi
stop_all  # every node closes its recording
if [ "$record" = 1 ]; then
  python -m coord_eval.evaluate "$out" || status=$?
fi
exit "$status"
