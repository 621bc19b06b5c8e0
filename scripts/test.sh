#!/usr/bin/env bash
# The whole test suite: bootstraps the venv and workspace, then runs pytest
# (the suite includes the ruff lint test).
#   scripts/test.sh [pytest args...]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
coord_bootstrap
cd "$COORD_ROOT"
echo "[test] pytest (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)" >&2
exec python -m pytest "$@"
