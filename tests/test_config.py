"""EnvConfig validation: bad values name the field and what is allowed."""

from __future__ import annotations

import json

import pytest

from needsrl import EnvConfig, make_env
from needsrl.configs import apply_overrides, load_yaml, parse_cli_overrides, save_yaml, to_dict


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"uav.obs_range": -1.0}, "uav.obs_range"),
        ({"comm_range": 0.0}, "comm_range"),
        ({"physics_dt": 0.03}, "physics_dt"),
        ({"target_policy": "teleport"}, "target_policy"),
        ({"n_obstacles": 400}, "n_obstacles"),
        ({"max_steps": 0}, "max_steps"),
        ({"low_obstacle_height": [0.5, 2.9]}, "low_obstacle_height"),
        ({"tall_obstacle_height": [3.1, 6.0]}, "tall_obstacle_height"),
        ({"obstacle_side": [3.0, 1.0]}, "obstacle_side"),
        ({"ugv.need_weights": [1.0, 0.0, 1.0]}, "ugv.need_weights"),
        ({"target_spawn_distance": [3.0, 12.0]}, "target_spawn_distance"),
        ({"ugv.fov_deg": 400.0}, "ugv.fov_deg"),
        ({"layout": [[0.0, 0.0, 2.0, 3.0]]}, "layout[0]"),  # height in the UAV's band
        ({"layout": [[19.5, 0.0, 2.0, 1.0]]}, "layout[0]"),  # outside the arena
        ({"max_steps": 10.5}, "max_steps"),
        ({"no_such_field": 1}, "no_such_field"),
    ],
)
def test_bad_values_name_the_field(overrides, field):
    with pytest.raises(ValueError) as err:
        apply_overrides(EnvConfig(), overrides)
    msg = str(err.value)
    assert msg.startswith(field), msg
    assert "allowed" in msg, msg


def test_constructor_validates_directly():
    with pytest.raises(ValueError, match="physics_dt.*divisor of decision_dt"):
        EnvConfig(decision_dt=0.1, physics_dt=0.03)
    with pytest.raises(ValueError, match="render_mode"):
        make_env(render_mode="human")


def test_make_env_overrides_reach_nested_fields():
    env = make_env(max_steps=7, uav={"max_speed": 3.0}, **{"ugv.obs_range": 2.5})
    assert env.config.max_steps == 7
    assert env.config.uav.max_speed == 3.0 and env.config.ugv.obs_range == 2.5
    env.close()


def test_yaml_round_trip_and_errors(tmp_path):
    cfg = apply_overrides(EnvConfig(), {"n_obstacles": 9, "target.max_speed": 1.5})
    path = tmp_path / "env.yaml"
    save_yaml(cfg, path)
    assert load_yaml(EnvConfig, path) == cfg
    path.write_text("arena_size: [1, 2\n")
    with pytest.raises(ValueError, match="env.yaml"):
        load_yaml(EnvConfig, path)
    path.write_text("comm_range: -3\n")
    with pytest.raises(ValueError, match="env.yaml: comm_range"):
        load_yaml(EnvConfig, path)
    path.write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match="mapping"):
        load_yaml(EnvConfig, path)


def test_cli_overrides_parse_yaml_scalars():
    assert parse_cli_overrides(["max_steps=50", "layout=null", "uav.need_weights=[1, 2, 3]"]) == {
        "max_steps": 50,
        "layout": None,
        "uav.need_weights": [1, 2, 3],
    }
    with pytest.raises(ValueError, match="key=value"):
        parse_cli_overrides(["max_steps"])
    assert to_dict(EnvConfig())["uav"]["obs_range"] == 10.0


def test_exponent_floats_are_numbers_and_unsafe_tags_are_refused(tmp_path):
    # PyYAML's YAML 1.1 reads "1e-4" as a string; our loader reads it as the number it is.
    assert parse_cli_overrides(["critic_lr=1e-4", "x=-2E3"]) == {"critic_lr": 1e-4, "x": -2000.0}
    from needsrl.training.config import TrainConfig

    path = tmp_path / "train.yaml"
    path.write_text("critic_lr: 1e-4\n")
    assert load_yaml(TrainConfig, path).critic_lr == 1e-4
    path.write_text("seed: !!python/object/apply:os.getcwd []\n")
    with pytest.raises(ValueError, match="train.yaml: cannot read config"):
        load_yaml(TrainConfig, path)


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: EnvConfig(arena_size=float("inf")), "arena_size"),
        (lambda: make_env(**{"uav.max_speed": float("inf")}), "uav.max_speed"),
        (lambda: make_env(**{"ugv.obs_range": float("inf")}), "ugv.obs_range"),
        (lambda: make_env(**{"target.need_weights": (1.0, float("inf"), 1.0)}), "need_weights"),
        (lambda: make_env(share_floor=float("inf")), "share_floor"),
        (lambda: make_env(goal_scale=float("nan")), "goal_scale"),
    ],
)
def test_non_finite_numbers_are_refused_by_name(build, field):
    with pytest.raises(ValueError, match=f"{field}.*finite"):
        build()


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"actor_lr": float("inf")}, "actor_lr"),
        ({"ent_coef": float("inf")}, "ent_coef"),
        ({"team_agent": {"init_log_std": float("nan")}}, "team_agent.init_log_std"),
    ],
)
def test_non_finite_training_settings_are_refused(overrides, field):
    from needsrl.configs import from_dict
    from needsrl.training.config import TrainConfig

    with pytest.raises(ValueError, match=f"{field}.*finite"):
        from_dict(TrainConfig, overrides)


def test_cached_json_computes_once_and_again_when_stale_or_torn(tmp_path):
    from needsrl.configs import cached_json

    path, calls = tmp_path / "cache.json", []

    def compute():
        calls.append(1)
        return {"score": len(calls)}

    assert cached_json(path, {"episodes": 5}, compute, "record") == {"score": 1}
    assert cached_json(path, {"episodes": 5}, compute, "record") == {"score": 1}  # kept
    assert cached_json(path, {"episodes": 6}, compute, "record") == {"score": 2}  # stale key
    for torn in ('{"key": {"epis', "[1, 2]", ""):  # cut by a crash, foreign, empty
        path.write_text(torn)
        assert cached_json(path, {"episodes": 6}, compute, "record")["score"] == len(calls)
    assert len(calls) == 5
    assert json.loads(path.read_text()) == {"key": {"episodes": 6}, "record": {"score": 5}}


def test_json_text_writes_an_undefined_interval_as_null():
    import json

    import numpy as np

    from needsrl.configs import json_text

    value = {"low": float("nan"), "high": np.float64("inf"), "rows": [1.5, (float("-inf"), 2)]}
    text = json_text(value)
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"low": None, "high": None, "rows": [1.5, [None, 2]]}


def test_an_atomic_write_that_fails_leaves_the_old_file_and_no_temporary(tmp_path):
    from needsrl.configs import write_atomic, write_text_atomic

    path = tmp_path / "record.json"
    write_text_atomic(path, "old")

    def torn(f):
        f.write("half")
        raise KeyboardInterrupt  # killed mid-write

    with pytest.raises(KeyboardInterrupt):
        write_atomic(path, torn, "w")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["record.json"]
    write_text_atomic(path, "new")
    assert path.read_text() == "new" and len(list(tmp_path.iterdir())) == 1
