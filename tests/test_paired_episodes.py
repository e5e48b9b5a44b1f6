"""scripts/paired_episodes.py: teams compared episode by episode with a paired t interval."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest
from scipy import stats

SCRIPT = Path(__file__).parents[1] / "scripts" / "paired_episodes.py"
spec = importlib.util.spec_from_file_location("paired_episodes", SCRIPT)
paired = importlib.util.module_from_spec(spec)
spec.loader.exec_module(paired)


def _result(path: Path, success: list[float], ret: list[float], seed: int = 1_000_100) -> Path:
    each = {"success": success, "tracked_fraction": [0.5] * len(success), "team_return": ret}
    result = {"run": path.stem, "seed": seed, "episodes": len(success), "per_episode": each}
    path.write_text(json.dumps(result))
    return path


def _main(monkeypatch, capsys, *argv: Path | str) -> str:
    monkeypatch.setattr(sys, "argv", ["paired_episodes.py", *map(str, argv)])
    paired.main()
    return capsys.readouterr().out


def test_the_difference_is_paired_by_episode(tmp_path, monkeypatch, capsys):
    base = _result(tmp_path / "greedy.json", [1, 0, 1, 0, 1], [10.0, -5.0, 20.0, 0.0, 30.0])
    # Episode by episode the team is 2 above, with a little spread: a paired interval is
    # narrow where an unpaired one (the episodes' own spread of 10-35) would not be.
    team = _result(tmp_path / "s0.json", [1, 1, 1, 0, 1], [12.0, -3.5, 22.5, 1.0, 32.0])
    other = _result(tmp_path / "s1.json", [1, 0, 1, 0, 1], [10.0, -5.0, 20.0, 0.0, 30.0])
    out = _main(monkeypatch, capsys, "--baseline", base, team, other)
    ci = stats.ttest_1samp([2.0, 1.5, 2.5, 1.0, 2.0], 0.0).confidence_interval(0.95)
    assert "| s0 | 0.800 | 0.200 [" in out  # success minus baseline: one episode won
    assert f"| 12.8 | 1.8 [{ci.low:.1f}, {ci.high:.1f}] |" in out
    assert (
        "| s1 | 0.600 | 0.000 [0.000, 0.000] | 11.0 | 0.0 [0.0, 0.0] |" in out
    )  # equal on every episode: a point
    over = stats.ttest_1samp([1.8, 0.0], 0.0).confidence_interval(0.95)
    assert f"| 0.9 [{over.low:.1f}, {over.high:.1f}] |" in out  # over the two runs
    assert "Episodes: 5, seeds 1000100 to 1000104" in out


def test_other_episodes_or_no_per_episode_outcomes_are_refused(tmp_path, monkeypatch, capsys):
    base = _result(tmp_path / "greedy.json", [1, 0], [1.0, 2.0])
    moved = _result(tmp_path / "s0.json", [1, 1], [1.0, 2.0], seed=1_000_000)
    with pytest.raises(SystemExit, match="s0.json: seed 1000000, the baseline's 1000100"):
        _main(monkeypatch, capsys, "--baseline", base, moved)
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps({"seed": 1_000_100, "episodes": 2}))
    with pytest.raises(SystemExit, match="bare.json: no per_episode outcomes"):
        _main(monkeypatch, capsys, "--baseline", base, bare)
    both = tmp_path / "both.json"
    both.write_text(json.dumps([{}, {}]))
    with pytest.raises(SystemExit, match=r"both.json: holds 2 results; allowed: one"):
        _main(monkeypatch, capsys, "--baseline", base, both)
