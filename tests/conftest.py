"""Shared fixtures: the repository, validated configs, and a scratch copy of the workflow."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Mapping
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


@pytest.fixture(scope="session")
def smoke_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The output cache that ``smoke_tree`` fills as it computes (the cache drills' too)."""
    return tmp_path_factory.mktemp("smoke-cache")


@pytest.fixture(scope="session")
def smoke_tree(tmp_path_factory: pytest.TempPathFactory, smoke_cache: Path) -> Path:
    """A workflow copy on which the smoke config has built every result (read-only use),
    computed into the empty ``smoke_cache``: one smoke build serves both."""
    directory = copy_workflow(tmp_path_factory.mktemp("smoke"))
    result = snakemake(
        directory, "-j2", MANIFEST, "--configfile", SMOKE, timeout=1500, cache=smoke_cache
    )
    assert result.returncode == 0, result.stdout[-5000:]
    return directory
