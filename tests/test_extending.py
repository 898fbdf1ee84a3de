"""docs/extending.md's strategy of one's own: a file outside the package, named by the
config, runs through the real workflow and lands in the smoke tables."""

from __future__ import annotations

import csv
import shutil
import sys
from pathlib import Path

import pytest
from conftest import REPO, SMOKE, SMOKE_RESULTS, copy_workflow, snakemake

from cpd.config import ConfigError, validate_config
from cpd.distill.plugins import load_strategy_modules, module_name
from cpd.distill.strategies import STRATEGIES, Naive, register_strategy

TOY = "docs/examples/toy_strategy.py"
OVERLAY = "workflow/configs/toy_strategy.yaml"


def test_register_refuses_what_is_not_a_new_named_strategy() -> None:
    with pytest.raises(TypeError, match="not a Strategy subclass"):
        register_strategy(dict)

    class Unnamed(Naive):
        pass

    with pytest.raises(ValueError, match="needs a name"):
        register_strategy(Unnamed)

    class Clash(Naive):
        name = "Naive"

    with pytest.raises(ValueError, match="exists already"):
        register_strategy(Clash)
    assert STRATEGIES["Naive"] is Naive


def test_a_config_names_its_strategy_file_and_the_check_knows_its_strategies(
    tmp_path: Path,
) -> None:
    source = tmp_path / "mine.py"
    source.write_text(
        "from cpd.distill.strategies import Naive, register_strategy\n\n\n"
        "@register_strategy\nclass MineOnly(Naive):\n    name = 'MineOnly'\n    baseline = False\n"
    )
    with pytest.raises(ConfigError, match="'MineOnly' is not one of"):
        validate_config({"strategies": ["MineOnly"]})
    try:
        config = validate_config({"strategies": ["MineOnly"], "strategy_modules": [str(source)]})
        assert config["strategies"] == ["MineOnly"] and "MineOnly" in STRATEGIES
        assert load_strategy_modules([source]) == []  # loaded once
    finally:
        STRATEGIES.pop("MineOnly", None)
        sys.modules.pop(module_name(source.resolve()), None)


@pytest.mark.slow
def test_the_guides_strategy_runs_in_the_smoke_tables_beside_naive(
    tmp_path: Path, smoke_tree: Path, smoke_cache: Path
) -> None:
    """ToyNaive is Naive under another name: same seeds, so its column equals Naive's."""
    directory = copy_workflow(tmp_path)
    (directory / TOY).parent.mkdir(parents=True)
    shutil.copy(REPO / TOY, directory / TOY)
    table = f"{SMOKE_RESULTS}/tables/cpd_M100.csv"
    result = snakemake(
        directory, "-j2", table, "--configfile", SMOKE, OVERLAY, timeout=1200, cache=smoke_cache
    )
    assert result.returncode == 0, result.stdout[-4000:]
    with open(directory / table, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["experience"] for r in rows][-1] == "Avg"
    assert {"Naive", "ToyNaive"} <= set(rows[0])
    assert all(r["ToyNaive"] == r["Naive"] and r["Naive"] != "" for r in rows)
    log = directory / "logs/smoke/distill/ToyNaive/kl/run0.log"
    assert "ToyNaive" in log.read_text()
