#!/usr/bin/env bash
# Main job: set up, then run the closed-loop fault scenario (paper case 2 on the nominal ascent)
# through the ROS 2 graph, headless; prints the summary and writes bags/<run>.mcap and a figure.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
exec .venv/bin/mav-replan launch "$@"
