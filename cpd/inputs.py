"""Checked reads of upstream artifacts: a bad input is named, set aside and rebuilt.

A consumer that finds an input corrupt moves it aside (``NAME.corrupt``, kept
for inspection) and fails with a message naming the file and the rule that
makes it: the next ordinary Snakemake command then finds the input missing and
rebuilds it and what depends on it. A file that cannot be read for lack of
permission is reported as such and left alone.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from cpd.provenance import sha256_file


class CorruptInputError(RuntimeError):
    """An input that is unreadable or not the file its producer recorded."""


def _check_readable(path: Path) -> None:
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing")
    if not os.access(path, os.R_OK):
        raise PermissionError(f"{path}: permission denied (not readable by this user)")


def quarantine(path: str | os.PathLike[str], problem: str, producer: str) -> CorruptInputError:
    """Move ``path`` aside and return the error to raise (the caller raises it)."""
    path = Path(path)
    aside = path.with_name(path.name + ".corrupt")
    os.replace(path, aside)
    return CorruptInputError(
        f"{path}: {problem}. Moved to {aside}; run the same snakemake command again to "
        f"rebuild it (rule {producer}) and everything made from it."
    )


def load_model(
    path: str | os.PathLike[str], producer: str, expected_sha256: str | None = None
) -> Any:
    """A stable-baselines3 PPO model, checked against the sha256 its producer recorded."""
    from stable_baselines3 import PPO  # seconds to import: only where a model is read

    path = Path(path)
    _check_readable(path)
    if expected_sha256 is not None and sha256_file(path) != expected_sha256:
        raise quarantine(path, f"sha256 differs from the one {producer} recorded", producer)
    try:
        return PPO.load(path, device="cpu")
    except PermissionError:
        raise
    except Exception as error:
        problem = f"not a readable model ({type(error).__name__}: {error})"
        raise quarantine(path, problem, producer) from error


def load_checked_demos(path: str | os.PathLike[str]) -> Any:
    """Demonstrations from ``path``; a corrupt file is set aside for ``sample_demos``."""
    from cpd.demos import DemoFormatError, load_demos

    path = Path(path)
    _check_readable(path)
    try:
        return load_demos(path)
    except DemoFormatError as error:
        raise quarantine(path, f"corrupt demonstrations ({error})", "sample_demos") from None
