"""Provenance: hashes of code, configs and files, and atomic artifact writes.

Every artifact of the workflow records what made it (config hash, code hash,
seed, hashes of its inputs, package versions). The same code hashes are passed
to Snakemake as rule ``params``, so a change to the code a stage executes
reruns exactly that stage and its descendants.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

TRACKED_PACKAGES = (
    "cpd",
    "numpy",
    "torch",
    "stable-baselines3",
    "gymnasium",
    "pybullet",
    "h5py",
    "snakemake",
)
"""Distributions whose versions go into every provenance record."""

_CHUNK = 1 << 20


def sha256_bytes(data: bytes) -> str:
    """Hex sha256 of bytes in memory."""
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: str | os.PathLike[str]) -> str:
    """Hex sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while chunk := handle.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def canonical(value: Any) -> Any:
    """A copy of a JSON-like value with every mapping's keys sorted, recursively.

    Snakemake compares ``params`` by their ``repr``; sorting keys makes that
    comparison (and :func:`config_hash`) blind to the order keys have in a YAML file.
    """
    if isinstance(value, Mapping):
        return {str(key): canonical(value[key]) for key in sorted(value)}
    if isinstance(value, list | tuple):
        return [canonical(item) for item in value]
    return value


def config_hash(section: Any) -> str:
    """Hex sha256 of a config section, independent of key order."""
    text = json.dumps(canonical(section), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def package_versions(names: Iterable[str] = TRACKED_PACKAGES) -> dict[str, str]:
    """Installed versions of ``names``; ``"not installed"`` for a missing one."""
    versions = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


@dataclass(frozen=True)
class Provenance:
    """What made an artifact: enough to tell whether two artifacts share a cause.

    ``inputs`` maps each upstream file to its sha256; ``config`` is the config
    section the producing stage read, ``config_hash`` its hash.
    """

    stage: str
    config_hash: str
    code_hash: str
    seed: int | None
    config: dict[str, Any]
    inputs: dict[str, str] = field(default_factory=dict)
    versions: dict[str, str] = field(default_factory=package_versions)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def attributes(self) -> dict[str, str | int]:
        """Flat scalar form for file attributes (HDF5): nested values as JSON text.

        A missing seed is left out, since attributes cannot hold None.
        """
        flat: dict[str, str | int] = {
            "stage": self.stage,
            "config_hash": self.config_hash,
            "code_hash": self.code_hash,
            "config": json.dumps(self.config, sort_keys=True),
            "inputs": json.dumps(self.inputs, sort_keys=True),
            "versions": json.dumps(self.versions, sort_keys=True),
        }
        if self.seed is not None:
            flat["seed"] = self.seed
        return flat


def make_provenance(
    stage: str,
    config: Mapping[str, Any],
    code: str,
    seed: int | None = None,
    inputs: Iterable[str | os.PathLike[str]] = (),
    *,
    at: str | os.PathLike[str] | None = None,
) -> Provenance:
    """A :class:`Provenance` for ``stage``, hashing ``config`` and every file in ``inputs``.

    ``at`` is the file the record will be written to; each input is recorded by its path
    relative to that file's directory (``../experts/cube/selected_model.zip``), never by
    the results directory's name, so the same job in another results tree or clone writes
    the same bytes and the output cache restores it there. Required when there are inputs.
    """
    inputs = list(inputs)
    if inputs and at is None:
        raise ValueError(f"{stage}: inputs are recorded relative to the record's file; pass at=")
    base = os.path.dirname(os.fspath(at)) if at is not None else "."
    return Provenance(
        stage=stage,
        config_hash=config_hash(config),
        code_hash=code,
        seed=seed,
        config=canonical(config),
        inputs={
            Path(os.path.relpath(os.fspath(path), base or ".")).as_posix(): sha256_file(path)
            for path in inputs
        },
    )


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _current_umask()


def process_alive(pid: int) -> bool:
    """Whether a process ``pid`` runs on this machine (to tell debris from work in progress)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, owned by someone else
        return True
    return True


def _remove_dead_writers(target: Path) -> None:
    """Delete temporary files beside ``target`` left by writers that were killed."""
    for tmp in target.parent.glob(f".{target.name}.*.tmp"):
        pid = tmp.name[len(target.name) + 2 :].split(".", 1)[0]
        if pid.isdigit() and not process_alive(int(pid)):
            tmp.unlink(missing_ok=True)


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the block succeeds.

    A reader (or a rerun after a crash) never sees a half-written artifact. The
    temporary name carries the writer's pid, so the next write of the same
    file removes what a killed writer left behind.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    _remove_dead_writers(target)
    prefix = f".{target.name}.{os.getpid()}."
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp makes the file private (0600); results get the usual umask-based mode.
        os.chmod(tmp_path, 0o666 & ~_UMASK)
        os.replace(tmp_path, target)
    finally:
        tmp_path.unlink(missing_ok=True)


def write_json(path: str | os.PathLike[str], value: Any) -> None:
    """Write ``value`` as indented JSON, atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(value, indent=2, sort_keys=True) + "\n")


def git_state(directory: str | os.PathLike[str] = ".") -> dict[str, Any]:
    """The commit checked out in ``directory`` and whether its tree had changes."""

    def git(*args: str) -> str:
        return subprocess.run(
            ["git", *args], cwd=directory, capture_output=True, text=True, check=True
        ).stdout.strip()

    try:
        return {"commit": git("rev-parse", "HEAD"), "dirty": bool(git("status", "--porcelain"))}
    except (OSError, subprocess.CalledProcessError):
        return {"commit": None, "dirty": None}


def write_manifest(
    path: str | os.PathLike[str],
    files: Iterable[str | os.PathLike[str]],
    config: Mapping[str, Any] | None = None,
) -> None:
    """Write a JSON manifest: each file's sha256 and size, and what made the tree.

    ``config`` (the whole workflow config) goes in with its hash, beside the
    commit of the working directory and whether it was dirty.
    """
    entries = {
        os.fspath(f): {"sha256": sha256_file(f), "bytes": os.path.getsize(f)}
        for f in sorted(files, key=os.fspath)
    }
    made_by: dict[str, Any] = {**git_state(), "versions": package_versions()}
    if config is not None:
        made_by |= {"config": canonical(config), "config_hash": config_hash(config)}
        made_by["results_dir"] = config.get("results_dir")
    write_json(path, {"files": entries, **made_by})


def write_table_provenance(
    path: str | os.PathLike[str],
    stage: str,
    settings: Mapping[str, Any],
    code: str,
    inputs: Iterable[str | os.PathLike[str]],
) -> None:
    """A table's provenance sidecar: the settings it used and the sha256 of every input."""
    write_json(
        path,
        {"provenance": make_provenance(stage, settings, code, inputs=inputs, at=path).to_dict()},
    )


def log_to(path: str | os.PathLike[str], level: int = logging.INFO) -> None:
    """Send the root logger (and Python warnings) to the file ``path``, for a workflow job.

    Every attempt is kept. Snakemake deletes a job's log before each attempt
    (a retry, the next slice of an expert), so the lines go, appended, both to
    ``path`` and to ``{path}.history``, which Snakemake does not know about;
    each attempt starts with a header line (start time, host, pid, Slurm job
    id). At exit, also after SIGTERM (Slurm's time limit, ``scancel``, a
    preemption), the attempt appends a row to ``{path}.attempts.tsv`` (start,
    end, wall seconds, Slurm job id): Snakemake's benchmark file covers the
    last, successful attempt only, and ``benchmarks/job_times.py`` sums these.
    """
    import atexit
    import signal
    import socket
    import time
    from datetime import UTC, datetime

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    start, job = time.time(), os.environ.get("SLURM_JOB_ID", "")
    stamp = datetime.fromtimestamp(start, UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    header = (
        f"==== attempt started {stamp} on {socket.gethostname()}, pid {os.getpid()}"
        + (f", Slurm job {job}" if job else "")
        + " ===="
    )
    root = logging.getLogger()
    for target in (os.fspath(path), f"{os.fspath(path)}.history"):
        with open(target, "a") as handle:
            handle.write(header + "\n")
        handler = logging.FileHandler(target, mode="a")
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        root.addHandler(handler)
    root.setLevel(level)
    logging.captureWarnings(True)
    sys.excepthook = _log_uncaught

    def record_attempt() -> None:
        end = time.time()
        table = Path(f"{os.fspath(path)}.attempts.tsv")
        new = not table.exists()
        with open(table, "a") as handle:
            if new:
                handle.write("start\tend\ts\tslurm_job_id\thost\tpid\n")
            handle.write(
                f"{stamp}\t{datetime.fromtimestamp(end, UTC).strftime('%Y-%m-%dT%H:%M:%SZ')}"
                f"\t{end - start:.2f}\t{job}\t{socket.gethostname()}\t{os.getpid()}\n"
            )

    def terminated(signum: int, frame: Any) -> None:
        logging.getLogger("cpd").error("terminated (signal %d)", signum)
        raise SystemExit(128 + signum)  # unwinds: finally blocks and atexit run

    atexit.register(record_attempt)
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, terminated)


def _log_uncaught(kind: type[BaseException], error: BaseException, trace: Any) -> None:
    """A job that dies still says why in its log, not only on the terminal."""
    logging.getLogger("cpd").critical("job failed", exc_info=(kind, error, trace))
    sys.__excepthook__(kind, error, trace)


def stale_outputs(made_from: Mapping[str, Iterable[str]]) -> list[str]:
    """Each existing output whose inputs are not all there (what :func:`set_aside_stale`
    moves), without touching anything: what a dry run reports."""
    missing: set[str] = set()
    stale = []
    for output, inputs in made_from.items():
        # In stream order: an output set aside makes the ones made from it stale too.
        if os.path.exists(output) and any(
            path in missing or not os.path.exists(path) for path in inputs
        ):
            stale.append(output)
            missing.add(output)
    return stale


def set_aside_stale(made_from: Mapping[str, Iterable[str]]) -> list[str]:
    """Move aside each existing output whose inputs are not all there; return what moved.

    Snakemake leaves a present output alone when an intermediate input has
    gone (deleted, or removed by a job that failed), so a table could outlive
    the runs it summarises. An output moved to ``NAME.stale`` is missing to
    Snakemake, which then rebuilds it and its missing inputs. ``made_from``
    maps outputs to inputs in stream order (runs before the tables that read
    them), so a chain is set aside in one pass.
    """
    moved = stale_outputs(made_from)
    for output in moved:
        os.replace(output, output + ".stale")
    return moved
