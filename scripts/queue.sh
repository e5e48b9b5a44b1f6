#!/usr/bin/env bash
# The long runs behind issues 9 and 10; each step resumes where it stopped.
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
fig4=results/fig4/runs
# Run folders do not outlive a session on this machine: the runs finished in earlier
# sessions come back from their records (committed in records/fig4), as finished runs.
for name in fig4 occluded_lambda; do
  into=results/$name; [ "$name" != fig4 ] || into=$fig4
  [ ! -e records/$name/sweep.yaml ] || $BIN/needsrl restore records/$name --into $into
done
# Fig. 4's spec, as `reproduce fig4` writes it, so that the lanes can take its runs in an
# order of their own before the pipeline itself runs.
$BIN/python -c "
from needsrl.configs import save_yaml; from needsrl.experiments.fig4 import fig4_spec
from pathlib import Path; Path('$fig4').mkdir(parents=True, exist_ok=True)
p = Path('$fig4/sweep.yaml'); p.exists() or save_yaml(fig4_spec(2_000_000, 5), p)"
fig4_only() { step $BIN/needsrl sweep $fig4/sweep.yaml --out $fig4 --workers 1 --quiet --only "$@"; }
# Two lanes side by side (one core each) run the same list; each run's folder is locked
# while it trains, so two sweeps of one folder share its runs. The order is what a session
# can finish: All-Needs' five seeds first (Fig. 3 is drawn from their checkpoints), then
# the other variants seed by seed, so that every variant gains seeds at the same pace.
# Before a session ends (after stopping the queue): `needsrl reproduce fig4 --out
# results/fig4 --no-train` caches the finished runs' evaluations, then `needsrl archive
# results/fig4/runs --out records/fig4` records them for the next session.
# Issue 9 first: the occluded scenario at GAE lambda 0.5 (three runs; scored with `needsrl
# bench contest` while their checkpoints exist, then archived like Fig. 4's).
lane() {
  step $BIN/needsrl sweep specs/occluded_lambda.yaml --out results/occluded_lambda \
    --workers 1 --quiet
  fig4_only 'needs_mode=all-*'
  for s in 0 1 2 3 4; do fig4_only "needs_mode=*-s$s"; done
}
lane &
lane1=$!
sleep 120  # by then lane 1 holds its run: this lane takes the next one
lane
wait $lane1
step $BIN/needsrl reproduce fig4 --out results/fig4 --workers 2 --quiet
step $BIN/needsrl reproduce fig3 --out results/fig3 --sweep results/fig4 --quiet
