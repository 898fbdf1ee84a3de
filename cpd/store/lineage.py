"""Reading a results tree back: where each artifact's provenance lives, checks, lineage.

Every artifact records what made it, but not all in the same place: an expert's
zips share their directory's ``meta.json``, a continual run's files share the
run's ``meta.json``, a demonstration file carries its provenance in its HDF5
root attributes, and a table its ``.json`` sidecar. :func:`provenance_of`
knows those places, so :func:`verify` and :func:`lineage` work on any result.
Recorded input paths are relative to the directory of the file that records them
(cpd.store.provenance.make_provenance); :attr:`Record.upstream` resolves them.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cpd.store.provenance import sha256_file

MANIFEST_NAME = "manifest.json"
CHECKPOINT_SUFFIX = ".ckpt"
CHECKPOINT_LOCK_SUFFIX = ".ckpt.lock"  # cpd.attempts.ExpertLock, beside its checkpoint


@dataclass(frozen=True)
class Record:
    """The provenance of one artifact and the file it was read from."""

    artifact: Path
    source: Path
    provenance: dict[str, Any]

    @property
    def inputs(self) -> dict[str, str]:
        """Upstream file as recorded (relative to ``source``'s directory) -> its sha256."""
        return dict(self.provenance.get("inputs") or {})

    @property
    def upstream(self) -> dict[str, str]:
        """Upstream file, as a path on the same footing as ``source`` -> its sha256."""
        return {
            os.path.normpath(os.path.join(self.source.parent, recorded)): sha256
            for recorded, sha256 in self.inputs.items()
        }


def _json_provenance(path: Path) -> dict[str, Any] | None:
    if not path.is_file():
        return None
    return json.loads(path.read_text()).get("provenance")


def _h5_provenance(path: Path) -> dict[str, Any] | None:
    from cpd.demos.format import read_provenance  # h5py only where demonstrations are read

    attributes = read_provenance(path)
    provenance: dict[str, Any] = dict(attributes)
    for key in ("config", "inputs", "versions"):
        if isinstance(provenance.get(key), str):
            provenance[key] = json.loads(provenance[key])
    return provenance


def provenance_source(artifact: Path) -> Path | None:
    """The file that holds ``artifact``'s provenance, or None for files that have none."""
    name, parent = artifact.name, artifact.parent
    if artifact.suffix == ".h5":
        return artifact
    if name in {"meta.json", "selected.json", "scores.json", "gait.json"}:
        return artifact
    if name == "gait_generations.csv":
        return parent / "gait.json"  # beside an expert seed's files, with its own record
    if parent.name.startswith("seed") or parent.name.startswith("run"):
        return parent / "meta.json"  # an expert seed's or a continual run's files
    if name == "selected_model.zip":
        return parent / "selected.json"
    if name == "scores.csv" and parent.parent.name == "experts":
        return parent / "scores.json"
    if parent.name == "tables":
        return parent / f"{_table_stem(artifact)}.json"
    return None


def _table_stem(artifact: Path) -> str:
    """``cpd_M100_long.csv`` and ``metrics_M100.md`` share ``cpd_M100.json``."""
    stem = artifact.stem.removesuffix("_long")
    if stem.startswith("metrics_"):
        stem = "cpd_" + stem.removeprefix("metrics_")
    return stem


def provenance_of(artifact: str | os.PathLike[str]) -> Record | None:
    """The provenance record of ``artifact``, or None where the tree records none."""
    artifact = Path(artifact)
    source = provenance_source(artifact)
    if source is None or not source.is_file():
        return None
    provenance = _h5_provenance(source) if source.suffix == ".h5" else _json_provenance(source)
    if provenance is None:
        return None
    return Record(artifact, source, provenance)


def made_from_as_recorded(chain: Mapping[str, Iterable[str]]) -> dict[str, list[str]]:
    """``chain`` (output -> inputs), with each output that lacks an input re-listed as recorded.

    The workflow lists what today's config would make each output from. After a
    change of config (another memory size, more losses) a table's new inputs do
    not exist yet, yet it was made from files that are all there: Snakemake
    reruns it for its changed inputs, so it is not stale. Only an output whose
    *recorded* inputs are gone is. An output without a record keeps the
    config's list. Paths are relative to the workflow directory, as recorded.
    """
    listed = {}
    for output, inputs in chain.items():
        inputs = list(inputs)
        if os.path.exists(output) and not all(os.path.exists(path) for path in inputs):
            record = provenance_of(output)
            if record is not None and record.inputs:
                inputs = sorted(record.upstream)
        listed[output] = inputs
    return listed


@dataclass
class ResultsTree:
    """A results directory, its manifest, and the working directory its paths are relative to."""

    directory: Path
    manifest: dict[str, Any]

    @classmethod
    def open(cls, directory: str | os.PathLike[str]) -> ResultsTree:
        directory = Path(directory)
        path = directory / MANIFEST_NAME
        if not path.is_file():
            raise FileNotFoundError(
                f"no {MANIFEST_NAME} in {directory}: build it with snakemake "
                f"{directory}/{MANIFEST_NAME} (and the same --configfile as the results)"
            )
        try:
            manifest = json.loads(path.read_text())
        except ValueError as error:
            raise ValueError(f"{path}: not JSON ({error}); rebuild it with snakemake") from None
        files = manifest.get("files") if isinstance(manifest, dict) else None
        if not isinstance(files, dict):
            raise ValueError(f"{path}: expected an object with a 'files' mapping; rebuild it")
        for name, entry in files.items():
            if not (isinstance(entry, dict) and isinstance(entry.get("sha256"), str)):
                raise ValueError(
                    f"{path}: entry {name!r} is {entry!r}, not {{'sha256': ...}}; rebuild it "
                    f"with snakemake {directory}/{MANIFEST_NAME}"
                )
        return cls(directory, manifest)

    @property
    def root(self) -> Path:
        """The workflow directory: where the manifest's relative paths start."""
        depth = len(Path(self.manifest.get("results_dir", self.directory.name)).parts)
        root = self.directory
        for _ in range(depth):
            root = root.parent
        return root

    def files(self) -> Iterator[Path]:
        """Every result file, skipping resumable checkpoints and their locks (kept on purpose)."""
        for path in sorted(self.directory.rglob("*")):
            if (
                path.is_file()
                and not path.name.endswith(CHECKPOINT_LOCK_SUFFIX)
                and not any(p.endswith(CHECKPOINT_SUFFIX) for p in path.parts)
            ):
                yield path


@dataclass
class Verification:
    """What :func:`verify` found; ``ok`` when there is nothing to report."""

    missing: list[str] = field(default_factory=list)
    changed: list[str] = field(default_factory=list)
    unexpected: list[str] = field(default_factory=list)
    stale_inputs: list[str] = field(default_factory=list)
    checked: int = 0

    @property
    def ok(self) -> bool:
        return not (self.missing or self.changed or self.unexpected or self.stale_inputs)

    def report(self) -> str:
        lines = [f"checked {self.checked} files"]
        for label, items in (
            ("missing", self.missing),
            ("changed", self.changed),
            ("unexpected", self.unexpected),
            ("upstream mismatch", self.stale_inputs),
        ):
            lines += [f"{label}: {item}" for item in items]
        lines.append("OK" if self.ok else "MISMATCH")
        return "\n".join(lines)


def verify(directory: str | os.PathLike[str]) -> Verification:
    """Re-hash every file against the manifest and every recorded input against its file."""
    tree = ResultsTree.open(directory)
    root = tree.root
    listed: dict[str, dict[str, Any]] = tree.manifest["files"]
    result = Verification()
    for relative, entry in listed.items():
        path = root / relative
        if not path.is_file():
            result.missing.append(relative)
            continue
        result.checked += 1
        if sha256_file(path) != entry["sha256"]:
            result.changed.append(relative)
    manifest_path = tree.directory / MANIFEST_NAME
    for path in tree.files():
        relative = os.fspath(path.relative_to(root))
        if path != manifest_path and relative not in listed:
            result.unexpected.append(relative)
    sources = {provenance_source(root / relative) for relative in listed}
    for source in sorted(s for s in sources if s is not None and s.is_file()):
        record = provenance_of(source)
        if record is None:
            continue
        for upstream_path, sha256 in record.upstream.items():
            path = Path(upstream_path)
            upstream = os.path.relpath(path, root)
            if not path.is_file():
                result.stale_inputs.append(f"{source.relative_to(root)}: {upstream} is gone")
            elif sha256_file(path) != sha256:
                result.stale_inputs.append(
                    f"{source.relative_to(root)}: {upstream} is not the file it was made from"
                )
    return result


@dataclass
class Node:
    """One artifact in a lineage tree."""

    path: str
    sha256: str | None
    stage: str | None = None
    config_hash: str | None = None
    code_hash: str | None = None
    seed: int | None = None
    children: list[Node] = field(default_factory=list)
    seen_before: bool = False


def lineage(
    artifact: str | os.PathLike[str], root: str | os.PathLike[str] = ".", _seen: set | None = None
) -> Node:
    """The tree of artifacts that made ``artifact`` (table -> runs -> demonstrations -> expert).

    A subtree reached twice (every run reads the same demonstrations) is
    expanded the first time only.
    """
    root = Path(root)
    seen = set() if _seen is None else _seen
    path = Path(artifact)
    if path.is_absolute():
        try:
            path = path.resolve().relative_to(root.resolve())
        except ValueError:
            raise ValueError(
                f"{artifact} is outside the workflow directory {root.resolve()}; "
                "run from the workflow directory or pass --root"
            ) from None
    relative = os.fspath(path)
    full = root / relative
    node = Node(relative, sha256_file(full) if full.is_file() else None)
    record = provenance_of(full)
    if record is None:
        return node
    key = os.fspath(record.source)
    provenance = record.provenance
    node.stage = provenance.get("stage")
    node.config_hash = provenance.get("config_hash")
    node.code_hash = provenance.get("code_hash")
    node.seed = provenance.get("seed")
    if key in seen:
        node.seen_before = bool(record.inputs)
        return node
    seen.add(key)
    node.children = [
        lineage(os.path.relpath(upstream, root), root, seen) for upstream in sorted(record.upstream)
    ]
    return node


def render(node: Node, indent: str = "") -> str:
    """The lineage tree as indented text, one artifact per line."""
    parts = [node.path]
    if node.stage:
        parts.append(f"[{node.stage}]")
    details = {
        "sha256": (node.sha256 or "MISSING")[:12],
        "config": (node.config_hash or "")[:12],
        "code": (node.code_hash or "")[:12],
        "seed": node.seed,
    }
    parts += [f"{k}={v}" for k, v in details.items() if v not in (None, "")]
    if node.seen_before:
        parts.append("(inputs shown above)")
    lines = [indent + " ".join(str(p) for p in parts)]
    lines += [render(child, indent + "  ") for child in node.children]
    return "\n".join(lines)
