#!/usr/bin/env bash
# The long runs behind issues 9-11, one after another; each step resumes where it stopped.
# Start it detached so that Ctrl-C reaches its process group:
#   setsid nohup scripts/queue.sh > queue.log 2>&1 &   ...   kill -INT -- -PGID
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-.venv/bin}
$BIN/needsrl sweep specs/target_mean.yaml --out results/target_mean --workers 2 --quiet  # issue 9
$BIN/needsrl reproduce baselines --out results/baselines --workers 2  # issue 11 (~3 h)
$BIN/needsrl sweep specs/selfplay.yaml --out results/selfplay --workers 2 --quiet  # issue 9
# Issue 10, once results/target_mean is read (docs/REPRODUCTION.md): Fig. 4 resumes as it
# is, or restarts in a new folder with `target_agent.actor_mean: linear`; then Fig. 3.
# $BIN/needsrl reproduce fig4 --out results/fig4 --workers 2
# $BIN/needsrl reproduce fig3 --out results/fig3 --sweep results/fig4
