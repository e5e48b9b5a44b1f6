"""Tests of the ERG needs (Eqs. 1-5), need shares and rewards (Eqs. 6-7).

Hand-computed cases carry their arithmetic in a comment; hypothesis checks the bounds,
shares, monotonicity and broadcasting that every definition in ``needsrl.needs.erg``
promises. ``NeedsModel``, the batched step, is tested in ``test_needs_model.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from needsrl import EnvConfig
from needsrl.needs import (
    existence_need,
    need_shares,
    needs_reward,
    target_deficits,
    target_growth_need,
    target_relatedness_need,
    target_reward,
    team_deficits,
    team_growth_need,
    team_relatedness_need,
)

INF = math.inf
FAST = settings(max_examples=200, deadline=None)
FEW = settings(max_examples=60, deadline=None)

# --- strategies ------------------------------------------------------------------------------

distance = st.floats(0.0, 100.0, allow_nan=False)
positive = st.floats(0.1, 50.0, allow_nan=False)
unit = st.floats(0.0, 1.0, allow_nan=False)
growth_value = st.floats(-1.0, 1.0, allow_nan=False)
clearance = st.one_of(st.floats(-1.0, 20.0, allow_nan=False), st.just(INF))
clearance_rows = hnp.arrays(np.float64, st.integers(0, 8), elements=clearance)
weights3 = hnp.arrays(np.float64, 3, elements=st.floats(0.01, 10.0, allow_nan=False))
deficits3 = hnp.arrays(np.float64, 3, elements=unit)
floor = st.floats(1e-3, 1.0, allow_nan=False)


# --- Eq. 1: existence -----------------------------------------------------------------------


def test_existence_counts_hazards_below_collision_distance():
    # D_coll = 0.5: 0.2 < 0.5 counts, 0.6 and 3.0 do not -> -(1) = -1.
    assert existence_need(np.array([0.2, 0.6, 3.0]), 0.5) == -1.0
    # 0.1, 0.49 and a penetration -0.2 count, 0.7 does not -> -3.
    assert existence_need(np.array([0.1, 0.49, -0.2, 0.7]), 0.5) == -3.0


def test_existence_zero_when_nothing_close():
    # 0.6, 3.0 and an unreachable hazard (inf) are all >= 0.5 -> 0.
    assert existence_need(np.array([0.6, 3.0, INF]), 0.5) == 0.0
    # No hazards at all: the empty sum is 0.
    assert existence_need(np.zeros(0), 0.5) == 0.0


def test_existence_exactly_at_collision_distance_not_counted():
    # The test is strict (<): a clearance of exactly D_coll = 0.5 is safe -> 0.
    assert existence_need(np.array([0.5, 0.5]), 0.5) == 0.0
    # Just below it counts: -1.
    assert existence_need(np.array([np.nextafter(0.5, 0.0)]), 0.5) == -1.0


# --- Eq. 2: team relatedness ----------------------------------------------------------------


def test_team_relatedness_inside_range():
    # d = 4 < D_comm = 15 and d > d_safety = 1: 1 / max(4, 1) = 0.25.
    assert team_relatedness_need(4.0, 15.0, 1.0) == pytest.approx(0.25)
    # d = 14.9, just inside the range: 1 / 14.9.
    assert team_relatedness_need(14.9, 15.0, 1.0) == pytest.approx(1 / 14.9)


def test_team_relatedness_below_safety_distance():
    # d = 0.5 < d_safety = 1: 1 / max(0.5, 1) = 1 / d_safety = 1.
    assert team_relatedness_need(0.5, 15.0, 1.0) == pytest.approx(1.0)
    # d = 0 with d_safety = 2: 1 / 2 = 0.5 (no division by zero).
    assert team_relatedness_need(0.0, 15.0, 2.0) == pytest.approx(0.5)


def test_team_relatedness_out_of_range():
    # d >= D_comm = 15: the indicator is 0 -> 0 (at exactly 15 too: the test is strict).
    assert team_relatedness_need(15.0, 15.0, 1.0) == 0.0
    assert team_relatedness_need(20.0, 15.0, 1.0) == 0.0


# --- Eq. 3: team growth ---------------------------------------------------------------------


def test_team_growth_uav():
    # UAV: D_obs = 10, d* = 2.
    # d = 2:   1 - 2 * |2 - 2| / 10 = 1.
    assert team_growth_need(2.0, True, 10.0, 2.0) == pytest.approx(1.0)
    # d = 7:   1 - 2 * 5 / 10 = 0.
    assert team_growth_need(7.0, True, 10.0, 2.0) == pytest.approx(0.0)
    # d = 4.5: 1 - 2 * 2.5 / 10 = 0.5; d = 0: 1 - 2 * 2 / 10 = 0.6.
    assert team_growth_need(4.5, True, 10.0, 2.0) == pytest.approx(0.5)
    assert team_growth_need(0.0, True, 10.0, 2.0) == pytest.approx(0.6)
    # d = 20:  max(1 - 2 * 18 / 10, -1) = max(-2.6, -1) = -1.
    assert team_growth_need(20.0, True, 10.0, 2.0) == pytest.approx(-1.0)


def test_team_growth_ugv():
    # UGV: D_obs = 2, d* = 1; d = 1.5: 1 - 2 * 0.5 / 2 = 0.5; d = 3: max(1 - 2, -1) = -1.
    assert team_growth_need(1.5, True, 2.0, 1.0) == pytest.approx(0.5)
    assert team_growth_need(3.0, True, 2.0, 1.0) == pytest.approx(-1.0)


@pytest.mark.parametrize("d", [0.0, 2.0, 7.0, 20.0])
def test_team_growth_out_of_view_is_minus_one(d):
    # Out of view the need is -1 whatever the distance (even at d* = 2).
    assert team_growth_need(d, False, 10.0, 2.0) == -1.0


# --- Eq. 4: target relatedness --------------------------------------------------------------


def test_target_relatedness_is_negated_team_growth():
    # -(0.5 + (-0.25)) = -0.25.
    assert target_relatedness_need(np.array([0.5, -0.25])) == pytest.approx(-0.25)
    # Both team robots at d*: -(1 + 1) = -2; both lost the target: -(-1 - 1) = 2.
    assert target_relatedness_need(np.array([1.0, 1.0])) == pytest.approx(-2.0)
    assert target_relatedness_need(np.array([-1.0, -1.0])) == pytest.approx(2.0)


def test_target_relatedness_from_team_growth():
    # UAV d = 7 (growth 0), UGV d = 1.5 (growth 0.5): -(0 + 0.5) = -0.5.
    g = team_growth_need(
        np.array([7.0, 1.5]), np.array([True, True]), np.array([10.0, 2.0]), np.array([2.0, 1.0])
    )
    assert target_relatedness_need(g) == pytest.approx(-0.5)


# --- Eq. 5: target growth -------------------------------------------------------------------


def test_target_growth():
    # D_goal = 30.
    # d = 0:    1 - 0 = 1.
    assert target_growth_need(0.0, 30.0) == pytest.approx(1.0)
    # d = 15 = D_goal / 2: 1 - 2 * 15 / 30 = 0.
    assert target_growth_need(15.0, 30.0) == pytest.approx(0.0)
    # d = 7.5:  1 - 2 * 7.5 / 30 = 0.5.
    assert target_growth_need(7.5, 30.0) == pytest.approx(0.5)
    # d = 30 = D_goal: 1 - 2 = -1; d = 45: max(1 - 3, -1) = -1.
    assert target_growth_need(30.0, 30.0) == pytest.approx(-1.0)
    assert target_growth_need(45.0, 30.0) == pytest.approx(-1.0)


# --- deficits -------------------------------------------------------------------------------


def test_team_deficits_hand_case():
    # needs (N_E, N_R, N_G) = (-1, 0.25, 0.5), d_safety = 1:
    #   e = 1 - 1 / (1 + 1) = 0.5; r = 1 - 0.25 * 1 = 0.75; g = (1 - 0.5) / 2 = 0.25.
    np.testing.assert_allclose(team_deficits(np.array([-1.0, 0.25, 0.5]), 1.0), [0.5, 0.75, 0.25])
    # All met: (0, 1/d_safety, 1) -> 0, 0, 0.  Worst: (-3, 0, -1) -> 1 - 1/4, 1, 1.
    np.testing.assert_allclose(team_deficits(np.array([0.0, 1.0, 1.0]), 1.0), [0.0, 0.0, 0.0])
    np.testing.assert_allclose(team_deficits(np.array([-3.0, 0.0, -1.0]), 1.0), [0.75, 1.0, 1.0])
    # d_safety = 2, N_R = 0.25 (d = 4): r = 1 - 0.25 * 2 = 0.5.
    assert team_deficits(np.array([0.0, 0.25, 1.0]), 2.0)[1] == pytest.approx(0.5)


def test_target_deficits_hand_case():
    # needs (N_E, N_R_T, N_G_T) = (-2, -0.5, 0.2):
    #   e = 1 - 1 / (1 + 2) = 2/3; r = (2 - (-0.5)) / 4 = 0.625; g = (1 - 0.2) / 2 = 0.4.
    np.testing.assert_allclose(target_deficits(np.array([-2.0, -0.5, 0.2])), [2 / 3, 0.625, 0.4])
    # Both team robots lost the target (N_R_T = 2) and the target is home (N_G_T = 1): 0, 0, 0.
    np.testing.assert_allclose(target_deficits(np.array([0.0, 2.0, 1.0])), [0.0, 0.0, 0.0])
    # Tracked perfectly by both (N_R_T = -2), far from home (-1): 0, 1, 1.
    np.testing.assert_allclose(target_deficits(np.array([0.0, -2.0, -1.0])), [0.0, 1.0, 1.0])


# --- shares ---------------------------------------------------------------------------------


def test_need_shares_hand_case():
    # deficits (0.5, 0.75, 0.25), weights (1, 0.5, 1), floor 0.05:
    #   w u + f = (0.55, 0.425, 0.30), total 1.275
    #   shares  = (0.55 / 1.275, 0.425 / 1.275, 0.30 / 1.275) = (0.43137..., 1/3, 0.23529...).
    s = need_shares(np.array([0.5, 0.75, 0.25]), np.array([1.0, 0.5, 1.0]), 0.05)
    np.testing.assert_allclose(s, [0.55 / 1.275, 1 / 3, 0.30 / 1.275])
    assert s.sum() == pytest.approx(1.0)


def test_need_shares_uniform_when_all_needs_met():
    # Zero deficits: only the floor is left, (f, f, f) / 3f = 1/3 each.
    s = need_shares(np.zeros(3), np.array([1.0, 0.5, 1.0]), 0.05)
    np.testing.assert_allclose(s, [1 / 3, 1 / 3, 1 / 3])


# --- Eqs. 6 and 7: rewards ------------------------------------------------------------------


def test_needs_reward_eq6():
    # mu, gamma, epsilon = 1, 0.5, 1; needs (-1, 0.25, 0.5): -1 + 0.125 + 0.5 = -0.375.
    assert needs_reward(np.array([-1.0, 0.25, 0.5]), np.array([1.0, 0.5, 1.0])) == pytest.approx(
        -0.375
    )
    # Other weights (2, 4, 0.5), needs (-2, 0.1, -1): -4 + 0.4 - 0.5 = -4.1.
    assert needs_reward(np.array([-2.0, 0.1, -1.0]), np.array([2.0, 4.0, 0.5])) == pytest.approx(
        -4.1
    )


def test_target_reward_eq7():
    # r_A + r_G = -0.375 + 0.6 = 0.225; target needs (0, -0.5, 0.2), weights (1, 0.5, 1):
    #   own = 0 - 0.25 + 0.2 = -0.05; r_T = -0.225 + (-0.05) = -0.275.
    r = target_reward(0.225, np.array([0.0, -0.5, 0.2]), np.array([1.0, 0.5, 1.0]))
    assert r == pytest.approx(-0.275)


# --- hypothesis: bounds ---------------------------------------------------------------------


@FAST
@given(clearance_rows, positive)
def test_existence_bounds(c, d_coll):
    e = existence_need(c, d_coll)
    assert -len(c) <= e <= 0
    assert float(e).is_integer()


@FAST
@given(distance, positive, st.floats(0.1, 5.0))
def test_team_relatedness_bounds(d, comm, safety):
    r = team_relatedness_need(d, comm, safety)
    assert 0.0 <= r <= 1.0 / safety


@FAST
@given(distance, st.booleans(), positive, st.floats(0.0, 10.0))
def test_team_growth_bounds(d, in_view, obs, best):
    g = team_growth_need(d, in_view, obs, best)
    assert -1.0 <= g <= 1.0


@FAST
@given(st.floats(0.0, 200.0), positive)
def test_target_growth_bounds(d, scale):
    assert -1.0 <= target_growth_need(d, scale) <= 1.0


@FAST
@given(distance, distance, st.booleans(), st.booleans())
def test_target_relatedness_bounds(d_a, d_g, view_a, view_g):
    cfg = EnvConfig()
    g = np.array(
        [
            team_growth_need(d_a, view_a, cfg.uav.obs_range, cfg.uav.best_distance),
            team_growth_need(d_g, view_g, cfg.ugv.obs_range, cfg.ugv.best_distance),
        ]
    )
    assert -2.0 <= target_relatedness_need(g) <= 2.0


@FAST
@given(
    st.integers(0, 6).map(lambda k: -float(k)),
    distance,
    growth_value,
    growth_value,
    st.floats(-2.0, 2.0),
    st.floats(0.1, 5.0),
)
def test_deficit_bounds(n_e, d, n_g, n_g_t, n_r_t, safety):
    n_r = team_relatedness_need(d, 15.0, safety)
    team = team_deficits(np.array([n_e, n_r, n_g]), safety)
    target = target_deficits(np.array([n_e, n_r_t, n_g_t]))
    for u in (team, target):
        assert u.shape == (3,)
        assert np.all((u >= 0.0) & (u <= 1.0))


# --- hypothesis: shares ---------------------------------------------------------------------


@FAST
@given(deficits3, weights3, floor)
def test_shares_non_negative_and_sum_to_one(u, w, f):
    s = need_shares(u, w, f)
    assert np.all(s >= 0.0)
    assert abs(s.sum() - 1.0) <= 1e-9


@FAST
@given(deficits3, weights3, floor, st.integers(0, 2), unit)
def test_share_grows_with_own_deficit(u, w, f, k, t):
    bigger = u.copy()
    bigger[k] = u[k] + t * (1.0 - u[k])  # in [u_k, 1], the others fixed
    assert need_shares(bigger, w, f)[k] >= need_shares(u, w, f)[k] - 1e-12


# --- hypothesis: monotonicity ---------------------------------------------------------------


@FAST
@given(distance, distance, positive, st.floats(0.0, 10.0))
def test_team_growth_decreases_away_from_best(d1, d2, obs, best):
    if abs(d1 - best) > abs(d2 - best):
        d1, d2 = d2, d1
    assert team_growth_need(d1, True, obs, best) >= team_growth_need(d2, True, obs, best)


@FAST
@given(distance, distance, positive, st.floats(0.1, 5.0))
def test_team_relatedness_non_increasing(d1, d2, comm, safety):
    lo, hi = sorted((d1, d2))
    assert team_relatedness_need(lo, comm, safety) >= team_relatedness_need(hi, comm, safety)


@FAST
@given(st.floats(0.0, 200.0), st.floats(0.0, 200.0), positive)
def test_target_growth_non_increasing(d1, d2, scale):
    lo, hi = sorted((d1, d2))
    assert target_growth_need(lo, scale) >= target_growth_need(hi, scale)


@FAST
@given(
    hnp.arrays(np.float64, st.integers(1, 8), elements=clearance),
    st.data(),
    st.floats(0.0, 10.0),
    positive,
)
def test_existence_non_increasing_as_clearance_shrinks(c, data, delta, d_coll):
    j = data.draw(st.integers(0, len(c) - 1))
    closer = c.copy()
    closer[j] = c[j] - delta
    assert existence_need(closer, d_coll) <= existence_need(c, d_coll)


# --- hypothesis: broadcasting ---------------------------------------------------------------


@FEW
@given(
    st.integers(1, 6).flatmap(
        lambda n: hnp.arrays(np.float64, (n, 4), elements=clearance),
    ),
    positive,
)
def test_existence_broadcasts(c, d_coll):
    batch = existence_need(c, d_coll)
    assert batch.shape == (len(c),)
    np.testing.assert_array_equal(batch, [existence_need(row, d_coll) for row in c])


@FEW
@given(hnp.arrays(np.float64, (5,), elements=distance), positive, st.floats(0.1, 5.0))
def test_team_relatedness_broadcasts(d, comm, safety):
    batch = team_relatedness_need(d, comm, safety)
    np.testing.assert_array_equal(batch, [team_relatedness_need(x, comm, safety) for x in d])


@FEW
@given(
    hnp.arrays(np.float64, (4, 2), elements=distance),
    hnp.arrays(np.bool_, (4, 2)),
)
def test_team_growth_broadcasts_per_robot_constants(d, view):
    # Per-column (UAV, UGV) D_obs and d*, as NeedsModel uses them.
    obs, best = np.array([10.0, 2.0]), np.array([2.0, 1.0])
    batch = team_growth_need(d, view, obs, best)
    expect = [
        [team_growth_need(d[b, i], view[b, i], obs[i], best[i]) for i in range(2)] for b in range(4)
    ]
    np.testing.assert_array_equal(batch, expect)
    # Eq. 4 over the batch equals Eq. 4 per world.
    np.testing.assert_array_equal(
        target_relatedness_need(batch), [target_relatedness_need(row) for row in batch]
    )


@FEW
@given(hnp.arrays(np.float64, (5,), elements=st.floats(0.0, 200.0)), positive)
def test_target_growth_broadcasts(d, scale):
    np.testing.assert_array_equal(
        target_growth_need(d, scale), [target_growth_need(x, scale) for x in d]
    )


@FEW
@given(
    hnp.arrays(np.float64, (2, 3, 3), elements=st.floats(-3.0, 2.0)),
    hnp.arrays(np.float64, (3, 3), elements=st.floats(0.01, 10.0)),
    floor,
)
def test_deficits_shares_rewards_broadcast(needs, w, f):
    team = team_deficits(needs, 1.0)
    target = target_deficits(needs)
    shares = need_shares(team, w, f)
    rewards = needs_reward(needs, w)
    assert team.shape == target.shape == shares.shape == (2, 3, 3)
    assert rewards.shape == (2, 3)
    for b in range(2):
        for i in range(3):
            np.testing.assert_array_equal(team[b, i], team_deficits(needs[b, i], 1.0))
            np.testing.assert_array_equal(target[b, i], target_deficits(needs[b, i]))
            np.testing.assert_allclose(shares[b, i], need_shares(team[b, i], w[i], f))
            assert rewards[b, i] == pytest.approx(needs_reward(needs[b, i], w[i]))
