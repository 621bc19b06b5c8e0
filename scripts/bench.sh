#!/usr/bin/env bash
# The real-time benchmark (not part of the test suite): bootstraps, then measures the
# message floor, the graph in lockstep and realtime, CPU per node, scaling to 3 and 4
# arms and the multi-rate coordinator, each realtime run with one process per node and
# composed (launch_graph.sh --compose); on request, faults under load (a flood, a CPU
# hog) and the driver profiles. Writes out/bench/bench.json and prints a table.
#   scripts/bench.sh [--duration S] [--only floor,lockstep,realtime,scaling,multirate] [--repeat N]
#   scripts/bench.sh --only flood,cpu_hog [--flood-rates 10000,1000] [--hogs 2]   (issue 15, not in the default set)
#   scripts/bench.sh --only drivers   (issue 13: ideal, franka, ur in realtime; not in the default set)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
coord_bootstrap
cd "$COORD_ROOT"
exec python -m coord_bringup.bench "$@"
