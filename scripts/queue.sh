#!/usr/bin/env bash
# The long runs behind issues 9-11; each step resumes where it stopped.
# Start it detached so that Ctrl-C reaches its process group:
#   setsid nohup scripts/queue.sh > queue.log 2>&1 &   ...   kill -INT -- -PGID
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-.venv/bin}
sweep() { $BIN/needsrl sweep "specs/$1.yaml" --out "results/$1" --workers 1 --quiet; }
# Issue 9, two lanes side by side (one core each). First both lanes train the default
# config at GAE lambda 0.5 (the one change that let the target learn against a scripted
# team): two sweeps of one folder share its runs (each run's folder is locked while it
# trains). Then which term of Eq. 7 stops the target's learning, and the target against
# scripted teams at lambda 0.95. BENCHMARKS.md says what each showed (the earlier sweeps of
# this queue, target_mean to target_capg and occluded, are finished).
sweep gae_lambda &
lane1=$!
sleep 120  # by then lane 1 holds its run: this lane takes the next one
sweep gae_lambda
wait $lane1
sweep target_reward_ladder &
lane1=$!
sweep target_vs_script
wait $lane1
# Issue 10: results/target_mean showed that an unbounded mean does not keep the learned
# target from collapsing (BENCHMARKS.md), so Fig. 4 resumes in the default config.
$BIN/needsrl reproduce fig4 --out results/fig4 --workers 2 --quiet
$BIN/needsrl reproduce baselines --out results/baselines --workers 2  # issue 11 (~3 h)
$BIN/needsrl reproduce fig3 --out results/fig3 --sweep results/fig4 --quiet  # issue 10
