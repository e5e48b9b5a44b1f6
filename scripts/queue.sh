#!/usr/bin/env bash
# The long runs behind issues 9-11; each step resumes where it stopped.
# Start it detached so that Ctrl-C reaches its process group:
#   setsid nohup scripts/queue.sh > queue.log 2>&1 &   ...   kill -INT -- -PGID
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-.venv/bin}
sweep() { $BIN/needsrl sweep "specs/$1.yaml" --out "results/$1" --workers 1 --quiet; }
# Issue 9, two lanes side by side (one core each): does GAE lambda 0.5 beat the default at
# Fig. 4's five seeds? Lane 1 trains the default's seeds 3 and 4 (Fig. 4's All-Needs runs,
# taken first with --only), lane 2 lambda 0.5 at the same seeds. BENCHMARKS.md says what
# the earlier sweeps of this queue showed (target_reward_ladder and target_vs_script were
# left part-way: their finished runs answered their question).
fig4=results/fig4/runs
$BIN/needsrl sweep $fig4/sweep.yaml --out $fig4 --workers 1 --quiet \
  --only 'needs_mode=all-s3' 'needs_mode=all-s4' &
lane1=$!
sweep gae_lambda
wait $lane1
# Issue 10: the rest of Fig. 4 (five seeds), then its figures and claims.
$BIN/needsrl reproduce fig4 --out results/fig4 --workers 2 --quiet
$BIN/needsrl reproduce baselines --out results/baselines --workers 2  # issue 11 (~3 h)
$BIN/needsrl reproduce fig3 --out results/fig3 --sweep results/fig4 --quiet  # issue 10
