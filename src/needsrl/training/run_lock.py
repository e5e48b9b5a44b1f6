"""One process per run folder: an exclusive lock on ``RUN/.lock`` while a trainer uses it.

Two trainers on one folder (the same sweep started twice, a resume typed while the run
still trains, two machines sharing a results folder) would interleave their checkpoints
and metrics. :class:`RunLock` takes ``fcntl.flock`` on the folder's lock file: the kernel
releases it when its process ends, however it ends, so a crashed run leaves no stale lock
to clear by hand. Where ``fcntl`` does not exist (Windows) the lock is a no-op.
"""

from __future__ import annotations

import os
from pathlib import Path

from needsrl.configs import InputError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

LOCK_FILE = ".lock"
"""The lock file in a run folder; it holds the owner's pid, for the refusal's message."""


class RunInUse(InputError):
    """The run folder is locked by another process."""


class RunLock:
    """The exclusive lock on ``folder`` (created if missing), held until :meth:`release`."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self._fd: int | None = None
        if fcntl is None:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.folder / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            owner = os.read(fd, 32).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise RunInUse(
                f"{self.folder}: in use by another process (pid {owner}); wait for it to "
                "end or stop it (Ctrl-C), then resume"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self._fd = fd

    def release(self) -> None:
        """Let another process use the folder (idempotent)."""
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


def in_use(folder: str | Path) -> bool:
    """Whether another process holds ``folder``'s lock now (False for a folder without one)."""
    if fcntl is None or not (Path(folder) / LOCK_FILE).exists():
        return False
    try:
        RunLock(folder).release()
    except RunInUse:
        return True
    return False
