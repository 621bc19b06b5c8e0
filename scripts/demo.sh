#!/usr/bin/env bash
# The main job: bootstrap, then run a scenario on the multi-process ROS 2 graph
# (lockstep, PyBullet standing in for the hardware) and summarize its report.
#   scripts/demo.sh [SCENARIO] [--out DIR] [--set key=value ...] [--timing lockstep|realtime]
#                   [--compose none|controllers|driver] [--direct]
# SCENARIO defaults to two_arm_transport (a file, or an installed scenario's name);
# --out defaults to out/<scenario name>/; --compose is launch_graph.sh's (nodes sharing a
# process); --direct runs the same laws without middleware.
# It ends with the run's one-line verdict, and exits as launch_graph.sh does: 0 passed,
# 1 a verdict bound exceeded, 2 a malformed scenario or command line, 3 the run failed
# (a node died or did not start, or no report was written).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
scenario="two_arm_transport"
if [ $# -gt 0 ] && [[ "$1" != --* ]]; then scenario="$1"; shift; fi
# A file given relative to the caller's folder stays that file after the cd below;
# anything else is a name, resolved through the ament index (the installed config/).
[ -e "$scenario" ] && scenario="$(realpath -- "$scenario")"
source "$here/bootstrap.sh"
coord_bootstrap
cd "$COORD_ROOT"
out="" direct=0 record=1 args=() compose=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --direct) direct=1; shift ;;
    --compose) compose=(--compose "${2:-}"); shift 2 ;;
    --no-record) record=0; args+=("$1"); shift ;;
    *) args+=("$1"); shift ;;
  esac
done
# The scenario's file and name, validated once: or a one-line error and exit 2.
resolved="$(python -m coord_bringup.graph resolve "$scenario" "${args[@]}")" || exit 2
name=""
while IFS='=' read -r key value; do
  case "$key" in
    scenario) scenario="$value" ;;
    name) name="$value" ;;
  esac
done <<<"$resolved"
[ -n "$out" ] || out="out/$name"
if [ "$direct" = 1 ] && [ "${#compose[@]}" -gt 0 ]; then
  echo "demo.sh: --compose is for the node graph, not --direct (no processes there)" >&2
  exit 2
fi
status=0
if [ "$direct" = 1 ]; then
  python -m coord_bringup.direct_run "$scenario" --out "$out" "${args[@]}" >/dev/null || status=$?
else
  bash "$here/launch_graph.sh" "$scenario" --out "$out" "${args[@]}" "${compose[@]}" || status=$?
fi
# Both runners remove an earlier report first: one here is this run's, passed or not.
if [ -f "$out/report.json" ]; then
  python -m coord_eval.summary "$out/report.json" || true
elif [ "$status" = 0 ] && [ "$record" = 1 ]; then
  echo "FAILED $name: no report written to $out/report.json" >&2
  status=3
fi
exit "$status"
