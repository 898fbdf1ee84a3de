"""Shared fixtures: the repository, validated configs, and a scratch copy of the workflow."""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import pytest

from cpd.config import Config, validate_config
from cpd.store.cache import CACHE_ENV

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = [sys.executable, "-m", "snakemake"]
WORKFLOW_FILES = ("Snakefile", "config.yaml", "workflow")
SMOKE = "workflow/configs/smoke.yaml"
SMOKE_RESULTS = "results-smoke"  # the smoke config's results_dir
MANIFEST = f"{SMOKE_RESULTS}/manifest.json"


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


def tiny_config(**overrides: Mapping[str, Any]) -> Config:
    """The schema defaults with ``overrides`` merged into their sections."""
    data: dict[str, Any] = {}
    for section, values in overrides.items():
        data[section] = dict(values) if isinstance(values, Mapping) else values
    return Config.from_dict(validate_config(data))


def copy_workflow(directory: Path) -> Path:
    """The Snakefile, config and workflow/ copied into ``directory`` (no results)."""
    for name in WORKFLOW_FILES:
        source = REPO / name
        if source.is_dir():
            shutil.copytree(source, directory / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(source, directory / name)
    return directory


@pytest.fixture
def workflow_copy(tmp_path: Path) -> Path:
    return copy_workflow(tmp_path)


def snakemake(
    directory: Path,
    *args: str,
    timeout: float = 120,
    cache: Path | str = "off",
    env: Mapping[str, str] | None = None,
) -> subprocess.CompletedProcess:
    """Run Snakemake in ``directory``; stdout and stderr together in ``.stdout``.

    The output cache is off unless ``cache`` names one: a test that builds
    results must compute them, not find them in the user's cache. ``env`` adds
    environment variables.
    """
    return subprocess.run(
        [*SNAKEMAKE, *args],
        env={**os.environ, CACHE_ENV: str(cache), **(env or {})},
        cwd=directory,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=timeout,
        check=False,
    )


def _session_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The temporary directory every pytest-xdist worker of this session shares."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@contextlib.contextmanager
def _exclusive(path: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``path`` (created): one worker at a time inside."""
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


@pytest.fixture(scope="session")
def smoke_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The output cache that ``smoke_tree`` fills as it computes (the cache drills' too)."""
    cache = _session_root(tmp_path_factory) / "smoke-cache"
    cache.mkdir(exist_ok=True)
    return cache


@pytest.fixture(scope="session")
def smoke_tree(tmp_path_factory: pytest.TempPathFactory, smoke_cache: Path) -> Path:
    """A workflow copy on which the smoke config has built every result (read-only use),
    computed into the empty ``smoke_cache``: one smoke build serves both, and every
    pytest-xdist worker (the first to ask builds it, the others wait for it)."""
    root = _session_root(tmp_path_factory)
    directory, done, failed = root / "smoke", root / "smoke.done", root / "smoke.failed"
    with _exclusive(root / "smoke.lock"):
        if failed.exists():
            pytest.fail(f"the shared smoke build failed:\n{failed.read_text()}")
        if not done.exists():
            directory.mkdir()
            copy_workflow(directory)
            result = snakemake(
                directory, "-j2", MANIFEST, "--configfile", SMOKE, timeout=1500, cache=smoke_cache
            )
            if result.returncode != 0:
                failed.write_text(result.stdout[-5000:])
                pytest.fail(f"the shared smoke build failed:\n{result.stdout[-5000:]}")
            done.touch()
    return directory


def _worker_group(item: pytest.Item) -> str | None:
    """The pytest-xdist group that keeps ``item`` on one worker with the other tests of
    its module, where the module builds a fixture of module scope (built once, not once
    per worker)."""
    info = getattr(item, "_fixtureinfo", None)
    if info is None:
        return None
    if any(defs and defs[-1].scope == "module" for defs in info.name2fixturedefs.values()):
        return item.module.__name__
    return None


def _order(item: pytest.Item, first_reader: pytest.Item | None) -> int:
    """Longest first, so two workers finish together: the shared smoke build starts at
    once (on one worker), the slow tests that do not wait for it run beside it, then
    the slow ones that read it, then the fast ones."""
    if item is first_reader:
        return 0
    if item.get_closest_marker("slow") is None:
        return 3
    return 2 if "smoke_tree" in item.fixturenames else 1


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    groups = {item: _worker_group(item) for item in items}
    for item, group in groups.items():
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))
    first_reader = next((i for i in items if "smoke_tree" in i.fixturenames), None)
    order = {item: _order(item, first_reader) for item in items}
    group_order: dict[str, int] = {}
    for item, group in groups.items():  # a group keeps its tests together, at its first's
        if group is not None:
            group_order[group] = min(group_order.get(group, 3), order[item])
    items.sort(key=lambda i: group_order[groups[i]] if groups[i] is not None else order[i])
