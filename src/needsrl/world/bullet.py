"""The one import of pybullet, without its banner.

pybullet's C extension writes ``pybullet build time: ...`` to the process's stderr when it
loads; every command would print it, and it tells a user nothing. File descriptor 2 points
to /dev/null while the module loads and is restored at once, so any real error or warning
after the import still reaches stderr.
"""

from __future__ import annotations

import importlib
import os
import sys
from types import ModuleType


def _load_quietly() -> ModuleType:
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            return importlib.import_module("pybullet")
    finally:
        os.dup2(saved, 2)
        os.close(saved)


p = _load_quietly()
"""The pybullet module."""
