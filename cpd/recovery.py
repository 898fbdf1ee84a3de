"""After a killed Snakemake: what the next command must be, said before Snakemake refuses.

A Snakemake killed with ``kill -9`` (or a power loss) leaves its locks in
``.snakemake/locks/`` and marks the outputs of the jobs it was running as
incomplete in ``.snakemake/incomplete/``. What the next command then says
depends on how the killed one was started: after a plain run it is "Directory
cannot be locked", after one with ``--rerun-incomplete`` it is
``IncompleteFilesException``, which ``--unlock`` alone does not clear. This
module reads both leftovers and gives the one sequence that recovers from
either, so the Snakefile can print it first.
"""

from __future__ import annotations

import binascii
import os
import shlex
import sys
from base64 import urlsafe_b64decode
from collections.abc import Sequence
from pathlib import Path
from typing import Any

STATE = Path(".snakemake")


def lock_files(workdir: Path = Path()) -> list[Path]:
    """Snakemake's lock files in ``workdir`` (left by a killed run, or held by a running one)."""
    locks = workdir / STATE / "locks"
    return sorted(locks.glob("*.lock")) if locks.is_dir() else []


def incomplete_outputs(workdir: Path = Path()) -> list[str]:
    """Existing outputs Snakemake marked incomplete: their jobs were running when it died.

    A marker's path under ``.snakemake/incomplete/`` is the output's path in
    URL-safe base64, cut into parts of which all but the last start with ``@``.
    """
    root = workdir / STATE / "incomplete"
    found = []
    for directory, _, names in os.walk(root):
        for name in names:
            parts = Path(directory, name).relative_to(root).parts
            encoded = "".join(part.removeprefix("@") for part in parts)
            try:
                output = urlsafe_b64decode(encoded).decode()
            except (binascii.Error, UnicodeDecodeError):
                continue  # not a marker (e.g. Snakemake's migration_underway)
            if (workdir / output).exists():
                found.append(output)
    return sorted(found)


def killed_run_advice(workdir: Path, rerun_incomplete: bool, command: str) -> str | None:
    """What to run after a killed Snakemake, or None when nothing was left behind.

    ``rerun_incomplete``: this command already has ``--rerun-incomplete``
    (then Snakemake's own lock message is the whole story, if there are locks).
    """
    locks = lock_files(workdir)
    incomplete = incomplete_outputs(workdir)
    if rerun_incomplete or not incomplete:
        return None
    shown = ", ".join(incomplete[:3]) + (
        f" and {len(incomplete) - 3} more" if len(incomplete) > 3 else ""
    )
    steps = []
    if locks:
        steps.append(f"{command} --unlock")
    steps.append(f"{command} --rerun-incomplete")
    numbered = "; ".join(f"{i}. {step}" for i, step in enumerate(steps, 1))
    return (
        f"cpd: a Snakemake that ran here was killed: {len(incomplete)} output(s) of its "
        f"running jobs are marked incomplete ({shown})"
        + (f" and {len(locks)} lock file(s) remain" if locks else "")
        + ". If no other Snakemake runs in this directory, recover with: "
        + numbered
        + " (experts resume from their checkpoints; other jobs rerun)."
    )


def command_line(argv: Sequence[str]) -> str:
    """This Snakemake's command as the user could type it again."""
    program = argv[0] if argv else "snakemake"
    if program.endswith("__main__.py"):  # python -m snakemake
        program = "snakemake"
    elif os.path.isabs(program) and not os.path.relpath(program).startswith(".."):
        program = os.path.relpath(program)
    return shlex.join([program, *argv[1:]])


def advise_after_kill(workflow: Any, argv: Sequence[str] | None = None) -> None:
    """Warn with :func:`killed_run_advice` in the main Snakemake (the Snakefile calls it).

    ``--rerun-incomplete`` may come from a profile (the Slurm one sets it),
    so it is read from Snakemake's own settings, not from the command line.
    """
    if not workflow.is_main_process:
        return
    from snakemake.logging import logger

    settings = getattr(workflow, "dag_settings", None)
    rerun = bool(getattr(settings, "force_incomplete", False))
    advice = killed_run_advice(Path(), rerun, command_line(sys.argv if argv is None else argv))
    if advice:
        logger.warning(advice)
