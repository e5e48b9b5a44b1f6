"""Metrics of a run: TensorBoard event files and a JSONL file of the same numbers."""

from __future__ import annotations

import gzip
import json
import zlib
from pathlib import Path

from needsrl.configs import InputError


class RunLogger:
    """Writes one record per update to ``metrics.jsonl`` and to TensorBoard scalars."""

    def __init__(
        self, out_dir: Path, tensorboard: bool = True, purge_step: int | None = None
    ) -> None:
        """``purge_step``: TensorBoard drops the events of this step and later that an
        earlier, interrupted session wrote (a resumed run writes them again)."""
        self.path = out_dir / "metrics.jsonl"
        self.writer = None
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError:  # tensorboard is in the train extra; JSONL always works
                SummaryWriter = None
            if SummaryWriter is not None:
                self.writer = SummaryWriter(str(out_dir / "tb"), purge_step=purge_step)

    def log(self, step: int, metrics: dict[str, float]) -> None:
        with open(self.path, "a") as f:
            f.write(json.dumps({"global_step": step, **metrics}) + "\n")
        if self.writer is not None:
            for k, v in metrics.items():
                self.writer.add_scalar(k, v, step)

    def truncate(self, updates: int) -> None:
        """Keep only the first ``updates`` records (a resumed run rewrites what follows)."""
        if not self.path.exists():
            return
        lines = self.path.read_text().splitlines(keepends=True)
        self.path.write_text("".join(lines[:updates]))

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def read_metrics(run_dir: str | Path) -> list[dict]:
    """The records of ``run_dir/metrics.jsonl``, or of ``metrics.jsonl.gz`` where only that
    is left (a run record, :mod:`needsrl.experiments.records`)."""
    path = Path(run_dir) / "metrics.jsonl"
    if path.exists():
        text = path.read_text()
    elif path.with_name(path.name + ".gz").exists():
        text = read_gz_log(path.with_name(path.name + ".gz"))
    else:
        raise InputError(f"{run_dir}: no metrics.jsonl (nor a record's .gz); allowed: a run folder")
    return [json.loads(line) for line in text.splitlines() if line.strip()]


def read_gz_log(path: Path) -> str:
    """The text of a gzipped metrics log (a run record's); a torn file is refused by name."""
    try:
        return gzip.decompress(path.read_bytes()).decode()
    except (OSError, EOFError, zlib.error, UnicodeDecodeError) as err:
        raise InputError(
            f"{path}: not a readable gzipped log ({err}); copy the record again"
        ) from err
