"""PyBullet, imported once and quietly.

Its C extension prints its build time to the process's stderr on import; in a
workflow that is one line per job (30 in a smoke run) between Snakemake's own.
Everything in ``cpd`` imports PyBullet from here.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def _stderr_silenced() -> Iterator[None]:
    """File descriptor 2 pointed at /dev/null (C code writes there, not to sys.stderr)."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


with _stderr_silenced():
    import pybullet

__all__ = ["pybullet"]
