"""Tests of ``NeedsModel``: the needs, shares and rewards of a batch of worlds at once.

It is checked on a hand-made batch of two worlds (the arithmetic in ``hand_batch``'s
docstring) and, by hypothesis, against the per-world definitions of ``needsrl.needs.erg``
(Eqs. 1-7), which ``test_needs.py`` tests one by one.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from needsrl import EnvConfig, RobotConfig
from needsrl.env.needs_step import CONTACT_GAP, NeedsModel
from needsrl.needs import (
    existence_need,
    needs_reward,
    target_growth_need,
    target_relatedness_need,
    team_growth_need,
    team_relatedness_need,
)

INF = math.inf
FEW = settings(max_examples=60, deadline=None)
clearance = st.one_of(st.floats(-1.0, 20.0, allow_nan=False), st.just(INF))

# The hand batch was computed for a UGV best distance of 1 m; pin it, whatever the default.
HAND_CONFIG = EnvConfig(ugv=RobotConfig(max_speed=2.0, obs_range=2.0, best_distance=1.0))


def hand_batch():
    """Two hand-made worlds (HAND_CONFIG) and the needs expected for them.

    World 0: UAV one hazard at 0.2 (< 0.5) -> N_E = -1; UGV none close -> 0; target 0.005
    and 0.3 -> -2 (and in contact). Team distance 4 -> N_R = 1/4 for both. UAV 7 m from the
    target in view -> 1 - 2*5/10 = 0; UGV 1.5 m in view -> 1 - 2*0.5/2 = 0.5; target
    N_R = -(0 + 0.5) = -0.5; destination 7.5 m -> 1 - 2*7.5/30 = 0.5.
    World 1: UGV clearance exactly 0.01 -> N_E = -1 and in contact; team distance 20 >= 15
    -> N_R = 0; UAV at d* = 2 in view -> 1; UGV 5 m out of view -> -1; target N_R =
    -(1 - 1) = 0; destination 40 m -> -1.
    """
    clearances = np.array(
        [
            [[0.2, 5.0, INF], [1.0, 2.0, 0.8], [CONTACT_GAP / 2, 0.3, 4.0]],
            [[INF, 9.0, INF], [CONTACT_GAP, 9.0, 9.0], [9.0, INF, 9.0]],
        ]
    )
    inputs = dict(
        clearances=clearances,
        team_distance=np.array([4.0, 20.0]),
        target_distance=np.array([[7.0, 1.5], [2.0, 5.0]]),
        in_view=np.array([[True, True], [True, False]]),
        destination_distance=np.array([7.5, 40.0]),
    )
    needs = np.array(
        [
            [[-1.0, 0.25, 0.0], [0.0, 0.25, 0.5], [-2.0, -0.5, 0.5]],
            [[0.0, 0.0, 1.0], [-1.0, 0.0, -1.0], [0.0, 0.0, -1.0]],
        ]
    )
    return inputs, needs


def test_needs_model_needs():
    inputs, expect = hand_batch()
    step = NeedsModel(HAND_CONFIG)(**inputs)
    assert step.needs.shape == (2, 3, 3)
    np.testing.assert_allclose(step.needs[:, :, 0], expect[:, :, 0])
    np.testing.assert_allclose(step.needs[:, :, 1], expect[:, :, 1])
    np.testing.assert_allclose(step.needs[:, :, 2], expect[:, :, 2])


def test_needs_model_shares():
    inputs, _ = hand_batch()
    step = NeedsModel(HAND_CONFIG)(**inputs)
    assert step.shares.shape == (2, 3, 3)
    assert np.all(step.shares >= 0)
    np.testing.assert_allclose(step.shares.sum(-1), np.ones((2, 3)), atol=1e-12)
    # World 0, UAV: needs (-1, 0.25, 0) -> deficits (0.5, 0.75, 0.5); weights (1, 0.5, 1),
    # floor 0.05: (0.55, 0.425, 0.55) / 1.525.
    np.testing.assert_allclose(step.shares[0, 0], np.array([0.55, 0.425, 0.55]) / 1.525)
    # World 1, target: needs (0, 0, -1) -> deficits (0, 0.5, 1) -> (0.05, 0.3, 1.05) / 1.4.
    np.testing.assert_allclose(step.shares[1, 2], np.array([0.05, 0.3, 1.05]) / 1.4)


def test_needs_model_rewards_eq6_eq7():
    cfg = HAND_CONFIG
    inputs, _ = hand_batch()
    step = NeedsModel(cfg)(**inputs)
    n = step.needs
    w = [cfg.uav.need_weights, cfg.ugv.need_weights, cfg.target.need_weights]
    for b in range(2):
        r = [sum(w[i][k] * n[b, i, k] for k in range(3)) for i in range(3)]
        assert step.rewards[b, 0] == pytest.approx(r[0])  # Eq. 6, UAV
        assert step.rewards[b, 1] == pytest.approx(r[1])  # Eq. 6, UGV
        assert step.rewards[b, 2] == pytest.approx(-(r[0] + r[1]) + r[2])  # Eq. 7
    # With the default weights (1, 0.5, 1):
    # world 0: UAV -1 + 0.125 + 0 = -0.875; UGV 0 + 0.125 + 0.5 = 0.625;
    #          target -(-0.25) + (-2 - 0.25 + 0.5) = 0.25 - 1.75 = -1.5.
    # world 1: UAV 1; UGV -1 + 0 - 1 = -2; target -(-1) + (0 + 0 - 1) = 0.
    np.testing.assert_allclose(step.rewards, [[-0.875, 0.625, -1.5], [1.0, -2.0, 0.0]])


def test_the_target_may_negate_only_the_teams_tracking_terms():
    import dataclasses

    ugv = dataclasses.replace(HAND_CONFIG.ugv, need_weights=(1.0, 0.5, 2.0))  # eps_1 != eps_2
    cfg = dataclasses.replace(HAND_CONFIG, target_zero_sum="tracking", ugv=ugv)
    inputs, _ = hand_batch()
    total = NeedsModel(dataclasses.replace(cfg, target_zero_sum="total"))(**inputs)
    tracking = NeedsModel(cfg)(**inputs)
    n = tracking.needs
    w = [cfg.uav.need_weights, cfg.ugv.need_weights, cfg.target.need_weights]
    np.testing.assert_allclose(tracking.needs, total.needs)
    np.testing.assert_allclose(tracking.rewards[:, :2], total.rewards[:, :2])  # the team's
    for b in range(2):
        own = sum(w[2][k] * n[b, 2, k] for k in range(3))
        team_growth = w[0][2] * n[b, 0, 2] + w[1][2] * n[b, 1, 2]
        assert tracking.rewards[b, 2] == pytest.approx(-team_growth + own)
    # World 0's UAV has a hazard near (N_E = -1): the full zero-sum term carries it.
    assert total.rewards[0, 2] != pytest.approx(tracking.rewards[0, 2])
    alone = NeedsModel(dataclasses.replace(cfg, target_zero_sum="none"))(**inputs)
    for b in range(2):  # no zero-sum term: the target's own needs only
        assert alone.rewards[b, 2] == pytest.approx(sum(w[2][k] * n[b, 2, k] for k in range(3)))
    with pytest.raises(ValueError, match="target_zero_sum"):
        dataclasses.replace(HAND_CONFIG, target_zero_sum="growth")


def test_needs_model_in_contact():
    inputs, _ = hand_batch()
    step = NeedsModel(HAND_CONFIG)(**inputs)
    # World 0: target min clearance 0.005 <= 0.01; UAV 0.2 and UGV 0.8 are not.
    # World 1: UGV exactly 0.01 (<= is inclusive); the others are 9 or more away.
    np.testing.assert_array_equal(step.in_contact, [[False, False, True], [False, True, False]])


def test_needs_model_clearances():
    model = NeedsModel(EnvConfig())  # all radii 0.3
    box = np.array([[[1.0, 2.0], [0.5, 0.2], [3.0, 0.1]]])
    hits = np.array([[[True, False], [True, True], [True, True]]])
    pos = np.array([[[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]]])
    c = model.clearances(box, hits, pos)
    # Boxes: distance - own radius; a box the robot cannot hit (UAV over a low one) is inf.
    # Last column: UGV-target gap 1 - 0.3 - 0.3 = 0.4; never a hazard for the UAV (inf).
    expect = [[[0.7, INF, INF], [0.2, -0.1, 0.4], [2.7, -0.2, 0.4]]]
    np.testing.assert_allclose(c, expect)


@FEW
@given(
    hnp.arrays(np.float64, (3, 3, 4), elements=clearance),
    hnp.arrays(np.float64, 3, elements=st.floats(0.0, 30.0)),
    hnp.arrays(np.float64, (3, 2), elements=st.floats(0.0, 30.0)),
    hnp.arrays(np.bool_, (3, 2)),
    hnp.arrays(np.float64, 3, elements=st.floats(0.0, 60.0)),
)
def test_needs_model_matches_erg_per_world(clearances, team_d, target_d, view, dest_d):
    cfg = EnvConfig()
    step = NeedsModel(cfg)(clearances, team_d, target_d, view, dest_d)
    robots = (cfg.uav, cfg.ugv, cfg.target)
    for b in range(3):
        g = [
            team_growth_need(target_d[b, i], view[b, i], r.obs_range, r.best_distance)
            for i, r in enumerate(robots[:2])
        ]
        rel = team_relatedness_need(team_d[b], cfg.comm_range, cfg.safety_distance)
        expect = np.array(
            [
                [existence_need(clearances[b, 0], cfg.collision_distance), rel, g[0]],
                [existence_need(clearances[b, 1], cfg.collision_distance), rel, g[1]],
                [
                    existence_need(clearances[b, 2], cfg.collision_distance),
                    target_relatedness_need(np.array(g)),
                    target_growth_need(dest_d[b], cfg.goal_scale),
                ],
            ]
        )
        np.testing.assert_allclose(step.needs[b], expect)
        r = [needs_reward(expect[i], robots[i].need_weights) for i in range(3)]
        np.testing.assert_allclose(step.rewards[b], [r[0], r[1], r[2] - r[0] - r[1]])
        assert abs(step.shares[b].sum(-1) - 1).max() <= 1e-9
