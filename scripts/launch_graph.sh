#!/usr/bin/env bash
# Start a scenario's node graph, one process per node (or composed: --compose), and stop it cleanly.
#   scripts/launch_graph.sh SCENARIO [--out DIR] [--set key=value ...] [--timing lockstep|realtime] [--no-record]
#                           [--use-sim-time] [--namespace /cell1] [--compose none|controllers|driver]
# Uses `ros2 run` where the ros2 CLI exists, else the same installed executables
# (install/lib/<pkg>/<exe>); each node in a process group of its own, stopped on
# exit or Ctrl-C with SIGINT, then SIGTERM, then SIGKILL to the whole group. It returns
# when the bridge has run the scenario and every node has stopped; then (unless
# --no-record) it merges the nodes' recordings into DIR/bag/ and writes the report
# from it (coord_eval.evaluate), which ends with a one-line verdict. A node that exits
# at start-up (before the bridge logs "all peers present: stepping") fails the run at
# once: its name and its log's last lines on stderr, the other nodes stopped. One that
# exits mid-run (an arm module, the coordinator, the sequencer) does not end the run: the
# control graph handles it (the coordinator drops a lost arm; the arm modules hold their
# grasp without the coordinator; docs/modes.md "A lost arm"). It is said once on stderr,
# the run goes on to the bridge's end, and the report's verdict records the death (which
# node, when), so the run still exits 3. The bridge dying ends the run at once (the
# other nodes would only wait driver_lost_s to exit). Node logs: DIR/logs/.
# --namespace runs every node in a cell namespace (/clock remapped into it), so that two
# cells share one domain.
# --compose puts nodes in one process (coord_bringup's `compose`, one executor):
# `controllers` the coordinator and the arm modules (what runs beside a real driver),
# `driver` the arm modules in the bridge's process (as ros2_control's controllers run in
# its controller manager). A composed process that dies takes its nodes with it: an arm
# module's death alone, as above, needs one process per node.
# Exit codes: 0 the run passed its verdict; 1 a verdict bound was exceeded; 2 a
# malformed scenario or command line (nothing started); 3 the run failed (a node died
# or did not start, or no report was written); 130/143 interrupted (SIGINT/SIGTERM).
set -euo pipefail
if [ "${1:-}" = "-h" ] || [ "${1:-}" = "--help" ]; then  # the header above, without its '#'
  sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "${BASH_SOURCE[0]}"
  exit 0
fi
scenario="${1:?usage: launch_graph.sh SCENARIO [--out DIR] [--set key=value ...] [--timing MODE] [--no-record] [--use-sim-time] [--namespace NS] [--compose MODE]}"
shift
# A file relative to the caller's folder stays that file after the cd below; anything
# else is an installed scenario's name, resolved through the ament index by `graph plan`.
[ -e "$scenario" ] && scenario="$(realpath -- "$scenario")"
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
coord_bootstrap
cd "$COORD_ROOT"
out="" timing="lockstep" record=1 sets=() simtime=() namespace="" compose="none"
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    --timing) timing="$2"; shift 2 ;;
    --no-record) record=0; shift ;;
    --use-sim-time) simtime=(--use-sim-time); shift ;;
    --namespace) namespace="$2"; shift 2 ;;
    --compose) compose="${2:-}"; shift 2 ;;
    *) echo "launch_graph.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
case "$compose" in
  none | controllers | driver) ;;
  *) echo "launch_graph.sh: --compose must be none, controllers or driver, not '$compose'" >&2; exit 2 ;;
esac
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
exe_args=()  # arguments before --ros-args (compose: the node names)
run_node() {  # run_node LOGNAME PKG EXE [ros args...]
  local node="$1" log="$out/logs/$1.log" pkg="$2" exe="$3"; shift 3
  if command -v ros2 >/dev/null 2>&1; then
    setsid ros2 run "$pkg" "$exe" "${exe_args[@]}" --ros-args --params-file "$params" "${nsargs[@]}" "$@" >"$log" 2>&1 &
  else
    setsid "$COORD_ROOT/install/lib/$pkg/$exe" "${exe_args[@]}" --ros-args --params-file "$params" "${nsargs[@]}" "$@" \
      >"$log" 2>&1 &
  fi
  pids+=($!) names+=("$node")
  exe_args=()
}
run_composed() {  # run_composed LOGNAME NODE... : the nodes in one process
  local node="$1"; shift
  exe_args=("$@")
  run_node "$node" coord_bringup compose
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
arm_nodes=()
for a in "${arms[@]}"; do arm_nodes+=("arm_module_$a"); done
bridge_log="$out/logs/sim_bridge.log"
case "$compose" in
  none)
    run_node coordinator coord_coordinator coordinator
    for a in "${arms[@]}"; do run_node "arm_$a" coord_arm_module arm_module -r "__node:=arm_module_$a"; done ;;
  controllers) run_composed controllers coordinator "${arm_nodes[@]}" ;;
  driver) run_node coordinator coord_coordinator coordinator ;;
esac
[ "$schedule" = yes ] && run_node sequencer coord_bringup sequencer
if [ "$compose" = driver ]; then
  bridge_log="$out/logs/driver.log"
  run_composed driver sim_bridge "${arm_nodes[@]}"
else
  run_node sim_bridge coord_sim_bridge sim_bridge -p "summary_file:=$out/logs/sim_bridge.json"
fi
bridge_pid="${pids[-1]}"
composed=""
[ "$compose" = none ] || composed=", composed: $compose"
echo "[launch] $name: ${#pids[@]} processes (domain $ROS_DOMAIN_ID${namespace:+, namespace $namespace}, $timing$composed); logs in $out/logs" >&2

# Progress: the bridge logs every tenth of the run.
tail -n +1 -f "$bridge_log" --pid="$bridge_pid" 2>/dev/null \
  | grep --line-buffered -E "t = |done|ERROR|FATAL" | sed -u "s/^/[$(basename "$bridge_log" .log)] /" >&2 &
progress_pid=$!
# Wait for the bridge to run the scenario, or for a node to exit before it does (wait -n:
# no polling). At start-up that fails the run at once: a node that cannot start would
# leave the others waiting for it for ever. Mid-run (the bridge is stepping) only the
# bridge's death ends the run; any other node's death is recorded and the run goes on.
status=0 failure="" died=() waiting=("${pids[@]}")
stepping() { grep -q "all peers present: stepping" "$bridge_log" 2>/dev/null; }
log_time() {  # log_time PATTERN: the wall time (s) of the bridge's last log line matching it
  grep -E "$1" "$bridge_log" 2>/dev/null | tail -n 1 | sed -nE 's/^\[[A-Z]+\] \[([0-9.]+)\].*/\1/p'
}
while [ -z "$failure" ]; do
  dead="" code=0
  wait -n -p dead "${waiting[@]}" || code=$?
  if [ -z "$dead" ]; then failure="lost track of the nodes (wait exited $code)"; break; fi
  [ "$dead" = "$bridge_pid" ] && [ "$code" = 0 ] && break  # the run is over
  node="$(node_of "$dead")" log="$out/logs/$(node_of "$dead").log"
  how="exited with code $code"
  [ "$code" -gt 128 ] && how="was killed by signal $((code - 128))"
  if [ "$dead" != "$bridge_pid" ] && stepping; then
    # When: wall seconds after the bridge began stepping, and the run time it last logged.
    now="$(date +%s.%N)" began="$(log_time "all peers present: stepping")"
    last="$(grep -oE "t = [0-9.]+ s" "$bridge_log" | tail -n 1 || true)"
    when="$(awk -v a="$now" -v b="$began" 'BEGIN { if (b != "") printf "%.1f s of wall time after the bridge began stepping", a - b }')"
    [ -n "$last" ] && when="${when:-after the bridge began stepping}, after its progress line $last"
    died+=("node $node $how mid-run${when:+ ($when)}")
    echo "[launch] node $node $how mid-run: the run goes on${when:+ ($when)}; the end of ${log#"$COORD_ROOT"/}:" >&2
    tail -n 15 "$log" 2>/dev/null | sed 's/^/  | /' >&2 || true
    rest=()
    for p in "${waiting[@]}"; do [ "$p" = "$dead" ] || rest+=("$p"); done
    waiting=("${rest[@]}")
    continue
  fi
  failure="node $node $how before the run ended"
  echo "[launch] $failure; the end of ${log#"$COORD_ROOT"/}:" >&2
  tail -n 15 "$log" 2>/dev/null | sed 's/^/  | /' >&2 || true
done
# The bridge ended the run: say its last line from its log. The progress pipe may not
# pass it on: tail -f --pid can end without reading what came just before the exit.
if [ -z "$failure" ]; then
  end_line="$(grep -oE "done: .*" "$bridge_log" 2>/dev/null | tail -n 1 || true)"
  [ -n "$end_line" ] && echo "[launch] the bridge ran to its end: $end_line" >&2
fi
stop_all  # every node closes its recording
failures=("${died[@]}")
[ -n "$failure" ] && failures+=("$failure")
[ "${#failures[@]}" = 0 ] || status=3
if [ "$record" = 1 ]; then
  # A node that died: the report still says what was recorded, and the verdict why it failed.
  fail_args=()
  for f in "${failures[@]}"; do fail_args+=(--failure "$f"); done
  evaluated=0
  python -m coord_eval.evaluate "$out" "${fail_args[@]}" || evaluated=$?
  [ "$status" != 0 ] || status="$evaluated"
elif [ "${#failures[@]}" -gt 0 ]; then
  joined="$(printf '%s; ' "${failures[@]}")"
  echo "FAILED $name: ${joined%; }"
fi
exit "$status"
