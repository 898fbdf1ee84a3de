"""Checked reads of a job's inputs, and the files they set aside.

An input that is unreadable or not what its producer recorded is moved to
``NAME.corrupt`` (with any cache entry holding its bytes), so the next run
rebuilds it; an output made from inputs that are gone becomes ``NAME.stale``
(``cpd.store.provenance.set_aside_stale``). Both stay for a person to inspect
until ``cpd set-aside --remove`` deletes them.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path
from typing import Any

from cpd.store.cache import OutputCache
from cpd.store.provenance import sha256_file

SET_ASIDE_SUFFIXES = (".corrupt", ".stale")


def set_aside_files(results: str | os.PathLike[str]) -> list[Path]:
    """Every ``*.corrupt`` and ``*.stale`` file under ``results``, sorted."""
    root = Path(results)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such results directory")
    return sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in SET_ASIDE_SUFFIXES)


class CorruptInputError(RuntimeError):
    """An input that is unreadable or not the file its producer recorded."""


def check_readable(path: Path) -> None:
    if not path.is_file():
        aside = path.with_name(path.name + ".corrupt")
        if aside.is_file():  # a job reading it at the same time found it corrupt
            raise CorruptInputError(
                f"{path}: another job found it corrupt and moved it to {aside}; run the same "
                "snakemake command again to rebuild it and everything made from it."
            )
        raise FileNotFoundError(f"{path}: missing")
    if not os.access(path, os.R_OK):
        raise PermissionError(f"{path}: permission denied (not readable by this user)")


def quarantine(path: str | os.PathLike[str], problem: str, producer: str) -> CorruptInputError:
    """Move ``path`` (and any cache entry holding its bytes) aside; return the error to raise."""
    path = Path(path)
    aside = path.with_name(path.name + ".corrupt")
    try:
        digest = sha256_file(path)
        os.replace(path, aside)
    except FileNotFoundError:  # a concurrent job read the same file and moved it first
        return CorruptInputError(
            f"{path}: {problem}. Another job moved it to {aside} already; run the same "
            f"snakemake command again to rebuild it (rule {producer})."
        )
    cache = OutputCache.from_environment()
    entries = cache.discard_holding(digest) if cache is not None else []
    from_cache = "".join(f" (it came from cache entry {e.name}, moved to {e})" for e in entries)
    return CorruptInputError(
        f"{path}: {problem}. Moved to {aside}{from_cache}; run the same snakemake command "
        f"again to rebuild it (rule {producer}) and everything made from it."
    )


def load_model(
    path: str | os.PathLike[str], producer: str, expected_sha256: str | None = None
) -> Any:
    """A stable-baselines3 PPO model, checked against the sha256 its producer recorded."""
    from stable_baselines3 import PPO  # seconds to import: only where a model is read

    path = Path(path)
    check_readable(path)
    if expected_sha256 is not None and sha256_file(path) != expected_sha256:
        raise quarantine(path, f"sha256 differs from the one {producer} recorded", producer)
    try:
        return PPO.load(path, device="cpu")
    except PermissionError:
        raise
    except Exception as error:
        problem = f"not a readable model ({type(error).__name__}: {error})"
        raise quarantine(path, problem, producer) from error


def check_model_archive(path: str | os.PathLike[str], producer: str) -> None:
    """Check that a saved model is an intact zip archive (every member's CRC), cheaply.

    For a consumer that only copies a model: it needs no torch to find a
    truncated or bit-flipped file and set it aside where its producer rebuilds it.
    """
    path = Path(path)
    check_readable(path)
    try:
        with zipfile.ZipFile(path) as archive:
            damaged = archive.testzip()
    except (zipfile.BadZipFile, OSError, EOFError) as error:
        raise quarantine(path, f"not a readable model ({error})", producer) from None
    if damaged is not None:
        raise quarantine(path, f"not a readable model (member {damaged} is damaged)", producer)
