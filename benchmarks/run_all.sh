#!/usr/bin/env bash
# Benchmark figures for the closing notes (prints; not a test). Run on an otherwise idle machine.
set -euo pipefail
cd "$(dirname "$0")/.."
B=.venv/bin/mav-replan
OUT=${OUT:-benchmarks/out}
mkdir -p "$OUT"
echo "== machine"; nproc; python3 --version; uname -m
echo "== bench (cold SJTR, four cases, median of 3)"; $B bench --repeat 3
echo "== bench, frozen linearisation"; $B bench --repeat 1 --linearisation frozen || true
echo "== compare (general vs SJTR, four cases)"; $B compare --markdown "$OUT/compare.md" --csv "$OUT/compare.csv"
echo "== dataset throughput, 1 vs 2 workers (100 solves each)"
rm -rf "$OUT/ds-w1" "$OUT/ds-w2"
$B dataset --n 100 --seed 9 --out "$OUT/ds-w1" --workers 1 2>/dev/null
$B dataset --n 100 --seed 9 --out "$OUT/ds-w2" --workers 2 2>/dev/null
echo "== closed-loop Monte Carlo, random faults, default dispersions (N flights, closed then open loop)"
N=${N:-1000}
$B montecarlo --n "$N" --seed 1 --guidance closed --out "$OUT/montecarlo"
$B montecarlo --n "$N" --seed 1 --guidance open --out "$OUT/montecarlo"
$B montecarlo --n "$N" --seed 1 --faults none --guidance closed --out "$OUT/montecarlo" --json > "$OUT/closed_none.json"
echo "== the no-fault flights' propellant for A, flight by flight (omniscient re-solve of each)"
.venv/bin/python benchmarks/margin_budget.py --flights "$OUT/closed_none.json" --json "$OUT/margin_per_flight.json"
echo "== cadence study"; .venv/bin/python benchmarks/cadence_study.py
