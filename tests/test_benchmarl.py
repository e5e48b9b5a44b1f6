"""BenchMARL's IPPO and MAPPO on the tracking world (the torchrl extra; CI installs it)."""

from __future__ import annotations

import math

import pytest
import torch
from benchmarl.experiment import Callback  # no skip: a missing extra must fail here

from needsrl.configs import InputError
from needsrl.env.global_state import state_size
from needsrl.interop.benchmarl_task import (
    TrackingTask,
    env_config,
    make_experiment,
    read_curve,
    read_scalar,
)

MAX_STEPS = 10
TINY = {
    # 2 worlds x 10 steps a batch: every batch ends two episodes; 2 batches; one minibatch
    # pass of 2 minibatches per batch.
    "frames_per_batch": 2 * MAX_STEPS,
    "n_envs": 2,
    "env_steps": 4 * MAX_STEPS,
    "experiment": {"on_policy_n_minibatch_iters": 1, "on_policy_minibatch_size": MAX_STEPS},
}


class Seen(Callback):
    """What reached training: the minibatches' global state and the losses."""

    def __init__(self) -> None:
        super().__init__()
        self.states: list[torch.Tensor] = []
        self.losses: dict[str, list[float]] = {}

    def on_train_step(self, batch, group):
        if "state" in batch.keys():
            self.states.append(batch.get("state"))

    def on_train_end(self, training_td, group):
        for key, value in training_td.items():
            if key.startswith("loss_"):
                self.losses.setdefault(f"{group}/{key}", []).extend(value.flatten().tolist())


def _run(algorithm: str, tmp_path, **kwargs):
    seen = Seen()
    exp = make_experiment(algorithm, seed=0, folder=tmp_path, callbacks=[seen], **TINY, **kwargs)
    exp.run()
    return exp, seen


def _check_run(exp, seen, groups: list[str]) -> None:
    assert sorted(exp.group_map) == sorted(groups)
    assert set(seen.losses) >= {f"{g}/loss_{k}" for g in groups for k in ("objective", "critic")}
    assert all(math.isfinite(x) for xs in seen.losses.values() for x in xs)
    for g in groups:  # the CSV logs say the same
        assert all(
            math.isfinite(v)
            for v in read_scalar(exp.folder_name, f"train_{g}_loss_critic").values()
        )
    # Every batch ended episodes: a team return per batch, at BenchMARL's frame counts
    # (env-steps: 20 per batch of 2 worlds x 10 steps).
    steps, returns = read_curve(exp.folder_name)
    assert steps.tolist() == [20, 40] and all(math.isfinite(r) for r in returns)
    assert set(read_scalar(exp.folder_name, "tracking_episodes").values()) == {2.0}
    success = read_scalar(exp.folder_name, "tracking_success_rate").values()
    assert all(0.0 <= s <= 1.0 for s in success)


def test_ippo_trains_every_robot_on_flat_maps(tmp_path):
    exp, seen = _run("ippo", tmp_path, env={"max_steps": MAX_STEPS})
    _check_run(exp, seen, ["uav", "ugv", "target"])  # the paper's setting: the target learns
    critic = exp.losses["uav"].critic_network
    assert "state" not in critic.in_keys and ("uav", "observation", "map") in critic.in_keys
    assert exp.observation_spec["uav", "observation", "map"].shape == (1, 6 * 21 * 21)


def test_mappo_trains_the_team_with_a_cnn_and_the_global_state(tmp_path):
    env = {"max_steps": MAX_STEPS, "target_policy": "evasive", "scenario": "occluded"}
    exp, seen = _run("mappo", tmp_path, env=env, model="cnn")
    _check_run(exp, seen, ["uav", "ugv"])  # a scripted target: only the team learns
    for group in ("uav", "ugv"):
        assert exp.losses[group].critic_network.in_keys == ["state"]
    # The own map reaches BenchMARL's CNN channels-last; the state reached the critics.
    assert exp.observation_spec["ugv", "observation", "map"].shape == (1, 8, 17, 6)
    n = state_size(env_config(env))
    assert seen.states and all(s.shape[-1] == n for s in seen.states)
    assert all(bool(((s >= -1) & (s <= 1)).all()) for s in seen.states)


@pytest.mark.parametrize(
    ("config", "field"),
    [
        ({"max_stepz": 5}, "max_stepz: unknown field of EnvConfig"),
        ({"max_steps": 0}, "max_steps: got 0"),
        ({"uav.max_speed": -1.0}, "uav.max_speed: got -1.0"),
        ({"scenario": "foggy"}, "scenario: got 'foggy'"),
        ({"target_policy": "teleport"}, "target_policy: got 'teleport'"),
        ({"maps": "pixels"}, "maps: got 'pixels'"),
    ],
)
def test_a_bad_task_config_names_the_field(config, field):
    with pytest.raises(InputError, match=field.replace("(", r"\(")):
        TrackingTask.TRACKING.get_task(config)


def test_the_task_config_applies_the_scenario_preset_under_explicit_fields():
    task = TrackingTask.TRACKING.get_task({"scenario": "occluded", "n_obstacles": 25})
    cfg = task.env_config
    assert cfg.occluded and cfg.n_obstacles == 25 and cfg.tall_fraction == 0.75
    assert TrackingTask.TRACKING.get_task().env_config == env_config({})
