"""The contest's tables over seeds: groups of two sweeps kept apart, margins over the
scripted team, and each group against the first by Welch's interval."""

from __future__ import annotations

from pathlib import Path

import pytest
from scipy import stats

from needsrl.bench.contest_bench import _names, label_groups, summary_lines, world_kinds
from needsrl.training.config import TrainConfig


def row(folder: str, run: str, success: float, ret: float, **kw) -> dict:
    group = run.rsplit("-s", 1)[0]
    base = {"match": "team vs evasive", "layouts": "training layouts"}
    scripted = {"scripted_success": 0.87, "scripted_return": 28.5}
    return {"folder": folder, "run": run, "group": group, "success": success,
            "team_return": ret, **base, **scripted, **kw}  # fmt: skip


def cells(lines: list[str], first: str) -> list[str]:
    line = next(x for x in lines if x.startswith(f"| {first} |"))
    return [c.strip() for c in line.strip("|").split("|")]


def interval(text: str) -> tuple[float, float, float]:
    value, rest = text.split(" [")
    low, high = rest.rstrip("]").split(", ")
    return float(value), float(low), float(high)


A = [("a", "base-s0", 0.80, 20.0), ("a", "base-s1", 0.90, 35.0), ("a", "base-s2", 0.85, 10.0)]
B = [("b", "base-s0", 0.95, 40.0), ("b", "base-s1", 0.92, 31.0), ("b", "base-s2", 0.97, 44.0)]


def test_two_sweeps_with_the_same_run_names_are_two_groups():
    rows = [row(*r) for r in A + B] + [row("a", "solo-s0", 0.5, 1.0)]
    label_groups(rows)
    assert {r["group_label"] for r in rows} == {"a/base", "b/base", "solo"}
    assert rows[0]["label"] == "a/base-s0" and rows[-1]["label"] == "solo-s0"
    lines = summary_lines(rows)
    a, b = cells(lines, "a/base"), cells(lines, "b/base")
    assert a[1] == b[1] == "3"  # seeds per group, not six in one
    assert interval(b[5])[0] == pytest.approx(38.33, abs=0.01)


def test_margins_over_the_scripted_team_are_students_t_of_the_per_seed_differences():
    rows = [row(*r) for r in A]
    label_groups(rows)
    lines = summary_lines(rows)
    got = cells(lines, "base")
    margin = [r[3] - 28.5 for r in A]
    ci = stats.ttest_1samp(margin, 0.0).confidence_interval(0.95)
    value, low, high = interval(got[7])
    assert value == pytest.approx(sum(margin) / 3, abs=0.01)
    assert (low, high) == (pytest.approx(ci.low, abs=0.01), pytest.approx(ci.high, abs=0.01))
    assert interval(got[6])[0] == pytest.approx(0.85 - 0.87, abs=0.01)
    assert not any(x.startswith("Each group minus") for x in lines)  # one group: no difference


def test_each_group_minus_the_first_is_welchs_interval():
    rows = [row(*r) for r in A + B]
    label_groups(rows)
    lines = summary_lines(rows)
    assert any(x.startswith("Each group minus a/base (the first given)") for x in lines)
    diff = [x for x in lines if x.startswith("| b/base | team vs evasive |")][-1]
    got = [c.strip() for c in diff.strip("|").split("|")]
    x, y = [r[3] for r in B], [r[3] for r in A]
    test = stats.ttest_ind(x, y, equal_var=False)
    ci = test.confidence_interval(0.95)
    value, low, high = interval(got[5])
    assert value == pytest.approx(sum(x) / 3 - sum(y) / 3, abs=0.05)
    assert (low, high) == (pytest.approx(ci.low, abs=0.05), pytest.approx(ci.high, abs=0.05))
    assert float(got[6]) == pytest.approx(test.pvalue, abs=0.006)
    success = interval(got[3])
    assert -1.0 <= success[1] <= success[0] <= success[2] <= 1.0


def test_a_group_of_one_seed_gets_a_difference_without_an_interval():
    rows = [row(*A[0]), row(*B[0])]
    label_groups(rows)
    diff = [x for x in summary_lines(rows) if x.startswith("| b/base |")][-1]
    assert diff == "| b/base | team vs evasive | training layouts | 0.15 | - | 20.0 | - |"


def test_folders_of_one_name_in_two_places_are_told_apart_by_their_parents():
    rows = [row("/r/results/x", "base-s0", 0.8, 1.0), row("/r/records/x", "base-s0", 0.9, 2.0)]
    label_groups(rows)
    assert [r["group_label"] for r in rows] == ["results/x/base", "records/x/base"]


def test_a_run_given_relatively_is_named_by_its_absolute_folder(tmp_path, monkeypatch):
    (tmp_path / "sweep" / "base-s3").mkdir(parents=True)
    monkeypatch.chdir(tmp_path / "sweep" / "base-s3")
    assert _names(Path(".")) == {
        "run": "base-s3",
        "group": "base",
        "folder": str(tmp_path / "sweep"),
    }
    monkeypatch.chdir(tmp_path / "sweep")
    assert _names(Path("base-s3"))["folder"] == str(tmp_path / "sweep")


def test_a_match_the_first_group_lacks_is_named_not_dropped():
    target = {"match": "greedy_pursuit vs its target"}
    rows = [row(*A[0]), row(*B[0]), row("b", "base-s0", 0.7, 35.0, **target)]
    label_groups(rows)
    lines = summary_lines(rows)
    assert lines[-1] == (
        "Not in a/base, so not compared: b/base: greedy_pursuit vs its target, training layouts."
    )


def test_the_run_line_names_every_kind_of_training_world():
    default = TrainConfig()
    assert world_kinds(default) == "sparring 8 / target sparring 0 of 32 worlds"
    league = TrainConfig(sparring_fraction=0.0, pool_fraction=0.25)
    assert world_kinds(league) == (
        "sparring 0 / target sparring 0 / past target 8 / past team 8 of 32 worlds"
    )
