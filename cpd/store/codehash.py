"""What a job's result depends on besides its inputs: code, derived; environment, measured.

A rule's code hash covers the rule's own text in ``workflow/rules/*.smk``, its
script, every module of ``cpd`` that the script imports (followed through
imports, so no hand-kept list can miss a module, now or after a move) and the
package's data files. The environment is what the installed software and
machine add: Python, the architecture, the versions of the packages that shape
results, and the bytes of the mesh files the simulator reads. Both go into
cache keys and checkpoint fingerprints; the code hash is also a rule param, so
an edit reruns exactly the rules whose scripts can reach it.
"""

from __future__ import annotations

import ast
import hashlib
import json
import platform
import re
from collections.abc import Iterable, Mapping
from functools import cache, lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
PACKAGE = PACKAGE_ROOT.name

RESULT_PACKAGES = (
    "numpy",
    "torch",
    "stable-baselines3",
    "sb3-contrib",
    "gymnasium",
    "pybullet",
    "h5py",
    "pandas",
    "matplotlib",
    "rerun-sdk",
)
"""Distributions whose version can change a result's bytes."""

_ENTRY_POINT = re.compile(rf"^({PACKAGE}(?:\.\w+)+):\w+$")

NOT_A_RESULT = "# code hash: checks only"
"""Marks an import that can only refuse bad input, never change an output (the config's
check that its strategy names are registered): the closure does not follow it, so editing
a strategy reruns no expert. Every other import, lazy ones included, is followed."""


def _module_file(module: str, root: Path) -> Path | None:
    """The file of ``cpd.a.b`` (``a/b.py`` or ``a/b/__init__.py``), None if not a module."""
    parts = module.split(".")[1:]
    base = root.joinpath(*parts)
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imported_modules(path: Path, root: Path) -> frozenset[str]:
    """The ``cpd`` modules one file imports, anywhere in it (lazy imports included).

    ``from cpd.x import y`` names ``cpd.x`` and, where ``y`` is a submodule,
    ``cpd.x.y``; strings such as ``"cpd.sim.env:InHandRotationEnv"`` (Gymnasium
    entry points) count as imports too. Parsed once per file version: every rule's
    closure walks the same modules while Snakemake parses the workflow.
    """
    stat = path.stat()
    return _parsed_imports(path, root, stat.st_mtime_ns, stat.st_size)


@lru_cache(maxsize=1024)
def _parsed_imports(path: Path, root: Path, _mtime_ns: int, _size: int) -> frozenset[str]:
    source = path.read_bytes()
    tree = ast.parse(source, filename=str(path))
    lines = source.decode().splitlines()
    package = (
        ".".join((PACKAGE, *path.parent.relative_to(root).parts))
        if path.is_relative_to(root)
        else PACKAGE
    )
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom) and any(
            NOT_A_RESULT in line for line in lines[node.lineno - 1 : node.end_lineno]
        ):
            continue
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([node.module] if node.module else [])])
            else:
                base = node.module or ""
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
        elif (
            isinstance(node, ast.Constant)
            and isinstance(node.value, str)
            and (match := _ENTRY_POINT.match(node.value))
        ):
            found.add(match.group(1))
    return frozenset(name for name in found if name == PACKAGE or name.startswith(f"{PACKAGE}."))


def import_closure(script: Path, root: Path = PACKAGE_ROOT) -> list[Path]:
    """``script`` and every file of the package it can execute through imports, sorted.

    Importing ``cpd.a.b`` runs ``cpd/__init__.py`` and ``cpd/a/__init__.py``
    first, so package ``__init__`` files along the way are included.
    """
    seen: set[Path] = set()
    pending = [Path(script).resolve()]
    while pending:
        path = pending.pop()
        if path in seen:
            continue
        seen.add(path)
        for module in _imported_modules(path, root):
            parts = module.split(".")
            for depth in range(1, len(parts) + 1):
                found = _module_file(".".join(parts[:depth]), root)
                if found is not None and found not in seen:
                    pending.append(found)
    return sorted(seen)


def package_data(root: Path = PACKAGE_ROOT) -> list[Path]:
    """Files of the package that are not code (tables, meshes the package ships)."""
    return sorted(
        p
        for p in root.rglob("*")
        if p.is_file() and p.suffix not in {".py", ".pyc"} and "__pycache__" not in p.parts
    )


def rule_text(rules_dir: Path, rule: str) -> str:
    """The lines of ``rule NAME:`` in ``rules_dir/*.smk``, up to the next top-level line."""
    header = re.compile(rf"^rule {re.escape(rule)}:\s*$")
    for smk in sorted(Path(rules_dir).glob("*.smk")):
        lines = smk.read_text().splitlines()
        for start, line in enumerate(lines):
            if header.match(line):
                end = start + 1
                while end < len(lines) and (not lines[end] or lines[end][0].isspace()):
                    end += 1
                return "\n".join(lines[start:end]).rstrip() + "\n"
    raise ValueError(f"code hash: no rule {rule!r} in {rules_dir}/*.smk")


def rule_script(text: str, rules_dir: Path) -> Path | None:
    """The file a rule's ``script:`` directive names, resolved like Snakemake does."""
    match = re.search(r"^\s+script:\s*\n\s+[\"']([^\"']+)[\"']", text, re.MULTILINE)
    return (Path(rules_dir) / match.group(1)).resolve() if match else None


def _digest(parts: Iterable[tuple[str, bytes]]) -> str:
    digest = hashlib.sha256()
    for name, data in parts:
        digest.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    return digest.hexdigest()


def code_files(rule: str, workflow_dir: Path, root: Path = PACKAGE_ROOT) -> list[Path]:
    """The rule's script, the package modules it imports, and the data files they name.

    A data file counts when its file name appears in one of those modules (the
    paper's tables in ``cpd/results/paper.py``), so editing the planner's job
    minutes reruns no expert.
    """
    rules_dir = Path(workflow_dir) / "rules"
    script = rule_script(rule_text(rules_dir, rule), rules_dir)
    closure = import_closure(script, root) if script is not None else []
    sources = [path.read_text() for path in closure]
    data = [p for p in package_data(root) if any(p.name in source for source in sources)]
    return [*closure, *data]


def rule_code(rule: str, workflow_dir: Path, root: Path = PACKAGE_ROOT) -> str:
    """Hex sha256 of what a rule executes: its text, its script and its import closure.

    Files enter by their names relative to the package (the script as
    ``script/NAME``), in the order of those names, so two checkouts of the same
    commit agree wherever they and the workflow's copy lie.
    """
    rules_dir = Path(workflow_dir) / "rules"
    text = rule_text(rules_dir, rule)
    files = {
        path.relative_to(root).as_posix()
        if path.is_relative_to(root)
        else f"script/{path.name}": path.read_bytes()
        for path in code_files(rule, workflow_dir, root)
    }
    return _digest([("rule", text.encode()), *sorted(files.items())])


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"


@cache
def simulator_data_files() -> tuple[Path, ...]:
    """The mesh files (from ``pybullet_data``) that the object catalog reads."""
    from cpd.sim.objects import data_files

    return tuple(Path(path) for path in data_files())


@cache
def _file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def environment() -> dict[str, Any]:
    """Python, machine, result-shaping package versions and the simulator's data files."""
    return {
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "machine": platform.machine(),
        "packages": {name: _version(name) for name in RESULT_PACKAGES},
        "data": {path.name: _file_sha256(path) for path in simulator_data_files()},
    }


def description_hash(description: Mapping[str, Any]) -> str:
    """Hex sha256 of a JSON-like description, independent of key order."""
    text = json.dumps(description, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()
