"""scripts/target_hardness.py: team returns and target hardness read per seed, ranked."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).parents[1] / "scripts" / "target_hardness.py"
spec = importlib.util.spec_from_file_location("target_hardness", SCRIPT)
hardness = importlib.util.module_from_spec(spec)
spec.loader.exec_module(hardness)


def _record(folder: Path, seeds: dict[int, tuple[float, float, float]]) -> None:
    """Per seed (team return vs evasive, greedy's return and success vs its target)."""
    folder.mkdir()
    lines = ["| run | match | layouts | success | team return |", "|---|---|---|---:|---:|"]
    for seed, (team, g_ret, g_suc) in seeds.items():
        lines += [
            f"| base-s{seed} | team vs evasive | training layouts | 0.9 | {team} |",
            f"| base-s{seed} | team vs evasive | dense | 0.1 | -99.0 |",
        ]
        entries = [
            {"actions": act, "success_rate": s, "team_return": r, "episodes": 500}
            for act, s, r in (("mean", g_suc, g_ret), ("sampled", 0.0, -999.0))
        ]
        (folder / f"target-vs-greedy-base-s{seed}.json").write_text(json.dumps(entries))
    (folder / "contest-all.md").write_text("\n".join(lines) + "\n")


def test_rows_pair_each_seed_with_its_own_target(tmp_path):
    a = tmp_path / "a"
    _record(a, {0: (10.0, 20.0, 0.8), 1: (30.0, 50.0, 0.9)})
    (a / "contest-extra.md").write_text(
        "| base-s2 | team vs evasive | training layouts | 0.9 | 5.0 |\n"
    )
    assert hardness.group_rows([a]) == [("a", 0, 10.0, 20.0, 0.8), ("a", 1, 30.0, 50.0, 0.9)]


def test_pooled_and_within_config_correlations(tmp_path, capsys):
    # Across configs the team's return rises with greedy's return; within each config it
    # falls: the pooled rho is positive, the within-config one negative.
    a, b = tmp_path / "a", tmp_path / "b"
    _record(a, {0: (10.0, 22.0, 0.80), 1: (12.0, 21.0, 0.81), 2: (14.0, 20.0, 0.82)})
    _record(b, {0: (40.0, 62.0, 0.90), 1: (42.0, 61.0, 0.91), 2: (44.0, 60.0, 0.92)})
    assert hardness.main(["--selfplay", str(a), str(b)]) == 0
    out = capsys.readouterr().out
    ret_line = next(x for x in out.splitlines() if x.startswith("| `greedy_pursuit`'s return"))
    pooled, within = ret_line.split("|")[3:5]
    assert pooled.strip().startswith("+0.") and within.strip().startswith("-1.00")
    suc_line = next(x for x in out.splitlines() if x.startswith("| `greedy_pursuit`'s success"))
    assert "+1.00" in suc_line  # success rises with the team's return in both


def test_bad_input_is_named(tmp_path):
    with pytest.raises(SystemExit, match="at least one record folder"):
        hardness.main([])
    a = tmp_path / "a"
    _record(a, {0: (10.0, 20.0, 0.8)})
    (a / "target-vs-greedy-base-s0.json").write_text('[{"actions": "sampled"}]')
    with pytest.raises(SystemExit, match="target-vs-greedy-base-s0.json: expected one entry"):
        hardness.group_rows([a])
