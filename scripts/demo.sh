#!/usr/bin/env bash
# The main job: bootstrap, then run a scenario on the multi-process ROS 2 graph
# (lockstep, PyBullet standing in for the hardware) and summarize its report.
#   scripts/demo.sh [SCENARIO] [--out DIR] [--set key=value ...] [--timing lockstep|realtime] [--direct]
# SCENARIO defaults to two_arm_transport (config/scenarios/<name>.yaml or a path);
# --out defaults to out/<scenario name>/; --direct runs the same laws without middleware.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$here/bootstrap.sh"
coord_bootstrap
cd "$COORD_ROOT"
scenario="two_arm_transport"
if [ $# -gt 0 ] && [[ "$1" != --* ]]; then scenario="$1"; shift; fi
[ -f "$scenario" ] || scenario="config/scenarios/${scenario%.yaml}.yaml"
out="" direct=0 args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --direct) direct=1; shift ;;
    *) args+=("$1"); shift ;;
  esac
done
if [ -z "$out" ]; then  # the scenario's name: validated, or a one-line error and exit 2
  name="$(python -m coord_bringup.graph name "$scenario" "${args[@]}")" || exit 2
  out="out/$name"
fi
if [ "$direct" = 1 ]; then
  python -m coord_bringup.direct_run "$scenario" --out "$out" "${args[@]}" >/dev/null
else
  bash "$here/launch_graph.sh" "$scenario" --out "$out" "${args[@]}"
fi
python -m coord_eval.summary "$out/report.json"
