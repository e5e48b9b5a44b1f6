#!/usr/bin/env bash
# The long runs behind issues 9-11; each step resumes where it stopped.
# Start it detached so that Ctrl-C reaches its process group:
#   setsid nohup scripts/queue.sh > queue.log 2>&1 &
# Stop it: touch results/queue.stop; kill -INT -- -PGID. A lane runs in the background,
# where SIGINT is ignored, so only its running sweep stops on the signal (saving its runs,
# exit 0); the stop file keeps the lane from starting its next step.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-.venv/bin}
STOP=results/queue.stop
rm -f "$STOP"
step() { [ ! -e "$STOP" ] || exit 0; "$@"; }
sweep() { step $BIN/needsrl sweep "specs/$1.yaml" --out "results/$1" --workers 1 --quiet; }
# Two lanes side by side (one core each) run the same list; each run's folder is locked
# while it trains, so two sweeps of one folder share its runs and a lane that finds nothing
# left in one sweep moves on to the next. In order:
# - Issue 9: does GAE lambda 0.5 beat the default at Fig. 4's five seeds? The default's
#   seeds 3 and 4 (Fig. 4's All-Needs runs, first with --only), lambda 0.5 at the same seeds.
# - Issue 9: self-play at lambda 0.5 (no scripted opponent anywhere) against gae_lambda.
# - Issue 10: the rest of Fig. 4 (five seeds).
# - Issue 9: the occluded scenario at lambda 0.5 against results/occluded.
# BENCHMARKS.md says what the earlier sweeps of this queue showed (target_reward_ladder and
# target_vs_script were left part-way: their finished runs answered their question).
fig4=results/fig4/runs
lane() {
  step $BIN/needsrl sweep $fig4/sweep.yaml --out $fig4 --workers 1 --quiet \
    --only 'needs_mode=all-s3' 'needs_mode=all-s4'
  sweep gae_lambda
  sweep selfplay_lambda
  step $BIN/needsrl sweep $fig4/sweep.yaml --out $fig4 --workers 1 --quiet
  sweep occluded_lambda
}
lane &
lane1=$!
sleep 120  # by then lane 1 holds its run: this lane takes the next one
lane
wait $lane1
# Issue 10: Fig. 4's figures and claims (its runs are finished by now), then Fig. 3.
step $BIN/needsrl reproduce fig4 --out results/fig4 --workers 2 --quiet
step $BIN/needsrl reproduce fig3 --out results/fig3 --sweep results/fig4 --quiet
step $BIN/needsrl reproduce baselines --out results/baselines --workers 2  # issue 11 (~3 h)
