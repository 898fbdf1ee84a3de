"""A content-addressed cache of job outputs, shared by every checkout on a machine.

Snakemake reruns a job when its settings change, and switching a config back
would retrain experts for hours. Each expensive rule script therefore goes
through :func:`run_cached`: the job's key is the sha256 of everything that
determines its outputs (rule, wildcards, params with their code hashes and
config sections, the sha256 of every input file, the rule scripts), and a job
whose key is in the cache copies its outputs from there in a second instead of
computing them. Keys hold no paths, so checkouts and result directories share
entries; outputs are byte-identical either way.

Location: ``$CPD_CACHE`` (default ``~/.cache/cpd``); ``CPD_CACHE=off`` turns it
off. Prune with ``cpd cache prune --older-than DAYS`` or by deleting entries:
each is one directory ``{key[:2]}/{key}/``.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cpd.provenance import atomic_path, canonical, sha256_file

log = logging.getLogger(__name__)

CACHE_ENV = "CPD_CACHE"
DEFAULT_LOCATION = Path("~/.cache/cpd")
#: Params that say where, not what: they never enter a key.
IGNORED_PARAMS = frozenset({"checkpoint_dir"})
ENTRY_FILE = "entry.json"


def job_key(
    rule: str,
    wildcards: Mapping[str, str],
    params: Mapping[str, Any],
    inputs: Sequence[str | os.PathLike[str]],
    scripts: Iterable[Path] = (),
) -> str:
    """The sha256 naming one job's outputs: its rule, settings and input contents."""
    description = {
        "rule": rule,
        "wildcards": dict(wildcards),
        "params": {k: v for k, v in params.items() if k not in IGNORED_PARAMS},
        "inputs": [sha256_file(path) for path in inputs],
        "scripts": {p.name: sha256_file(p) for p in sorted(scripts)},
    }
    text = json.dumps(canonical(description), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class OutputCache:
    """Entries of outputs by job key, in ``directory``."""

    directory: Path

    @classmethod
    def from_environment(cls) -> OutputCache | None:
        """The cache ``$CPD_CACHE`` names (the default location if unset), or None if off."""
        location = os.environ.get(CACHE_ENV, "")
        if location.lower() == "off":
            return None
        return cls(Path(location or DEFAULT_LOCATION).expanduser())

    def entry(self, key: str) -> Path:
        return self.directory / key[:2] / key

    def restore(self, key: str, outputs: Sequence[Path]) -> bool:
        """Copy a cached entry onto ``outputs`` (each atomically); False if there is none."""
        entry = self.entry(key)
        if not (entry / ENTRY_FILE).is_file():
            return False
        for index, output in enumerate(outputs):
            with atomic_path(output) as tmp:
                shutil.copyfile(entry / str(index), tmp)
        os.utime(entry / ENTRY_FILE)  # last use, for pruning
        return True

    def store(self, key: str, outputs: Sequence[Path], rule: str) -> None:
        """Add the finished ``outputs`` under ``key``; a concurrent writer's entry wins."""
        entry = self.entry(key)
        if (entry / ENTRY_FILE).is_file():
            return
        entry.parent.mkdir(parents=True, exist_ok=True)
        partial = Path(tempfile.mkdtemp(prefix=f".{key}.", dir=entry.parent))
        try:
            for index, output in enumerate(outputs):
                shutil.copyfile(output, partial / str(index))
            names = [os.fspath(output) for output in outputs]
            (partial / ENTRY_FILE).write_text(json.dumps({"rule": rule, "outputs": names}))
            with contextlib.suppress(OSError):  # another job stored the same key first
                partial.rename(entry)
        finally:
            shutil.rmtree(partial, ignore_errors=True)

    def prune(self, older_than_days: float) -> tuple[int, int]:
        """Delete entries unused for ``older_than_days``; returns (entries, bytes) freed."""
        cutoff = time.time() - older_than_days * 86400
        removed = freed = 0
        for marker in self.directory.glob(f"*/*/{ENTRY_FILE}"):
            if marker.stat().st_mtime < cutoff:
                entry = marker.parent
                freed += sum(f.stat().st_size for f in entry.iterdir())
                shutil.rmtree(entry)
                removed += 1
        return removed, freed


def run_cached(job: Any, compute: Callable[[], None]) -> bool:
    """Restore ``job``'s outputs from the cache, or ``compute`` them and store them.

    ``job`` is a rule script's ``snakemake`` object. Returns True on a cache hit.
    """
    cache = OutputCache.from_environment()
    outputs = [Path(path) for path in job.output]
    if cache is None:
        compute()
        return False
    scripts = Path(job.scriptdir).glob("*.py")
    key = job_key(
        job.rule, dict(job.wildcards.items()), dict(job.params.items()), job.input, scripts
    )
    if cache.restore(key, outputs):
        log.info("restored %d outputs from cache entry %s", len(outputs), cache.entry(key))
        return True
    compute()
    cache.store(key, outputs, job.rule)
    log.info("stored %d outputs as cache entry %s", len(outputs), cache.entry(key))
    return False
