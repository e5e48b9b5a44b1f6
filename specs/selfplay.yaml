# Issue 9, "self-play makes both sides better": the paper's setting, no scripted opponent
# in any world (sparring_fraction 0; target_sparring_fraction is 0 by default), at the
# budget and seeds of Fig. 4's All-Needs runs (results/fig4), which spar in a quarter of
# their worlds. Compare with `needsrl evaluate RUN --target evasive` and
# `needsrl evaluate RUN --team greedy_pursuit` on both sweeps' runs.
name: selfplay
base:
  total_env_steps: 2000000
  sparring_fraction: 0.0
seeds: [0, 1, 2]
