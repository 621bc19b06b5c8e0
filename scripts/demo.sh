#!/usr/bin/env bash
# The main job: bootstraps the venv and workspace, then runs a scenario.
#   scripts/demo.sh [SCENARIO] [--out DIR] [--set key=value ...]
# Until the ROS 2 node graph lands, this runs the control core closed-loop on
# PyBullet without middleware (coord_sim_bridge direct_run).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
coord_bootstrap
cd "$COORD_ROOT"
scenario="config/scenarios/two_arm_transport.yaml"
if [ $# -gt 0 ] && [[ "$1" != --* ]]; then scenario="$1"; shift; fi
[ -f "$scenario" ] || { [ -f "config/scenarios/$scenario.yaml" ] && scenario="config/scenarios/$scenario.yaml"; }
exe="$COORD_ROOT/install/lib/coord_sim_bridge/direct_run"
if command -v ros2 >/dev/null 2>&1; then
  exec ros2 run coord_sim_bridge direct_run "$scenario" "$@"
fi
exec "$exe" "$scenario" "$@"
