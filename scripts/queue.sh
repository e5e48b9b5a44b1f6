#!/usr/bin/env bash
# The long runs behind issues 9 and 11; each step resumes where it stopped.
# Start it detached so that Ctrl-C reaches its process group:
#   END=$(date -d '+150 min' +%s) setsid nohup scripts/queue.sh > queue.log 2>&1 &
# END (epoch seconds, optional): every run must be finished by then; a lane starts no run
# whose estimated time (each step's minutes, below) would end after it. Run folders do not
# outlive a session on this machine, so a run that cannot finish before the session ends
# is lost; set END to the session's end minus the time to archive, test and commit.
# RATE (env-steps a second of one lane beside another, optional, default 600): the speed
# behind each run's estimate; the machine's speed drifts 2x over a day.
# LANES (1 or 2, default 2): runs side by side. Two give more env-steps in all, one a run
# that ends sooner (the 4M run below needs it on most days).
# Stop it: touch results/queue.stop; kill -INT -- -PGID. A lane runs in the background,
# where SIGINT is ignored, so only its running sweep stops on the signal (saving its run,
# exit 0); the stop file keeps the lane from starting its next run.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-.venv/bin}
STOP=results/queue.stop
rm -f "$STOP"
# Every sweep the queue trains or scores, restored first and recorded last.
SWEEPS="occluded_critic occluded_critic_ent occluded_shared_sight occluded_critic_long occluded_selfplay_shared occluded_ent_long occluded_fine_map occluded_selfplay_critic occluded_selfplay_ent occluded_selfplay_track occluded_selfplay_tent0 occluded_selfplay_oracle occluded_selfplay_tent0_long occluded_selfplay_slowtarget occluded_long"
# The runs finished in earlier sessions come back from their records (committed in
# records/NAME), as finished runs. Fig. 4, occluded_lambda and occluded_selfplay are
# complete (their records hold every score); occluded_critic is here for its run folders
# (the 4M runs grow from them) and the final scoring; the others are still to train.
for name in $SWEEPS; do
  into=results/$name
  [ ! -e records/$name/sweep.yaml ] && [ ! -e records/$name/needsrl/sweep.yaml ] &&
    [ ! -d records/$name/benchmarl ] || $BIN/needsrl restore records/$name --into $into
done
# One run per step (a sweep of one name): a finished run, or one that the other lane holds
# (each run's folder is locked while it trains), returns at once.
fits() {  # MINUTES: whether a run of about that long still ends before END
  [ ! -e "$STOP" ] && { [ -z "${END:-}" ] || [ $(($(date +%s) + $1 * 60)) -lt "$END" ]; }
}
run() {  # MINUTES SPEC OUT RUN_NAME: the run, then at once its record, its scores and its
  # record again (a machine's shutdown takes every run folder with it, checkpoints too).
  # MINUTES covers the scoring (about 10 minutes in occluded).
  fits "$1" || return 0
  $BIN/needsrl sweep "$2" --out "$3" --workers 1 --quiet --only "$4" || return 0
  [ ! -e "$STOP" ] || return 0  # stopped mid-run: nothing finished to keep
  local name; name=$(basename "$3")
  record "$3" "records/$name"
  score_contest "$name" "$4" || echo "queue: scoring $name/$4 failed" >&2
  record "$3" "records/$name"
}
grow() {  # FROM TO: run folder TO starts as a copy of run folder FROM when that still has
  # its networks (the same config finished at a smaller budget), to train on to TO's budget;
  # without one the run trains from scratch. Nothing anneals with total_env_steps, a
  # resumable field, so the grown run is the run at the larger budget.
  # One lane copies at a time; a copy cut short is thrown away, never moved into place.
  # FROM's own run lock is held while it is copied, so a FROM that the other lane still
  # trains is never copied half-written: the step fails and the lane skips TO for now.
  local src=$1 dst=$2
  mkdir -p "$(dirname "$dst")"
  (
    flock 8
    { [ -e "$dst" ] || [ ! -e "$src/checkpoint.pt" ]; } && exit 0
    exec 9>>"$src/.lock"
    flock -n 9 || { echo "queue: $src is in use" >&2; exit 1; }
    rm -rf "$dst.tmp" && cp -r "$src" "$dst.tmp" && rm -f "$dst.tmp/.lock" && mv "$dst.tmp" "$dst"
  ) 8>"$(dirname "$dst").copy.lock"
}
minutes_left() {  # RUN TOTAL_ENV_STEPS [RATE]: about how long the rest of RUN takes with
  # its scoring: 12 minutes, plus its env-steps still to train at RATE a second (default
  # $RATE, else 600: one lane beside another, occluded, 550-760 on 2026-12-22 and 23, but
  # 310-380 on the morning of 2026-12-24, so set RATE from a minute of the first run's
  # charts/SPS; the 0.5 m UAV map of occluded_fine_map ran at 320 on a fast day)
  $BIN/python - "$1" "$2" "${3:-${RATE:-600}}" <<'PY'
import sys
from pathlib import Path
from needsrl.experiments.records import counters
run, total, rate = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
done = counters(run)["env_steps"] if (run / "checkpoint.pt").exists() else 0
print(12 + -(-max(total - done, 0) // (rate * 60)))
PY
}
record() {  # OUT RECORDS: `needsrl archive`, one lane at a time (both may keep one sweep)
  flock "$2.lock" $BIN/needsrl archive "$1" --out "$2" || echo "queue: archive $1 failed" >&2
}
seeds() {  # NAME TOTAL_ENV_STEPS MINUTES SEED...: each seed's run of specs/NAME.yaml in
  # results/NAME, estimated by minutes_left (MINUTES when that fails)
  local name=$1 total=$2 fallback=$3 s m; shift 3
  for s in "$@"; do
    m=$(minutes_left "results/$name/base-s$s" "$total") || m=$fallback
    run "$m" "specs/$name.yaml" "results/$name" "base-s$s"
  done
}
grown() {  # FROM NAME TOTAL_ENV_STEPS MINUTES SEED...: as seeds, each run of specs/NAME.yaml
  # first copied from the same seed's run of sweep FROM when that still has its networks
  local from=$1 name=$2 total=$3 fallback=$4 s m; shift 4
  for s in "$@"; do
    grow "results/$from/base-s$s" "results/$name/base-s$s" ||
      { echo "queue: copy failed, skipped for now" >&2; continue; }
    m=$(minutes_left "results/$name/base-s$s" "$total") || m=$fallback
    run "$m" "specs/$name.yaml" "results/$name" "base-s$s"
  done
}
# The order is what a session can finish; both lanes walk this list and skip a run the
# other lane holds. (Issue 11's comparison is complete: records/baselines.)
lane() {
  # Issue 9: the entropy-bonus config at 4M env-steps (specs/occluded_ent_long.yaml):
  # all five seeds finished (seeds 3 and 4, added to narrow the intervals, on 2026-12-25);
  # their records are complete, and a restored record is a finished run, so these steps
  # return at once.
  seeds occluded_ent_long 4000000 140 0 1 2 3 4
  # Self-play whose target negates only the team's tracking
  # (specs/occluded_selfplay_track.yaml): all three seeds finished on 2026-12-25.
  seeds occluded_selfplay_track 2000000 70 0 1 2
  # The entropy bonus for the team only in self-play (specs/occluded_selfplay_tent0.yaml),
  # the seventh self-play comparison with a sparring twin (occluded_critic_ent): all five
  # seeds finished on 2026-12-25 (seeds 3 and 4, added to both specs to narrow the
  # interval, with the twin's: level over five seeds); their records are complete.
  seeds occluded_selfplay_tent0 2000000 70 0 1 2 3 4
  seeds occluded_critic_ent 2000000 70 3 4
  # Self-play against a target that knows where the pursuers are
  # (specs/occluded_selfplay_oracle.yaml): does a harder learned opponent make the
  # self-play team reach its sparring twin (occluded_critic_ent) against evasive? Seeds 0
  # and 1 finished on 2026-12-25 (no, twice); seed 2 is still to train.
  seeds occluded_selfplay_oracle 2000000 70 0 1 2
  # The team-only entropy self-play config at 4M env-steps
  # (specs/occluded_selfplay_tent0_long.yaml), beside its sparring twin at 4M
  # (occluded_ent_long): each seed grows from its 2M run folder when that is still here.
  # Seeds 0 and 1 finished on 2026-12-25 (both teams worse than at 2M); seed 3 was
  # stopped at once for the slower-target test, and it and seeds 2 and 4 are still to train.
  grown occluded_selfplay_tent0 occluded_selfplay_tent0_long 4000000 140 0 1 2 3 4
  # A target that learns at a quarter of the team's rates in self-play
  # (specs/occluded_selfplay_slowtarget.yaml): does the team then reach its sparring twin?
  # All three seeds finished on 2026-12-25 (no: the team worse); their records are complete.
  seeds occluded_selfplay_slowtarget 2000000 70 0 1 2
  # (The entropy config's self-play with the opponent pool, specs/occluded_league_ent.yaml,
  # finished on 2026-12-25: its record is complete, the fifth comparison with a sparring
  # twin and another loss for the self-play team.)
  # The entropy config's self-play twin (specs/occluded_selfplay_ent.yaml), the fourth
  # self-play comparison with a sparring twin (occluded_critic_ent), finished 2026-12-25
  # (its record is complete: a loss for the self-play team, as two of the three before).
  seeds occluded_selfplay_ent 2000000 70 0 1 2
  # (The shared sighting, its self-play twin and the entropy bonus at 2M finished on
  # 2026-12-23: their records are complete.)
  # (The faster critic's self-play twin finished on 2026-12-24: its record is complete, the
  # self-play team's third comparison with a sparring twin, one tie and two losses.)
  # The UAV's map at 0.5 m cells (specs/occluded_fine_map.yaml): with its 1 m cells no
  # scripted stop rule passes greedy_pursuit, with 0.5 m cells one does (BENCHMARKS.md).
  # Seed 0 finished on 2026-12-24 with no gain over the 1 m map, so the self-play
  # comparison above goes first; seeds 1 and 2 resume from their checkpoints.
  for s in 0 1 2; do
    m=$(minutes_left "results/occluded_fine_map/base-s$s" 2000000 $((${RATE:-600} * 320 / 600))) || m=120
    run "$m" specs/occluded_fine_map.yaml results/occluded_fine_map "base-s$s"
  done
  # The faster critic at 4M env-steps (seed 0's training return peaked at 2.4-2.8M, then
  # fell back): 2M more from its 2M run when that is still here, else all 4M.
  grown occluded_critic occluded_critic_long 4000000 140 1 2
  for s in 0 1 2; do run 130 specs/occluded_long.yaml results/occluded_long "base-s$s"; done
}
# Issue 9's scores of a sweep's finished runs, while their checkpoints exist (a record has
# none): the contest (`bench contest`, the episodes of BENCHMARKS' tables) and each learned
# target against `greedy_pursuit`, kept in records/NAME beside the runs' records.
score_contest() {  # NAME [RUN_NAME]: every finished run of the sweep, or only RUN_NAME
  local out=records/$1 runs
  runs=$($BIN/python - "$1" "${2:-}" <<'PY'
import sys
from pathlib import Path
from needsrl.experiments.sweep import load_spec, plan, run_status
d, only = Path("results") / sys.argv[1], sys.argv[2]
print(" ".join(str(d / r.name) for r in plan(load_spec(d / "sweep.yaml"))
               if (not only or r.name == only) and (d / r.name / "checkpoint.pt").exists()
               and run_status(d / r.name, r.config)[1]))
PY
  ) || return 1
  [ -n "$runs" ] || return 0
  mkdir -p "$out"
  for run in $runs; do  # each file is written once, whole (tmp, then mv); a failure is said
    local name
    name=$(basename "$run")
    keep "$out/contest-$name.md" $BIN/needsrl bench contest --runs "$run"
    keep "$out/target-vs-greedy-$name.json" \
      $BIN/needsrl evaluate "$run" --team greedy_pursuit --episodes 500 --json
  done
}
keep() {  # FILE COMMAND...: COMMAND's output in FILE, unless FILE is there already
  local f=$1; shift
  [ ! -e "$f" ] || return 0
  local tmp="$f.tmp.$BASHPID"  # one per lane: both may score the same run
  if "$@" > "$tmp"; then mv "$tmp" "$f"; else echo "queue: $* failed" >&2; rm -f "$tmp"; fi
}
if [ "${LANES:-2}" = 1 ]; then
  lane
else
  lane &
  lane1=$!
  sleep 120  # by then lane 1 holds its run: this lane takes the next one
  lane
  wait $lane1
fi
# The lanes are done (or END is near). Each run was recorded as it finished; once more,
# in case a step was cut short. Stopped by the stop file, the queue ends here.
[ ! -e "$STOP" ] || exit 0
for name in $SWEEPS; do
  [ -e results/$name/sweep.yaml ] || continue
  score_contest $name || echo "queue: scoring $name failed" >&2
  record results/$name records/$name
done
