#!/usr/bin/env bash
# Main job: set up, then solve the paper's four reference fault cases and print the table.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
exec .venv/bin/mav-replan bench --repeat 1 "$@"
