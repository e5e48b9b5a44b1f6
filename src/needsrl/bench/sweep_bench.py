"""``needsrl bench sweep``: what a local sweep's process pool delivers on this machine.

The same default-config run (one torch thread) is timed alone through ``run_sweep`` with one
worker, then two of them (two seeds) with two workers, back to back and ``repeats`` times
interleaved, so the machine's drift over the day cancels out of each ratio. The figure is
the sweep's env-steps per second with two workers over one: on a 2-core machine the goal
is >= 1.6 (issue 10). Both sides include what a sweep really pays (start-up, worker
processes, checkpoints); checkpoint selection is off so that only training is timed.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from needsrl.bench.env_bench import machine
from needsrl.experiments.sweep import SweepSpec, run_sweep
from needsrl.training.config import TrainConfig


def _timed(spec: SweepSpec, out: Path, workers: int) -> float:
    """Env-steps per second of the whole sweep, wall clock."""
    t0 = time.perf_counter()
    rows = run_sweep(spec, out, workers=workers, progress=False)
    seconds = time.perf_counter() - t0
    return sum(r["env_steps"] for r in rows) / seconds


def run_sweep_bench(updates: int = 20, repeats: int = 2) -> str:
    """The markdown report: per repeat, one worker's and two workers' env-steps/s."""
    steps = updates * TrainConfig().env_steps_per_update
    base = {"total_env_steps": steps, "select_every": 0}
    single = SweepSpec(name="bench-1", base=base, seeds=(0,))
    pair = SweepSpec(name="bench-2", base=base, seeds=(0, 1))
    tmp = Path(tempfile.mkdtemp(prefix="needsrl-sweep-bench-"))
    lines = [
        f"Machine: {machine()}",
        "",
        f"Default config, {steps:,} env-steps per run ({updates} updates), one torch thread "
        "per run, checkpoint selection off; wall clock of `run_sweep`.",
        "",
        "| repeat | 1 worker, 1 run: env-steps/s | 2 workers, 2 runs: env-steps/s | ratio |",
        "|---:|---:|---:|---:|",
    ]
    ratios = []
    try:
        for k in range(repeats):
            one = _timed(single, tmp / f"one-{k}", 1)
            two = _timed(pair, tmp / f"two-{k}", 2)
            ratios.append(two / one)
            lines.append(f"| {k + 1} | {one:,.0f} | {two:,.0f} | {two / one:.2f} |")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    lines += ["", f"Mean ratio: {np.mean(ratios):.2f} (goal on 2 cores: >= 1.6)."]
    return "\n".join(lines)
