"""ERG needs (Eqs. 1-5), need shares and rewards (Eqs. 6-7) as pure vectorised functions.

Every function takes NumPy arrays (or scalars) and broadcasts over leading dimensions, so
the same code serves one env, a vector of envs, or a batch of hand-made test cases.
All distances are planar (the UAV's altitude is fixed, so only x, y matter).
"""

from __future__ import annotations

import numpy as np

ArrayLike = np.ndarray | float


def existence_need(clearances: np.ndarray, collision_distance: float) -> np.ndarray:
    """Eq. 1, sign resolved: ``N_E = -sum_j 1[dist(R_i, hazard_j) < D_coll]``.

    The paper prints the sum without a minus sign, which would *reward* being close to
    obstacles; its text says N_E "increases when the robot moves further away from a risky
    object", so we negate it: 0 when safe, -k with k hazards within D_coll.
    ``clearances [..., H]``: gap from the robot's surface to each hazard it can hit (obstacles
    of its layer, walls, robots of its layer). Returns ``[...]``.
    """
    return -(np.asarray(clearances) < collision_distance).sum(-1).astype(np.float64)


def team_relatedness_need(
    team_distance: ArrayLike, comm_range: float, safety_distance: float
) -> np.ndarray:
    """Eq. 2: ``N_R = 1[d(R_A, R_G) < D_comm] / max(d(R_A, R_G), d_safety)``.

    In ``[0, 1 / d_safety]``; the same value for both team robots.
    """
    d = np.asarray(team_distance, dtype=np.float64)
    return (d < comm_range) / np.maximum(d, safety_distance)


def team_growth_need(
    target_distance: ArrayLike, in_view: ArrayLike, obs_range: float, best_distance: float
) -> np.ndarray:
    """Eq. 3: ``N_G = max(1 - 2 |d(R_i, R_T) - d*| / D_obs, -1)``, and -1 out of view.

    In ``[-1, 1]``; 1 exactly at the best tracking distance d*.
    """
    d = np.asarray(target_distance, dtype=np.float64)
    g = np.maximum(1.0 - 2.0 * np.abs(d - best_distance) / obs_range, -1.0)
    return np.where(np.asarray(in_view, dtype=bool), g, -1.0)


def target_relatedness_need(team_growth: np.ndarray) -> np.ndarray:
    """Eq. 4, resolved: ``N_R_T = -sum_{i in {A, G}} N_G_i``.

    Eq. 4 is the negated sum of Eq. 3's expression over the two team robots; we use each
    team robot's own D_obs and d* and its view test (Eq. 3 as printed), so the target's
    relatedness is exactly the negated tracking quality of the team. ``team_growth
    [..., 2]`` -> ``[...]`` in ``[-2, 2]``.
    """
    return -np.asarray(team_growth, dtype=np.float64).sum(-1)


def target_growth_need(destination_distance: ArrayLike, goal_scale: float) -> np.ndarray:
    """Eq. 5, resolved: ``N_G_T = max(1 - 2 d(Destination, R_T) / D_goal, -1)``.

    The paper prints Eq. 5 twice (once as "N_C", garbled) with Eq. 3's ``|d - d*|`` and
    ``D_obs``. For a need "to get close to the destination" the best distance is 0, and the
    target's D_obs of 2 m would hold the need at -1 everywhere beyond 1 m, so we scale by
    ``D_goal`` (``EnvConfig.goal_scale``): 1 at the destination, -1 from D_goal on.
    """
    d = np.asarray(destination_distance, dtype=np.float64)
    return np.maximum(1.0 - 2.0 * d / goal_scale, -1.0)


def team_deficits(needs: np.ndarray, safety_distance: float) -> np.ndarray:
    """Unsatisfied part of each team need, in ``[0, 1]``: ``[..., 3]`` (E, R, G) -> same.

    * existence: ``k / (1 + k)`` with ``k = -N_E`` hazards near: 0 safe, 1/2 for one.
    * relatedness: ``1 - N_R * d_safety``: 0 at or within d_safety, 1 out of range.
    * growth: ``(1 - N_G) / 2``: 0 at d*, 1 when the target is lost.
    """
    n = np.asarray(needs, dtype=np.float64)
    k = np.maximum(-n[..., 0], 0.0)  # hazards near
    e = k / (1.0 + k)
    r = 1.0 - n[..., 1] * safety_distance
    g = (1.0 - n[..., 2]) / 2.0
    return np.clip(np.stack([e, r, g], -1), 0.0, 1.0)


def target_deficits(needs: np.ndarray) -> np.ndarray:
    """Unsatisfied part of each target need, in ``[0, 1]``: ``[..., 3]`` -> same.

    Existence as for the team; relatedness ``(2 - N_R_T) / 4`` (0 when both team robots
    have lost it); growth ``(1 - N_G_T) / 2`` (0 at the destination).
    """
    n = np.asarray(needs, dtype=np.float64)
    k = np.maximum(-n[..., 0], 0.0)  # hazards near
    e = k / (1.0 + k)
    r = (2.0 - n[..., 1]) / 4.0
    g = (1.0 - n[..., 2]) / 2.0
    return np.clip(np.stack([e, r, g], -1), 0.0, 1.0)


def need_shares(deficits: np.ndarray, weights: np.ndarray, floor: float) -> np.ndarray:
    """Need shares: the proportions of the total need that each ERG need accounts for.

    The paper's predictors output "the proportion of the total need that each type of need
    will account for ... these proportions sum up to a need share of 1" but never define
    them from the needs. We define ``s_k = (w_k u_k + f) / sum_j (w_j u_j + f)``: ``u_k``
    the need's unsatisfied part (``*_deficits``), ``w_k`` its reward weight (mu, gamma,
    epsilon of Eqs. 6-7, so a need counts as much as it does in the reward) and ``f`` a
    floor (``EnvConfig.share_floor``) so that shares exist, uniform, when all needs are met.
    Non-negative, sum to 1, and a need's share grows with its deficit.
    """
    w = np.asarray(deficits, dtype=np.float64) * np.asarray(weights, dtype=np.float64) + floor
    return w / w.sum(-1, keepdims=True)


def needs_reward(needs: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Eq. 6: ``r_i = mu N_E + gamma N_R + epsilon N_G`` (``[..., 3]`` -> ``[...]``).

    Eq. 6 prints the UGV's growth term as ``N_F_G`` and its weights as ``gamma_2, gamma_2``;
    both are typos for ``N_G_G`` and ``gamma_1, gamma_2``.
    """
    return (np.asarray(needs, dtype=np.float64) * np.asarray(weights, dtype=np.float64)).sum(-1)


def zero_sum_term(
    team_rewards: np.ndarray, team_needs: np.ndarray, team_weights: np.ndarray, mode: str
) -> np.ndarray:
    """What the target's reward negates (``EnvConfig.target_zero_sum``), from the team
    robots' rewards ``[..., 2]``, needs and weights ``[..., 2, 3]``: ``total``, Eq. 7's
    ``r_A + r_G``; ``tracking``, their growth terms only, ``epsilon_1 N_G_A + epsilon_2 N_G_G``;
    ``none``, zero (the target's reward is then its own needs alone)."""
    if mode == "none":
        return np.zeros(np.shape(team_rewards)[:-1])
    if mode == "total":
        return np.asarray(team_rewards, dtype=np.float64).sum(-1)
    return (np.asarray(team_needs)[..., 2] * np.asarray(team_weights)[..., 2]).sum(-1)


def target_reward(team_total: ArrayLike, needs: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Eq. 7: ``r_T = -r_total + mu_3 N_E_T + gamma_3 N_R_T + epsilon_3 N_G_T``.

    ``team_total = r_A + r_G`` (the zero-sum term).
    """
    return -np.asarray(team_total, dtype=np.float64) + needs_reward(needs, weights)
