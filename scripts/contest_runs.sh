#!/usr/bin/env bash
# The training runs behind BENCHMARKS.md's issue-9 section, resumable: a finished run is
# skipped, an interrupted one resumes exactly. (intercept-*, greedysparring-s7 and occluded-*
# ran with target sparring on, the default while they were made; it is off now.) Usage: scripts/contest_runs.sh LANE [OUT]
# (lanes a and b split the runs; run both side by side, one torch thread each; c to e: the rest;
# occluded-s1 and -s2 were then resumed to 2M: `needsrl train --resume DIR total_env_steps=2000000`).
set -euo pipefail
lane=${1:?lane a or b}
out=${2:-runs/i9}
needsrl=${NEEDSRL:-.venv/bin/needsrl}
common="total_env_steps=1000000 torch_threads=1"
declare -A runs=(
  [default-s1]="seed=1" [default-s2]="seed=2" [default-s7]="seed=7"
  [intercept-s1]="seed=1 target_sparring_fraction=0.25"
  [intercept-s2]="seed=2 target_sparring_fraction=0.25"
  [intercept-s7]="seed=7 target_sparring_fraction=0.25"
  [greedysparring-s7]="seed=7 target_sparring_fraction=0.25 target_sparring_policy=greedy_pursuit"
  [selfplay-s1]="seed=1 sparring_fraction=0 target_sparring_fraction=0"
  [selfplay-s2]="seed=2 sparring_fraction=0 target_sparring_fraction=0"
  [selfplay-s7]="seed=7 sparring_fraction=0 target_sparring_fraction=0"
  [occluded-s1]="seed=1 env.scenario=occluded target_sparring_fraction=0.25"
  [occluded-s2]="seed=2 env.scenario=occluded target_sparring_fraction=0.25"
  [occluded-s7]="seed=7 env.scenario=occluded target_sparring_fraction=0.25"
  [oracle-s7]="seed=7 env.target_knows_pursuers=true"
  [league-s7]="seed=7 sparring_fraction=0 target_sparring_fraction=0 pool_fraction=0.25"
  [league-s1]="seed=1 sparring_fraction=0 target_sparring_fraction=0 pool_fraction=0.25"
  # The target's destination need weighted 0.1 (default 1.0): a target whose reward is evasion.
  [evader-s7]="seed=7 env.target.need_weights=[1.0,0.5,0.1]"
)
case $lane in
  a) order="default-s7 default-s1 default-s2 league-s7" ;;
  b) order="selfplay-s7 selfplay-s1 selfplay-s2 occluded-s1 occluded-s7" ;;
  c) order="intercept-s7 intercept-s1 intercept-s2 greedysparring-s7 occluded-s2" ;;
  d) order="league-s1 oracle-s7" ;;
  e) order="evader-s7" ;;
  *) echo "lane: a, b, c, d or e" >&2; exit 2 ;;
esac
for name in $order; do
  dir=$out/$name
  if [[ -f $dir/checkpoint.pt ]]; then
    $needsrl train --resume "$dir" --quiet
  else
    # shellcheck disable=SC2086
    $needsrl train --out "$dir" --quiet $common ${runs[$name]}
  fi
done
