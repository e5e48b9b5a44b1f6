"""Fig. 4's claims as statistics with verdicts, and the reproduce pipeline on a tiny budget."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from scipy import stats

from needsrl.cli.main import main
from needsrl.experiments import fig4
from needsrl.experiments.claims import (
    INCONCLUSIVE,
    MIN_SEEDS,
    NOT_REPRODUCED,
    REPRODUCED,
    fig4_claims,
    steps_to,
)
from needsrl.experiments.fig4_predictors import predictor_errors, predictors_markdown
from needsrl.experiments.fig4_scores import comparisons_markdown, fig4_scores, scores_markdown
from needsrl.experiments.stats import t_interval

STEPS = np.arange(1, 101) * 1000.0


def _curves(levels: dict[str, float], rate: dict[str, float], seeds: int = 5):
    """Per variant, ``seeds`` noisy saturating curves rising to ``levels`` at ``rate``."""
    rng = np.random.default_rng(0)
    return {
        v: [
            (STEPS, levels[v] * (1 - np.exp(-rate[v] * STEPS / 1e4)) + rng.normal(0, 0.5, 100))
            for _ in range(seeds)
        ]
        for v in levels
    }


def test_the_claims_hold_where_the_data_says_so():
    curves = _curves(
        {"all": 50.0, "own": 30.0, "others": 25.0, "none": 5.0},
        {"all": 1.0, "own": 0.5, "others": 0.2, "none": 0.5},
    )
    curves["others"] = [  # Others-Needs varies across seeds
        (s, r * k) for (s, r), k in zip(curves["others"], [0.4, 0.8, 1.2, 1.6, 1.9], strict=True)
    ]
    success = {
        "all": [1.0] * 5,
        "own": [0.9, 0.95, 0.92, 0.9, 0.93],
        "others": [0.5, 0.6, 0.4, 0.55, 0.5],
        "none": [0.1] * 5,
    }
    claims = fig4_claims(curves, success)
    assert [c.verdict for c in claims] == [REPRODUCED] * 5, claims


def test_too_few_seeds_give_no_verdict_even_where_the_seeds_agree():
    curves = _curves(
        {"all": 50.0, "own": 30.0, "others": 25.0, "none": 5.0},
        {"all": 1.0, "own": 0.5, "others": 0.2, "none": 0.5},
        seeds=MIN_SEEDS - 1,
    )
    success = {"all": [1.0, 1.0], "own": [0.9, 0.95], "others": [0.5, 0.6], "none": [0.1, 0.1]}
    claims = fig4_claims(curves, success)
    assert [c.verdict for c in claims] == [INCONCLUSIVE] * 5, claims
    assert all(f"a verdict needs at least {MIN_SEEDS}" in c.statistic for c in claims)
    assert claims[0].low > 0 and claims[4].low > 0  # the intervals alone would have said yes


def test_a_variant_with_one_seed_beside_others_with_more_gives_no_interval():
    curves = _curves(
        {"all": 50.0, "own": 30.0, "others": 25.0, "none": 5.0},
        {"all": 1.0, "own": 0.5, "others": 0.2, "none": 0.5},
        seeds=3,
    )
    curves["others"] = curves["others"][:1]  # as a sweep part-way through
    success = {"all": [1.0, 0.9, 1.0], "own": [0.9, 0.95, 0.9], "others": [0.5], "none": [0.1] * 3}
    claims = fig4_claims(curves, success)
    assert [c.verdict for c in claims] == [INCONCLUSIVE] * 5, claims
    others = [c for c in claims if "Others" in c.claim]
    assert others and all(np.isnan(c.low) and np.isnan(c.high) for c in others), others


def test_the_interval_of_a_difference_keeps_its_level_at_three_seeds():
    # Two variants with the same mean: a 95% interval should exclude zero ~5% of the time
    # (a percentile bootstrap does so in ~22% at three seeds each).
    rng = np.random.default_rng(0)
    trials = [t_interval(rng.normal(size=3), rng.normal(size=3)) for _ in range(1000)]
    excluded = np.mean([low > 0 or high < 0 for _, low, high in trials])
    assert excluded < 0.08, excluded
    assert t_interval([1.0, 1.0, 1.0], [0.9, 0.95, 0.92])[1] > 0  # one sample without spread
    assert t_interval([2.0, 2.0]) == (2.0, 2.0, 2.0)
    value, low, high = t_interval([1.0], [0.9, 0.95, 0.92])  # one seed: no variance to use
    assert value == pytest.approx(1.0 - np.mean([0.9, 0.95, 0.92]))
    assert np.isnan(low) and np.isnan(high)
    assert all(np.isnan(t_interval([1.0], [0.9, 0.9])[1:]))  # the other without spread too


def test_the_claims_fail_where_the_data_says_otherwise():
    curves = _curves(
        {"all": 20.0, "own": 50.0, "others": 50.0, "none": 50.0},
        {"all": 0.2, "own": 1.0, "others": 1.0, "none": 1.0},
    )
    success = {"all": [1.0] * 5, "own": [0.2] * 5, "others": [0.9] * 5, "none": [1.0] * 5}
    claims = fig4_claims(curves, success)
    verdicts = [c.verdict for c in claims]
    assert verdicts[0] == NOT_REPRODUCED  # others end higher
    assert verdicts[1] == NOT_REPRODUCED  # others are faster
    assert verdicts[2] == NOT_REPRODUCED  # None-Needs reaches All's level
    assert verdicts[4] == NOT_REPRODUCED
    for c in claims:
        assert c.low <= c.value <= c.high


def test_equal_variants_are_inconclusive_and_a_curve_that_never_arrives_is_censored():
    one = _curves({"all": 30.0}, {"all": 0.5})["all"]
    same = {v: one for v in fig4.VARIANTS}  # the very same runs: every difference is 0
    claims = fig4_claims(same, {v: [1.0, 0.9, 1.0] for v in fig4.VARIANTS})
    assert claims[0].verdict == INCONCLUSIVE and claims[4].verdict == INCONCLUSIVE
    assert steps_to(STEPS, np.zeros(100), tau=1.0) == STEPS[-1]
    with pytest.raises(ValueError, match="variant 'none'"):
        fig4_claims({v: same[v] for v in ("all", "own", "others")}, {v: [1.0] for v in same})


def test_scores_give_each_variant_over_seeds_and_all_needs_minus_each():
    evals = {
        v: [
            {o: {"success_rate": s, "team_return": 10 * s + k} for o in ("self", "evasive")}
            for k, s in enumerate(rates)
        ]
        for v, rates in {"all": [1.0, 0.9, 0.8], "own": [0.5, 0.7, 0.6], "none": [0.2, 0.2]}.items()
    }
    scores = fig4_scores(evals, ["self", "evasive"])
    ret = scores["evasive"]["team_return"]
    all_ret, own_ret = [10.0, 10.0, 10.0], [5.0, 8.0, 8.0]
    assert ret["variants"]["all"][:3] == list(t_interval(all_ret))
    assert ret["variants"]["own"][3] == own_ret
    assert ret["all_minus"]["own"] == list(t_interval(all_ret, own_ret))
    assert "all" not in ret["all_minus"]
    success = scores["self"]["success_rate"]
    assert success["variants"]["none"][:3] == [0.2, 0.2, 0.2]  # no spread: a point interval
    assert success["all_minus"]["own"][1] > 0  # All-Needs above Own-Needs here
    table = scores_markdown(scores)
    assert table.count("| All-Needs | 3 |") == 2 and table.count("| None-Needs | 2 |") == 2
    assert "0.30 [" in table  # All minus Own in success, with its interval
    # Each difference's Welch p, and its Benjamini-Hochberg q over all 8 of them.
    p = success["all_minus_p"]["own"]
    assert p == pytest.approx(
        stats.ttest_ind([1.0, 0.9, 0.8], [0.5, 0.7, 0.6], equal_var=False).pvalue
    )
    family = [d[m]["all_minus_p"][v] for d in scores.values() for m in d for v in ("own", "none")]
    assert success["all_minus_q"]["own"] == pytest.approx(
        stats.false_discovery_control(np.array(family))[family.index(p)]
    )
    assert "**8 differences**" in table and f"smallest p: {min(family):.3f}" in table


def test_a_difference_is_kept_only_if_it_survives_the_correction():
    clear = {"all": [10.0, 11.0, 12.0, 10.5], "own": [0.0, 1.0, 0.5, 1.5]}
    noise = {"all": [1.0, 2.0, 3.0], "own": [1.5, 2.5, 2.0]}
    evals = {v: [{"a": {"success_rate": 0.5, "team_return": x}} for x in clear[v]] for v in clear}
    kept = comparisons_markdown(fig4_scores(evals, ["a"]))
    assert "team return against a, All-Needs minus Own-Needs." in kept  # the one kept
    evals = {v: [{"a": {"success_rate": 0.5, "team_return": x}} for x in noise[v]] for v in noise}
    assert "over the family: none." in comparisons_markdown(fig4_scores(evals, ["a"]))
    # No spread anywhere: no p-value, and the report says so instead of failing.
    evals = {v: [{"a": {"success_rate": 1.0, "team_return": 1.0}}] * 2 for v in noise}
    assert "No difference above has a p-value" in comparisons_markdown(fig4_scores(evals, ["a"]))


def test_predictor_errors_average_each_runs_last_quarter_against_its_baseline():
    def log(error: float, baseline: float) -> list[dict]:
        early = [{"global_step": s, "losses/uav_0/needs_mae": 9.0} for s in range(6)]
        early = [{**r, "losses/uav_0/needs_mae_mean_label": 9.0} for r in early]
        late = [  # the last quarter of 8 updates: these two alone count
            {
                "global_step": s,
                "losses/uav_0/needs_mae": error,
                "losses/uav_0/needs_mae_mean_label": baseline,
                "charts/SPS": 1.0,
            }
            for s in (6, 7)
        ]
        return early + late

    errors = predictor_errors({"all": [log(0.05, 0.1), log(0.1, 0.1)], "none": [[{"x": 1}]]})
    uav = errors["all"]["uav_0"]
    assert uav["error"][3] == [0.05, 0.1] and uav["baseline"][3] == [0.1, 0.1]
    assert uav["ratio"][:3] == list(t_interval([0.5, 1.0]))
    assert errors["none"] == {}  # no predictor: no row
    table = predictors_markdown(errors)
    assert "| All-Needs | uav_0 | 2 | 0.075 [" in table and "None-Needs" not in table


def test_reproduce_fig4_quick_writes_figures_and_claims_and_resumes(
    quick_fig4, tmp_path, monkeypatch
):
    out = tmp_path / "fig4"  # drawn by `reproduce fig4 --quick --seeds 2` (conftest.py)
    shutil.copytree(quick_fig4, out)
    args = ["reproduce", "fig4", "--out", str(out), "--quick", "--seeds", "2"]
    names = ("fig4a.png", "fig4b.png", "fig4c.png", "claims.md", "claims.json", "fig4.json")
    for name in (*names, "scores.md", "predictors.md"):
        assert (out / name).stat().st_size > 0, name
    result = json.loads((out / "fig4.json").read_text())
    # A robot has a predictor where it reads the other side's needs (agents/config.py).
    assert set(result["predictors"]["all"]) == {"uav_0", "ugv_0", "target_0"}
    assert set(result["predictors"]["own"]) == {"target_0"}
    assert set(result["evaluations"]) == set(fig4.VARIANTS)
    assert all(len(seeds) == 2 for seeds in result["evaluations"].values())
    claims = json.loads((out / "claims.json").read_text())
    assert len(claims) == 5 and {c["verdict"] for c in claims} <= {
        REPRODUCED,
        NOT_REPRODUCED,
        INCONCLUSIVE,
    }
    # Again: nothing is trained or evaluated twice.
    monkeypatch.setattr(fig4, "evaluate_run", lambda *a, **k: pytest.fail("evaluated again"))
    before = (out / "runs" / "needs_mode=all-s0" / "metrics.jsonl").read_text()
    assert main([*args, "--episodes", "2", "--workers", "1", "--quiet"]) == 0
    assert (out / "runs" / "needs_mode=all-s0" / "metrics.jsonl").read_text() == before
    assert main([*args, "--seeds", "1"]) == 2  # intervals need two seeds
    # Fig. 3 from the same folder's All-Needs runs, and its refusals.
    monkeypatch.undo()
    fig3 = ["reproduce", "fig3", "--out", str(tmp_path / "fig3"), "--quick", "--quiet"]
    assert main([*fig3, "--sweep", str(out)]) == 0
    assert (tmp_path / "fig3" / "fig3a.png").stat().st_size > 0
    assert main(fig3) == 2
    assert (
        main([*fig3, "--sweep", str(out), "--runs", str(out / "runs" / "needs_mode=all-s0")]) == 2
    )


def test_fig4_overrides_join_every_run_and_may_not_touch_the_variants(tmp_path, capsys):
    spec = fig4.fig4_spec(2000, 2, overrides={"target_agent.actor_mean": "linear"})
    assert spec.base["target_agent.actor_mean"] == "linear"
    from needsrl.experiments.sweep import plan

    assert {r.config.target_agent.actor_mean for r in plan(spec)} == {"linear"}
    with pytest.raises(fig4.InputError, match="team_agent.needs_mode: set by reproduce fig4"):
        fig4.fig4_spec(2000, 2, overrides={"team_agent.needs_mode": "none"})
    with pytest.raises(fig4.InputError, match="target_agent.actor_mean"):
        plan(fig4.fig4_spec(2000, 2, overrides={"target_agent.actor_mean": "cubic"}))
    args = [
        "reproduce",
        "fig3",
        "--out",
        str(tmp_path),
        "--sweep",
        str(tmp_path),
        "--set",
        "gamma=0.5",
    ]
    assert main(args) == 2
    assert "only with fig4" in capsys.readouterr().err
