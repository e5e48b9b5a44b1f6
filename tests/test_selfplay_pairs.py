"""scripts/selfplay_pairs.py: scores read from contest reports, pairs compared by Welch's test."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).parents[1] / "scripts" / "selfplay_pairs.py"
spec = importlib.util.spec_from_file_location("selfplay_pairs", SCRIPT)
pairs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(pairs)


def _report(
    folder: Path, name: str, rows: dict[int, tuple[float, float]], target: float = 0.8
) -> None:
    folder.mkdir(exist_ok=True)
    lines = [
        "| run | match | layouts | success | team return | sees |",
        "|---|---|---|---:|---:|---:|",
    ]
    for seed, (success, ret) in rows.items():
        lines += [
            f"| base-s{seed} | team vs evasive | training layouts | {success} | {ret} | 0.9 / 0.1 |",
            f"| base-s{seed} | team vs evasive | dense | 0.1 | -99.0 | 0.9 / 0.1 |",
            f"| base-s{seed} | team vs hide | training layouts | 0.5 | {ret - 50} | 0.9 / 0.1 |",
            f"| base-s{seed} | greedy_pursuit vs its target | training layouts | {target} | 40.0 | 0.9 |",
        ]
    (folder / f"contest-{name}.md").write_text("\n".join(lines) + "\n")


def test_pairs_read_the_training_layout_rows_and_take_welch(tmp_path, capsys):
    a, b = tmp_path / "selfplay", tmp_path / "sparring"
    _report(a, "base-s0", {0: (0.8, 10.0)})
    _report(a, "base-s1-s2", {1: (0.9, 20.0), 2: (0.7, 30.0)})
    _report(b, "3-seeds", {0: (0.9, 30.0), 1: (0.9, 40.0), 2: (0.9, 50.0)})
    assert pairs.seed_scores(a, ("team vs evasive", pairs.LAYOUTS)) == {
        0: (0.8, 10.0),
        1: (0.9, 20.0),
        2: (0.7, 30.0),
    }
    assert pairs.main([f"{a}={b}", f"{b}={a}"]) == 0
    out = capsys.readouterr().out
    assert "20.0 [-4.8, 44.8]" in out and "40.0 [15.2, 64.8]" in out  # means and t intervals
    assert "-20.0 [-42.7, 2.7], p 0.07" in out and "20.0 [-2.7, 42.7], p 0.07" in out  # Welch, df 4
    assert "0.80 [0.55, 1.00] vs 0.90 [0.90, 0.90]" in out  # success, cut to [0, 1]
    assert "Over 2 pairs" in out and "0.0 [-254.1, 254.1]; self-play ahead in 1 of 2" in out
    hide = out.split("Against `hide`")[1]  # the held-out target's table: returns 50 lower
    assert "-30.0 [-54.8, -5.2]" in hide and "-20.0 [-42.7, 2.7]" in hide


def test_rows_of_runs_of_other_folders_are_not_read(tmp_path):
    a = tmp_path / "a"
    _report(a, "base-s0", {0: (0.8, 10.0)})
    (a / "contest-vs-twin.md").write_text(
        "| twin/base-s0 | team vs evasive | training layouts | 0.9 | 30.0 | 0.9 / 0.1 |\n"
        "| a/base-s0 | team vs evasive | training layouts | 0.8 | 10.0 | 0.9 / 0.1 |\n"
    )
    assert pairs.seed_scores(a, ("team vs evasive", pairs.LAYOUTS)) == {0: (0.8, 10.0)}


def test_reports_that_disagree_or_lack_the_row_are_refused(tmp_path):
    a = tmp_path / "a"
    _report(a, "base-s0", {0: (0.8, 10.0)})
    _report(a, "again", {0: (0.8, 11.0)})
    with pytest.raises(SystemExit, match="seed 0 scored"):
        pairs.seed_scores(a, ("team vs evasive", pairs.LAYOUTS))
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(SystemExit, match="no contest"):
        pairs.seed_scores(empty, ("team vs evasive", pairs.LAYOUTS))
    with pytest.raises(SystemExit, match="SELFPLAY_RECORD=SPARRING_RECORD"):
        pairs.main([str(a)])


def test_pairs_that_share_a_sparring_twin_count_once_over_pairs(tmp_path, capsys):
    twin, other = tmp_path / "twin", tmp_path / "other"
    _report(twin, "3", {0: (0.9, 30.0), 1: (0.9, 40.0), 2: (0.9, 50.0)})
    _report(other, "3", {0: (0.9, 0.0), 1: (0.9, 10.0), 2: (0.9, 20.0)})
    means = {"a": 20.0, "c": 60.0, "d": 30.0}  # differences -20 and +20 (twin), +20 (other)
    for name, mean in means.items():
        rows = {s: (0.8, mean + 10.0 * (s - 1)) for s in range(3)}
        _report(tmp_path / name, "3", rows)
    a, c, d = (tmp_path / n for n in means)
    assert pairs.main([f"{a}={twin}", f"{c}={twin}", f"{d}={other}"]) == 0
    evasive = capsys.readouterr().out.split("Against `hide`")[0]
    # The twin's two pairs average to 0, one sample beside the other pair's +20: t over 2.
    assert "Over 3 pairs of 2 sparring twins" in evasive
    assert "10.0 [-117.1, 137.1]; self-play ahead in 2 of 3" in evasive
