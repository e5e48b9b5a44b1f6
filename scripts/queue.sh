#!/usr/bin/env bash
# The long runs behind issues 9-11, one after another; each step resumes where it stopped.
# Start it detached so that Ctrl-C reaches its process group:
#   setsid nohup scripts/queue.sh > queue.log 2>&1 &   ...   kill -INT -- -PGID
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-.venv/bin}
$BIN/needsrl sweep specs/target_mean.yaml --out results/target_mean --workers 2 --quiet  # issue 9
$BIN/needsrl sweep specs/selfplay.yaml --out results/selfplay --workers 2 --quiet  # issue 9
# Issue 9: the targets of results/selfplay collapse too; does the clipped-action
# log-probability stop that (tanh mean, then linear)? BENCHMARKS.md says what each showed.
$BIN/needsrl sweep specs/target_clipped.yaml --out results/target_clipped --workers 2 --quiet
$BIN/needsrl sweep specs/target_capg.yaml --out results/target_capg --workers 2 --quiet
# Issue 10: results/target_mean showed that an unbounded mean does not keep the learned
# target from collapsing (BENCHMARKS.md), so Fig. 4 resumes in the default config.
$BIN/needsrl reproduce fig4 --out results/fig4 --workers 2 --quiet
$BIN/needsrl reproduce baselines --out results/baselines --workers 2  # issue 11 (~3 h)
$BIN/needsrl reproduce fig3 --out results/fig3 --sweep results/fig4 --quiet  # issue 10
