"""The comparison's settings and job pool (``needsrl reproduce baselines``): BenchMARL's
recipe as BenchMARL's own defaults, refusals by name, and the pool's failures and Ctrl-C
(the torchrl extra with BenchMARL; CI installs it)."""

from __future__ import annotations

import math
import operator
import time
from pathlib import Path

import pytest

from needsrl.configs import InputError, check
from needsrl.experiments import baselines
from needsrl.interop.benchmarl_task import make_experiment
from needsrl.training.config import TrainConfig


@pytest.mark.parametrize("method", ["ippo", "mappo"])
def test_the_benchmarl_recipe_is_benchmarls_own_defaults_but_the_discount(method, tmp_path):
    from benchmarl.algorithms import algorithm_config_registry
    from benchmarl.experiment import ExperimentConfig

    exp, algo = ExperimentConfig.get_from_yaml(), algorithm_config_registry[method].get_from_yaml()
    recipe = baselines.BENCHMARL_RECIPE
    assert recipe["frames_per_batch"] == exp.on_policy_collected_frames_per_batch
    assert recipe["n_envs"] == exp.on_policy_n_envs_per_worker
    assert recipe["algorithm_overrides"] == {"lmbda": algo.lmbda}
    for name, value in recipe["experiment"].items():
        assert value == (TrainConfig().gamma if name == "gamma" else getattr(exp, name)), name
    assert exp.gamma != TrainConfig().gamma  # the one setting taken from needsrl
    # make_experiment builds exactly that: the settings reach BenchMARL's config.
    settings = baselines.benchmarl_settings(method, 0, 12_000)
    built = make_experiment(**settings, folder=tmp_path).config
    assert (built.on_policy_n_minibatch_iters, built.lr, built.gamma) == (45, 5e-5, 0.9)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"seeds": (0,)}, "seeds: got \\(0,\\)"),
        ({"seeds": (1, 1)}, "seeds: got \\(1, 1\\)"),
        ({"env_steps": 0}, "env_steps: got 0"),
        ({"workers": 0}, "workers: got 0"),
        ({"episodes": 0}, "episodes: got 0"),
    ],
)
def test_bad_comparison_settings_are_refused_by_name(tmp_path, kwargs, field):
    with pytest.raises(InputError, match=field):
        baselines.run_baselines(tmp_path / "out", **kwargs)
    assert not (tmp_path / "out").exists()


def test_jobs_run_side_by_side_and_failures_are_named():
    jobs = [("add", operator.add, (1, 2)), ("pow", pow, (2, 10))]
    assert baselines.run_jobs(jobs, workers=2, progress=False) == {"add": 3, "pow": 1024}
    bad = [*jobs, ("refused", check, (False, "field", "something", 1))]
    with pytest.raises(InputError, match="1 of 3 jobs failed: refused: field: got 1"):
        baselines.run_jobs(bad, workers=1, progress=False)
    with pytest.raises(ValueError, match="math domain error"):
        baselines.run_jobs([*bad, ("bug", math.sqrt, (-1.0,))], workers=1, progress=False)


def _stopped_by_ctrl_c(started: Path) -> None:
    started.touch()
    raise KeyboardInterrupt  # what a pool job does when Ctrl-C reaches it


def _running_past(started: Path) -> None:
    deadline = time.monotonic() + 120
    while not started.exists():  # the other worker may still be importing this module
        assert time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(0.5)  # the other job has stopped: the pool hands this worker its next job


def test_ctrl_c_in_one_job_starts_no_queued_job(tmp_path):
    """The pool hands a worker its next job before the parent hears of the Ctrl-C; that
    job must not start (it did before the pool's stop event)."""
    started = tmp_path / "started"
    late = [tmp_path / "late1", tmp_path / "late2"]
    jobs = [
        ("stopped", _stopped_by_ctrl_c, (started,)),
        ("running", _running_past, (started,)),
        *[(p.name, Path.touch, (p,)) for p in late],
    ]
    with pytest.raises(KeyboardInterrupt):
        baselines.run_jobs(jobs, workers=2, progress=False)
    assert [p.name for p in late if p.exists()] == []
