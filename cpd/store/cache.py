"""A content-addressed cache of job outputs, shared by every checkout on a machine.

Snakemake reruns a job when its settings change, and switching a config back
would retrain experts for hours. Each expensive rule script therefore goes
through :func:`run_cached`: the job's key is the sha256 of everything that
determines its outputs (rule, wildcards, params with the rule's code hash and
config sections, the sha256 of every input file, the output names, and the
environment: Python, machine, package versions, simulator data files; see
:mod:`cpd.store.codehash`). A job whose key is in the cache copies its outputs from
there instead of computing them. Keys hold no paths, so checkouts and result
directories share entries; outputs are byte-identical either way.

An entry records every file's name and sha256, and a restore checks both: an
entry that does not match is moved aside (``corrupt/``) and the job computes,
its fresh outputs replacing the entry. So the cache can miss, but never serve
bytes other than those it stored.

Location: ``$CPD_CACHE`` (default ``~/.cache/cpd``); ``CPD_CACHE=off`` turns it
off. ``cpd cache verify`` re-hashes every entry, ``cpd cache prune`` removes old
entries and what killed writers left. Entries are ``{key[:2]}/{key}/``.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cpd.store.codehash import description_hash, environment
from cpd.store.provenance import atomic_path, canonical, process_alive, sha256_file

log = logging.getLogger(__name__)

CACHE_ENV = "CPD_CACHE"
DEFAULT_LOCATION = Path("~/.cache/cpd")
#: Params that say where, not what: they never enter a key.
IGNORED_PARAMS = frozenset({"checkpoint_dir"})
ENTRY_FILE = "entry.json"
FILES_DIR = "files"
ASIDE_DIR = "corrupt"
FORMAT = 2


class CacheEntryError(ValueError):
    """An entry whose files are not the ones it recorded."""


def job_key(
    rule: str,
    wildcards: Mapping[str, str],
    params: Mapping[str, Any],
    inputs: Mapping[str, list[str | os.PathLike[str]]],
    outputs: Mapping[str, str],
    env: Mapping[str, Any] | None = None,
) -> str:
    """The sha256 naming one job's outputs.

    ``inputs`` maps each input name (or position) to its files, hashed by
    content; ``outputs`` maps each output name to its path relative to the
    results directory; ``env`` defaults to this process's :func:`environment`.
    """
    description = {
        "format": FORMAT,
        "rule": rule,
        "wildcards": dict(wildcards),
        "params": {k: v for k, v in params.items() if k not in IGNORED_PARAMS},
        "inputs": {name: [sha256_file(p) for p in paths] for name, paths in inputs.items()},
        "outputs": dict(outputs),
        "environment": environment() if env is None else dict(env),
    }
    return description_hash(canonical(description))


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _copy_synced(source: Path, target: Path) -> str:
    """Copy ``source`` to ``target``, flush it to disk, and return its sha256."""
    target.parent.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha256()
    with open(source, "rb") as reader, open(target, "wb") as writer:
        while chunk := reader.read(1 << 20):
            digest.update(chunk)
            writer.write(chunk)
        writer.flush()
        os.fsync(writer.fileno())
    return digest.hexdigest()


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

    def entries(self) -> Iterator[Path]:
        """Every published entry (partial ones have no name of a key)."""
        for marker in sorted(self.directory.glob(f"*/*/{ENTRY_FILE}")):
            if marker.parent.parent.name != ASIDE_DIR:
                yield marker.parent

    def check(self, entry: Path, outputs: Mapping[str, str] | None = None) -> dict[str, Any]:
        """The entry's record, after checking each file's sha256 (and names, if given).

        Raises :class:`CacheEntryError` naming the first file that differs.
        """
        try:
            record = json.loads((entry / ENTRY_FILE).read_text())
            files = record["files"]
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise CacheEntryError(f"{entry / ENTRY_FILE}: unreadable record ({error})") from None
        if record.get("format") != FORMAT:
            raise CacheEntryError(f"{entry}: format {record.get('format')}, expected {FORMAT}")
        if outputs is not None:
            recorded = {name: f["path"] for name, f in files.items()}
            if recorded != dict(outputs):
                raise CacheEntryError(f"{entry}: holds {recorded}, the job makes {dict(outputs)}")
        for name, f in files.items():
            stored = entry / FILES_DIR / f["path"]
            if not stored.is_file():
                raise CacheEntryError(f"{stored}: missing (output {name})")
            if sha256_file(stored) != f["sha256"]:
                raise CacheEntryError(f"{stored}: sha256 differs from the entry's (output {name})")
        return record

    def set_aside(self, entry: Path, reason: str) -> Path:
        """Move a bad entry to ``corrupt/`` (kept for inspection) and log where."""
        aside = self.directory / ASIDE_DIR / f"{entry.name}.{time.time_ns()}"
        aside.parent.mkdir(parents=True, exist_ok=True)
        os.replace(entry, aside)
        log.warning("cache entry %s: %s; moved to %s", entry, reason, aside)
        return aside

    def restore(
        self,
        key: str,
        outputs: Mapping[str, Path],
        names: Mapping[str, str],
        on_refused: Callable[[str, Path], None] | None = None,
    ) -> bool:
        """Copy a verified entry onto ``outputs`` (by output name, each atomically).

        ``names`` maps each output name to its path relative to the results
        directory. An entry that fails :meth:`check` is set aside and counts as
        a miss (``on_refused`` hears why and where it went). Returns whether
        outputs were restored.
        """
        entry = self.entry(key)
        if not (entry / ENTRY_FILE).is_file():
            return False
        try:
            record = self.check(entry, names)
        except CacheEntryError as error:
            aside = self.set_aside(entry, str(error))
            if on_refused is not None:
                on_refused(str(error), aside)
            return False
        for name, output in outputs.items():
            with atomic_path(output) as tmp:
                shutil.copyfile(entry / FILES_DIR / record["files"][name]["path"], tmp)
        os.utime(entry / ENTRY_FILE)  # last use, for pruning
        return True

    def store(
        self, key: str, outputs: Mapping[str, Path], names: Mapping[str, str], rule: str
    ) -> bool:
        """Publish the finished ``outputs`` under ``key``; False if another writer's entry won.

        Files are written and fsynced in a partial directory named after this
        process, which one rename then publishes.
        """
        entry = self.entry(key)
        if (entry / ENTRY_FILE).is_file():
            return False
        entry.parent.mkdir(parents=True, exist_ok=True)
        partial = Path(tempfile.mkdtemp(prefix=f".{key}.{os.getpid()}.", dir=entry.parent))
        try:
            files = {
                name: {
                    "path": names[name],
                    "sha256": _copy_synced(output, partial / FILES_DIR / names[name]),
                    "bytes": output.stat().st_size,
                }
                for name, output in outputs.items()
            }
            record = {"format": FORMAT, "key": key, "rule": rule, "files": files}
            with open(partial / ENTRY_FILE, "w") as handle:
                json.dump(record, handle, indent=1, sort_keys=True)
                handle.flush()
                os.fsync(handle.fileno())
            _fsync(partial)
            try:
                partial.rename(entry)
            except OSError:  # another job published the same key first
                return False
            _fsync(entry.parent)
            return True
        finally:
            shutil.rmtree(partial, ignore_errors=True)

    def discard_holding(self, sha256: str) -> list[Path]:
        """Set aside every entry that holds a file with these bytes; return where they went.

        For a file that a consumer found corrupt: if the cache served it, the
        entry must go too, or the next run would restore the same bytes.
        """
        moved = []
        for entry in self.entries():
            try:
                files = json.loads((entry / ENTRY_FILE).read_text())["files"]
            except (OSError, ValueError, KeyError):
                continue
            if any(f.get("sha256") == sha256 for f in files.values()):
                moved.append(self.set_aside(entry, "holds a file a consumer found corrupt"))
        return moved

    def verify(self, remove: bool = False) -> tuple[int, list[tuple[Path, str]]]:
        """Re-hash every entry: (entries checked, [(bad entry, why)]); ``remove`` deletes them."""
        checked, bad = 0, []
        for entry in self.entries():
            checked += 1
            try:
                self.check(entry)
            except CacheEntryError as error:
                bad.append((entry, str(error)))
                if remove:
                    shutil.rmtree(entry)
        return checked, bad

    def prune(self, older_than_days: float) -> tuple[int, int]:
        """Delete entries unused for ``older_than_days``, set-aside entries of that age and
        partial entries whose writer is gone; returns (entries, bytes) freed."""
        cutoff = time.time() - older_than_days * 86400
        doomed = [e for e in self.entries() if (e / ENTRY_FILE).stat().st_mtime < cutoff]
        doomed += [e for e in (self.directory / ASIDE_DIR).glob("*") if e.stat().st_mtime < cutoff]
        for partial in self.directory.glob("*/.*"):
            pid = partial.name.split(".")[2] if partial.name.count(".") >= 3 else ""
            dead = not pid.isdigit() or not process_alive(int(pid))
            if partial.is_dir() and (dead or partial.stat().st_mtime < cutoff):
                doomed.append(partial)
        freed = 0
        for path in doomed:
            freed += sum(f.stat().st_size for f in path.rglob("*") if f.is_file())
            shutil.rmtree(path)
        return len(doomed), freed


def _job_description(job: Any) -> tuple[dict[str, Path], dict[str, str], dict[str, list[str]]]:
    """Outputs by name, their names relative to the results directory, inputs by name."""
    named_outputs = {path: name for name, path in job.output.items()}
    outputs = {named_outputs.get(path, str(i)): Path(path) for i, path in enumerate(job.output)}
    results_dir = Path(job.config["results_dir"])
    names = {
        name: path.relative_to(results_dir).as_posix()
        if path.is_relative_to(results_dir)
        else path.name
        for name, path in outputs.items()
    }
    named_inputs = dict(job.input.items())
    inputs: dict[str, list[str]] = {
        name: [value] if isinstance(value, str) else list(value)
        for name, value in named_inputs.items()
    }
    listed = {p for paths in inputs.values() for p in paths}
    unnamed = [p for p in job.input if p not in listed]
    if unnamed:
        inputs["_unnamed"] = unnamed
    return outputs, names, inputs


def _console(message: str) -> None:
    """One line on the terminal Snakemake runs in (the rule's log gets it too)."""
    log.info(message)
    print(f"cpd cache: {message}", file=sys.stderr, flush=True)


class UnreadableInputError(RuntimeError):
    """An input the job must hash cannot be read; the message names it and the fix."""


def run_cached(job: Any, compute: Callable[[], None]) -> bool:
    """Restore ``job``'s outputs from the cache, or ``compute`` them and store them.

    ``job`` is a rule script's ``snakemake`` object. Returns True on a cache hit.
    Rule scripts import their heavy dependencies inside ``compute``, so a hit
    costs little more than hashing the inputs.
    """
    cache = OutputCache.from_environment()
    if cache is None:
        compute()
        return False
    outputs, names, inputs = _job_description(job)
    wildcards = dict(job.wildcards.items())
    try:
        key = job_key(job.rule, wildcards, dict(job.params.items()), inputs, names)
    except PermissionError as error:
        raise UnreadableInputError(
            f"{error.filename}: an input of {job.rule} is not readable ({error.strerror}); "
            "give it back its read permission (chmod u+r) or delete it so the workflow "
            "rebuilds it"
        ) from None
    what = " ".join([job.rule, *(f"{k}={v}" for k, v in sorted(wildcards.items()))])

    def refused(reason: str, aside: Path) -> None:
        _console(f"{what}: refused cache entry {key} ({reason}); moved to {aside}; computing")

    if cache.restore(key, outputs, names, refused):
        _console(f"{what}: restored {len(outputs)} outputs from {cache.entry(key)}")
        return True
    compute()
    if cache.store(key, outputs, names, job.rule):
        log.info("stored %d outputs as cache entry %s", len(outputs), cache.entry(key))
    else:
        log.info("cache entry %s was published by another job first; kept", cache.entry(key))
    return False
