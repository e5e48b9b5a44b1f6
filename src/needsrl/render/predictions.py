"""What the needs predictors learn, over one episode: the other side's true need shares
beside each robot's own prediction and the aligned one its decision module read.

For a team robot "the other side" is the target; for the target it is the team (the mean
of the UAV's and UGV's shares, its predictor's training label). Series are indexed by the
decision steps ``0..T-1``: the truth is the shares at the state the decision was made in,
as in training (``train_label_other_shares`` of the observation's infos).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SHARE_NAMES = ("E", "R", "G")


@dataclass
class PredictionRecord:
    """Per robot, ``[T, 3]`` series over one episode's decisions."""

    truth: dict[str, np.ndarray]
    """The other side's true need shares."""
    predicted: dict[str, np.ndarray]
    """The robot's own prediction of them."""
    aligned: dict[str, np.ndarray]
    """The aligned prediction its decision module read (after the needs-alignment net)."""

    def errors(self) -> dict[str, dict[str, float]]:
        """Per robot: mean absolute error of the prediction, the aligned one, and of always
        predicting the episode's mean truth (the baseline a predictor must beat)."""
        out = {}
        for a, truth in self.truth.items():
            out[a] = {
                "predicted": float(np.abs(self.predicted[a] - truth).mean()),
                "aligned": float(np.abs(self.aligned[a] - truth).mean()),
                "mean_truth": float(np.abs(truth - truth.mean(0)).mean()),
            }
        return out


def plot_predictions(record: PredictionRecord, path: str | Path) -> Path:
    """Save a PNG: a row per robot, a column per share (E, R, G); truth, own prediction and
    aligned prediction over the steps, with each robot's errors in its row title."""
    from matplotlib.figure import Figure

    robots = list(record.truth)
    fig = Figure(figsize=(12, 2.6 * len(robots)), layout="constrained")
    axes = fig.subplots(len(robots), 3, sharex=True, sharey=True, squeeze=False)
    errors = record.errors()
    for row, a in enumerate(robots):
        steps = np.arange(len(record.truth[a]))
        for j, name in enumerate(SHARE_NAMES):
            ax = axes[row, j]
            ax.plot(steps, record.truth[a][:, j], color="black", label="true (other side)")
            ax.plot(steps, record.predicted[a][:, j], "--", color="tab:orange", label="predicted")
            ax.plot(steps, record.aligned[a][:, j], ":", color="tab:purple", label="aligned")
            ax.set_ylim(0, 1)
            ax.grid(alpha=0.3)
            ax.set_title(f"{a}: share {name}", fontsize=9)
        e = errors[a]
        axes[row, 0].set_ylabel(
            f"MAE pred {e['predicted']:.3f}\naligned {e['aligned']:.3f}\nmean {e['mean_truth']:.3f}",
            fontsize=8,
        )
    for ax in axes[-1]:
        ax.set_xlabel("step")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=3)
    fig.suptitle("Need-share predictions against the other side's true shares")
    path = Path(path)
    fig.savefig(path, dpi=90)
    return path


def write_predictions_csv(record: PredictionRecord, path: str | Path) -> Path:
    """One row per step and robot: true, predicted and aligned shares."""
    path = Path(path)
    with path.open("w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(
            ["step", "agent"]
            + [f"{kind}_{n}" for kind in ("true", "predicted", "aligned") for n in SHARE_NAMES]
        )
        for a, truth in record.truth.items():
            for t in range(len(truth)):
                values = (*truth[t], *record.predicted[a][t], *record.aligned[a][t])
                out.writerow([t, a, *(f"{v:.6g}" for v in values)])
    return path
