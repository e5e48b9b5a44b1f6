"""Bad configs, actions and arguments fail early and by name; dropped worlds free Bullet."""

from __future__ import annotations

import gc
import sys

import numpy as np
import pybullet as p
import pytest

import needsrl
from needsrl import EnvConfig, make_env, make_vector_env
from needsrl.configs import InputError, apply_overrides
from needsrl.world.layout import fixed_layout, sample_free_point


def ring_layout(half: float, open_half: float) -> tuple[tuple[float, float, float, float], ...]:
    """Low squares that fill a ``2 half`` arena except an open square ``2 open_half`` wide.

    Corner squares, and edge squares that overlap them: no gap lets free space out.
    """
    side = half - open_half
    c = open_half + side / 2
    o = max(open_half - side / 2, 0.0)  # edge squares at +-o cover the open square's side
    assert o <= side / 2
    spots = {(x, y) for x in (-c, c) for y in (-c, c)}
    spots |= {(x, y) for e in (-c, c) for m in (-o, o) for x, y in ((e, m), (m, e))}
    return tuple((x, y, side, 1.0) for x, y in sorted(spots))


# --- 1. spawns that find no valid start raise, naming the fields ------------------------------
def test_no_far_enough_destination_raises_naming_the_field():
    # Free starts fill a 6.9 m square (diagonal 9.76 m): no destination 10 m away.
    env = make_env(arena_size=20.0, layout=ring_layout(10.0, 4.25), destination_min_distance=10.0)
    with pytest.raises(InputError, match="^destination_min_distance.*layout") as err:
        env.reset(seed=0)
    assert "allowed" in str(err.value)
    env.close()


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        # Free starts fill a 0.9 m square: the UGV and the target would overlap.
        (
            dict(
                arena_size=10.0,
                layout=ring_layout(5.0, 1.25),
                team_spawn_distance=(0.0, 1.5),
                target_spawn_distance=(0.0, 1.5),
                destination_min_distance=0.0,
            ),
            "^team_spawn_distance / target_spawn_distance",
        ),
        # The UGV's ring (9.9 to 10 m from the UAV) never meets the 6.9 m free square.
        (
            dict(
                arena_size=20.0,
                layout=ring_layout(10.0, 4.25),
                team_spawn_distance=(9.9, 10.0),
                destination_min_distance=5.0,
            ),
            "team_spawn_distance",
        ),
    ],
    ids=["ugv_and_target_cannot_start_apart", "blocked_spawn_rings"],
)
def test_spawns_that_cannot_be_met_raise_naming_the_fields(overrides, match):
    env = make_env(**overrides)
    with pytest.raises(InputError, match=match):
        env.reset(seed=0)
    env.close()


def test_sample_free_point_names_the_config():
    cfg = EnvConfig(arena_size=20.0, layout=ring_layout(10.0, 4.25), destination_min_distance=5)
    layout = fixed_layout(cfg)
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match="^layout / n_obstacles.*allowed"):
        sample_free_point(layout, rng, 5.0)
    with pytest.raises(InputError, match="team_spawn_distance.*allowed"):
        sample_free_point(layout, rng, 0.8, np.zeros(2), (9.9, 10.0), field="team_spawn_distance")


# --- 2. configs that cannot keep the start guarantees are refused -------------------------------
@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"layout": [[0, 0, 38, 1]]}, "layout"),
        ({"destination_min_distance": 45}, "destination_min_distance"),
        ({"destination_min_distance": 20.5}, "destination_min_distance"),
        (
            {"team_spawn_distance": (0, 0.4), "target_spawn_distance": (0, 0.4)},
            "team_spawn_distance / target_spawn_distance",
        ),
    ],
)
def test_unkeepable_start_configs_are_refused(overrides, field):
    with pytest.raises(InputError) as err:
        apply_overrides(EnvConfig(), overrides)
    msg = str(err.value)
    assert msg.startswith(field) and "allowed" in msg, msg


def test_destination_bound_is_half_the_arena():
    with pytest.raises(InputError, match="arena_size / 2 = 20 m"):
        EnvConfig(destination_min_distance=45.0)


@pytest.mark.parametrize(
    "overrides",
    [
        {"destination_min_distance": 20.0},  # the largest allowed
        {"team_spawn_distance": (0.0, 1.6), "target_spawn_distance": (0.0, 1.6)},  # 22% apart
        {"team_spawn_distance": (1.6, 1.6), "target_spawn_distance": (0.0, 0.0)},  # always apart
    ],
)
def test_allowed_boundary_configs_keep_the_start_guarantees(overrides):
    env = make_env(**overrides)
    cfg = env.config
    margin = cfg.ugv.radius + cfg.collision_distance
    for seed in range(200):
        env.reset(seed=seed)
        p_, dest = env.core.pos[0], env.core.destination[0]
        assert (env.core.layouts[0].clearance(p_) >= margin - 1e-9).all()
        assert np.hypot(*(p_[1] - p_[2])) >= 2 * margin - 1e-9
        assert np.hypot(*(dest - p_[2])) >= cfg.destination_min_distance - 1e-9
    env.close()


# --- 3. Bullet clients: finalisers and a bound on num_envs --------------------------------------
def rss_mb() -> float:
    """Resident memory now (VmRSS; ru_maxrss would be the peak)."""
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) / 1024 for line in f if line.startswith("VmRSS:"))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/status")
def test_dropped_envs_free_their_bullet_clients():
    warm = make_env()
    warm.reset(seed=0)
    warm.close()
    gc.collect()
    start = rss_mb()
    for i in range(300):
        env = make_env()
        env.reset(seed=i)
        del env  # no close(): the finaliser must disconnect its client
        if i % 50 == 49:  # about 28 MB per leaked client: stop early when leaking
            gc.collect()
            assert rss_mb() - start < 100, f"{i + 1} dropped envs: +{rss_mb() - start:.0f} MB"
    gc.collect()
    assert rss_mb() - start < 100


def connected(client: int) -> bool:
    return bool(p.getConnectionInfo(physicsClientId=client)["isConnected"])


def test_dropped_world_disconnects_and_close_is_idempotent():
    from needsrl.world.physics import BulletWorld

    world = BulletWorld(EnvConfig())
    client = world.client
    assert connected(client)
    del world
    gc.collect()
    assert not connected(client)
    env = make_env()
    env.reset(seed=0)
    client = env.core.physics[0].client
    env.close()
    env.close()
    assert not connected(client)


def test_dropped_subprocess_vector_env_stops_its_workers():
    venv = make_vector_env(EnvConfig(max_steps=5), 2, workers=1)
    venv.reset(seed=0)
    proc = venv._procs[0]
    del venv
    gc.collect()
    proc.join(timeout=10)
    assert not proc.is_alive() and proc.exitcode == 0


def test_worker_spawn_error_reaches_the_parent_by_name():
    venv = make_vector_env(
        EnvConfig(arena_size=20.0, layout=ring_layout(10.0, 4.25), destination_min_distance=10.0),
        2,
        workers=1,
    )
    with pytest.raises(InputError, match="^destination_min_distance"):
        venv.reset(seed=0)
    venv.close()
    venv.close()  # idempotent


@pytest.mark.parametrize(("num_envs", "workers"), [(100_000, 0), (1001, 0), (100_000, 100)])
def test_num_envs_has_an_upper_bound(num_envs, workers):
    with pytest.raises(InputError, match="^num_envs.*allowed.*Bullet"):
        needsrl.VectorTrackingEnv(EnvConfig(), num_envs, workers=workers)


# --- 4. vector actions must be (N, 2) ---------------------------------------------------------
@pytest.mark.parametrize("shape", [(2, 3), (6,), (3, 2, 1), (1, 6)])
def test_vector_env_refuses_actions_of_other_shapes(shape):
    venv = make_vector_env(EnvConfig(max_steps=5), 3)
    venv.reset(seed=0)
    actions = {a: np.zeros((3, 2)) for a in venv.possible_agents}
    actions["ugv_0"] = np.zeros(shape)
    with pytest.raises(InputError, match=r"ugv_0.*\(3, 2\)"):
        venv.step(actions)
    venv.close()


def test_single_world_takes_2_or_1_by_2():
    env = make_env(max_steps=5)
    env.reset(seed=0)
    env.step({"uav_0": [0.0, 0.0], "ugv_0": [[0.5, 0.0]], "target_0": np.zeros(2)})
    with pytest.raises(InputError, match=r"uav_0.*\(1, 2\) or \(2,\)"):
        env.step({"uav_0": [[0.0], [0.0]], "ugv_0": [0, 0], "target_0": [0, 0]})
    env.close()
    venv = make_vector_env(EnvConfig(max_steps=5), 1)
    venv.reset(seed=0)
    venv.step({a: np.zeros(2) for a in venv.possible_agents})
    venv.close()


# --- 5. the benchmark's MPE yardstick ---------------------------------------------------------
def test_simple_tag_yardstick_runs_on_the_installed_mpe2():
    from needsrl.bench.env_bench import bench_simple_tag

    rate = bench_simple_tag(0.05)
    assert "simple_tag_v" in rate.name and rate.steps > 0


def test_missing_yardstick_is_an_error_not_a_skip(monkeypatch):
    from needsrl.bench.env_bench import bench_simple_tag

    for name in ["mpe2", *(m for m in sys.modules if m.startswith("mpe2."))]:
        monkeypatch.setitem(sys.modules, name, None)  # makes the import fail, cached or not
    with pytest.raises(InputError, match=r"bench.*extra"):
        bench_simple_tag(0.05)


# --- 6. bench maps arguments ------------------------------------------------------------------
@pytest.mark.parametrize(("kwargs", "name"), [({"layouts": 0}, "layouts"), ({"poses": 0}, "poses")])
def test_map_agreement_needs_a_layout_and_a_pose(kwargs, name):
    from needsrl.sensing.check import map_agreement

    with pytest.raises(InputError, match=f"^{name} \\(--{name}\\).*allowed"):
        map_agreement(EnvConfig(), **kwargs)


def test_bench_maps_layouts_0_is_one_line(capsys):
    from needsrl.cli.main import main

    try:  # refused by map_agreement (exit code 2) or by the argument parser (SystemExit 2)
        code = main(["bench", "maps", "--layouts", "0"])
    except SystemExit as exit_:
        code = exit_.code
    assert code == 2
    err = capsys.readouterr().err
    assert "--layouts" in err and "Traceback" not in err
