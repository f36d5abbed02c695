#!/usr/bin/env bash
# Regenerates every study in benchmarks/results/ with the commands benchmarks/results/README.md
# lists, in its order, each writing where its result lives. Run from anywhere, on an otherwise
# idle machine; the whole set takes several hours on 2 cores (the Monte Carlo studies 20+ minutes
# a run).
#
#   benchmarks/run_all.sh              every study
#   benchmarks/run_all.sh STUDY ...    only these (names as --list prints them)
#   benchmarks/run_all.sh --list       print the commands, run nothing
#
# Scratch (datasets, shards, flight records) goes to $WORK (default /tmp/mav_results); the
# datasets and shards there make a rerun resume. Threads are pinned to one per process.
set -euo pipefail
cd "$(dirname "$0")/.."

export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
export WORK=${WORK:-/tmp/mav_results}
export R=benchmarks/results
export M=.venv/bin/mav-replan
export PY=.venv/bin/python

NAMES=()
declare -A WHAT CMDS

# study NAME "what it makes": the commands on stdin, one shell line each
study() {
    NAMES+=("$1")
    WHAT[$1]=$2
    CMDS[$1]=$(cat)
}

study resolution "resolution_study.json (MCPI nodes N; ~4 min)" <<'EOF'
$PY benchmarks/resolution_study.py --n 1000 --seed 2 --out $WORK/resolution --nodes 24 26 30 100 --workers 2 --json $R/resolution_study.json --no-progress
EOF

study verification_tolerance "verification_tolerance.json (verification integrator and rtol)" <<'EOF'
$PY benchmarks/verification_tolerance.py --n 30 --seed 12 --json $R/verification_tolerance.json
EOF

study warmstart_learning_curve "warmstart_learning_curve.json (neighbour table by size; ~22 min)" <<'EOF'
$M dataset --n 30000 --seed 1 --out datasets/sjtr-30k-disp-seed1 --shard-size 50 --state-dispersion 300,3,0.5 --workers 2
$PY benchmarks/warmstart_learning_curve.py --data datasets/sjtr-30k-disp-seed1 --sizes 1000,3000,10000,30000 --n 1000 --seed 2 --out $WORK/curve --shipped --workers 1 --json $R/warmstart_learning_curve.json
EOF

study evaluate "evaluate_1k_dispersed_n100_summary.json, evaluate_1k_dispersed_summary.json (~4 min)" <<'EOF'
rm -rf $WORK/cfg100 && cp -r config $WORK/cfg100 && sed -i 's/^nodes: 30 /nodes: 100 /' $WORK/cfg100/solver.yaml
$M --config $WORK/cfg100 evaluate --n 1000 --seed 2 --state-dispersion 300,3,0.5 --variants cold --workers 1 --out $WORK/eval_n100
cp $WORK/eval_n100/summary.json $R/evaluate_1k_dispersed_n100_summary.json
$M evaluate --n 1000 --seed 2 --state-dispersion 300,3,0.5 --variants cold,neighbour --workers 1 --out $WORK/ev1000 --reference $WORK/eval_n100
cp $WORK/ev1000/summary.json $R/evaluate_1k_dispersed_summary.json
EOF

study cycle_replans "cycle_replans.json (replans by their start; ~20 s)" <<'EOF'
$PY benchmarks/cycle_replans.py --n 20 --seed 1 --faults random --json $R/cycle_replans.json
EOF

study fault_replan_guess "fault_replan_guess.json (a fault replan's first guess; ~2.5 min)" <<'EOF'
$PY benchmarks/fault_replan_guess.py --n 80 --seed 1 --json $R/fault_replan_guess.json
EOF

study detection "detection_study.json (false alarms, detection latency; ~7 min)" <<'EOF'
$PY benchmarks/detection_study.py --flights 1000 --seed 1 --out $R/detection_study.json
EOF

study cadence "cadence_study.json, cadence_study.png, rate_study.json (~8 min)" <<'EOF'
$PY benchmarks/cadence_study.py --seeds 2 --cadences 10 20 40 --out $R/cadence_study.png --json $R/cadence_study.json
$PY benchmarks/cadence_study.py --rates --seeds 2 --json $R/rate_study.json
EOF

study margin_budget "margin_budget.json, margin_budget_isp0.2.json (propellant per dispersion)" <<'EOF'
$PY benchmarks/margin_budget.py --json $R/margin_budget.json
$PY benchmarks/margin_budget.py --isp-sigma 0.002 --json $R/margin_budget_isp0.2.json
EOF

study montecarlo "montecarlo/ (1 000 flights with ceiling, faulted and no fault; ~33 min)" <<'EOF'
$M montecarlo --n 1000 --seed 1 --faults random --ceiling --workers 2 --out $WORK/mc --json > $WORK/mc_closed_random.json
$M montecarlo --n 1000 --seed 1 --faults none --ceiling --workers 2 --out $WORK/mc --json > $WORK/mc_closed_none.json
cp $WORK/mc/closed-random-default/summary.json $R/montecarlo/closed-random-default_summary.json
cp $WORK/mc/closed-none-default/summary.json $R/montecarlo/closed-none-default_summary.json
cp $WORK/mc/insertion_errors-random-default.png $WORK/mc/insertion_errors-none-default.png $WORK/mc/orbit_type_map-closed-random-default.png $R/montecarlo/
EOF

study compute_scale "compute_scale/ (K = 10, 30, 100 and the figure; needs montecarlo; ~48 min)" <<'EOF'
for K in 10 30 100; do $M montecarlo --n 1000 --seed 1 --faults random --ceiling --workers 2 --compute-scale $K --out $WORK/mc --json > $WORK/mc_k$K.json; cp $WORK/mc/closed-random-default-k$K/summary.json $R/compute_scale/closed-random-default-k${K}_summary.json; done
cp $R/montecarlo/closed-random-default_summary.json $R/compute_scale/closed-random-default-k1_summary.json
$PY benchmarks/compute_scale.py $R/compute_scale/closed-random-default-k{1,10,30,100}_summary.json --out $R/compute_scale/compute_scale.png
EOF

study look_ahead_horizon "look_ahead_horizon.json (what K = 30 changes, flown with K = 30's look-ahead on this computer; needs compute_scale; ~5 min)" <<'EOF'
$PY benchmarks/look_ahead_horizon.py $WORK/mc/closed-random-default $WORK/mc/closed-random-default-k30 --workers 2 --out $WORK/look_ahead_horizon --json $R/look_ahead_horizon.json
EOF

study knowledge_oracle "knowledge_oracle.json (the faulted ceiling gap by what the guidance is told; needs montecarlo; ~20 min)" <<'EOF'
$PY benchmarks/knowledge_oracle.py $WORK/mc/closed-random-default --workers 2 --out $WORK/knowledge_oracle --json $R/knowledge_oracle.json
EOF

study margin_per_flight "montecarlo_margin/, margin_per_flight.json, margin_per_flight_navmass0.json (~40 min)" <<'EOF'
$M montecarlo --n 1000 --seed 1 --faults random --guidance closed --workers 2 --out $WORK/mc_margin --json > $WORK/closed_random.json
$M montecarlo --n 1000 --seed 1 --faults none --guidance closed --workers 2 --out $WORK/mc_margin --json > $WORK/closed_none.json
cp $WORK/mc_margin/closed-random-default/summary.json $R/montecarlo_margin/closed-random-default_summary.json
cp $WORK/mc_margin/closed-none-default/summary.json $R/montecarlo_margin/closed-none-default_summary.json
$PY benchmarks/margin_budget.py --flights $WORK/closed_none.json --json $R/margin_per_flight.json
sed 's/^\( *mass_sigma_kg:\) *[0-9.]*/\1 0.0/' config/dispersions.yaml > $WORK/disp_navmass0.yaml
$M montecarlo --n 1000 --seed 1 --faults none --guidance closed --dispersions $WORK/disp_navmass0.yaml --workers 2 --out $WORK/mc_margin --json > $WORK/closed_none_navmass0.json
$PY benchmarks/margin_budget.py --flights $WORK/closed_none_navmass0.json --json $R/margin_per_flight_navmass0.json
EOF

list=0
picked=()
for arg in "$@"; do
    case $arg in
        --list) list=1 ;;
        -h|--help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) [[ -n ${WHAT[$arg]+x} ]] || { echo "run_all.sh: unknown study '$arg' (known: ${NAMES[*]})" >&2; exit 2; }
           picked+=("$arg") ;;
    esac
done
((${#picked[@]})) || picked=("${NAMES[@]}")

if ((list)); then
    echo "# M=$M PY=$PY R=$R WORK=$WORK OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1"
    echo
    for s in "${picked[@]}"; do
        echo "# $s: ${WHAT[$s]}"
        echo "${CMDS[$s]}"
        echo
    done
    exit 0
fi

mkdir -p "$WORK"
n=0
for s in "${picked[@]}"; do
    n=$((n + 1))
    t0=$SECONDS
    echo "[$n/${#picked[@]}] $s: ${WHAT[$s]}" >&2
    bash -euo pipefail -c "${CMDS[$s]}"
    echo "[$n/${#picked[@]}] $s done in $((SECONDS - t0)) s" >&2
done
