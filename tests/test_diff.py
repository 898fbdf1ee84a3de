"""``cpd diff``: settings, code and table cells of two results trees, with paired intervals."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cpd.cli import main
from cpd.distill.scores import ScoreMatrix, write_episode_scores
from cpd.results.diff import diff_results
from cpd.results.tables import cpd_table_long, write_csv

STREAM = ("cube", "rect")
RUNS, EPISODES = 3, 6


def _episodes(run: int, offset: float, jitter: float) -> np.ndarray:
    """Shared episode noise (the same starts in both trees) plus a tree's own ``jitter``."""
    shape = (len(STREAM), len(STREAM), EPISODES)
    shared = np.random.default_rng(run).normal(0.0, 30.0, shape)
    own = np.random.default_rng([run, int(offset * 10)]).normal(0.0, jitter, shape)
    return 100.0 + offset + shared + own


def _tree(root: Path, lr: float, offsets: dict[str, float], jitter: float = 0.0) -> Path:
    """A results tree of continual runs (episodes.csv, meta.json) and its Table III."""
    matrices = {}
    for strategy, offset in offsets.items():
        matrices[strategy] = []
        for run in range(RUNS):
            episodes = _episodes(run, offset, jitter if offset else 0.0)
            directory = root / "cpd" / strategy / "M100" / "kl" / f"run{run}"
            directory.mkdir(parents=True)
            matrix = ScoreMatrix(STREAM, STREAM, episodes.mean(axis=2))
            write_episode_scores(directory / "episodes.csv", matrix, episodes)
            config = {"strategy": strategy, "memory_size": 100, "loss": "kl", "run": run}
            provenance = {
                "stage": "distill",
                "code_hash": "c0de",
                "config": {**config, "distill": {"lr": lr}},
                "versions": {"torch": "2.13.0+cpu"},
            }
            meta = {"experiences": list(STREAM), "objects": list(STREAM), "provenance": provenance}
            (directory / "meta.json").write_text(json.dumps(meta))
            matrices[strategy].append(matrix.scores)
    (root / "tables").mkdir()
    write_csv(cpd_table_long(matrices, list(STREAM)), root / "tables" / "cpd_M100_long.csv")
    return root


def test_identical_trees_do_not_differ(tmp_path: Path, capsys) -> None:
    offsets = {"Naive": 0.0, "ReplayBR": 0.0}
    a = _tree(tmp_path / "a", 1.0, offsets)
    b = _tree(tmp_path / "b", 1.0, offsets)
    assert diff_results(a, b).empty
    assert main(["diff", str(a), str(b)]) == 0
    assert "no difference" in capsys.readouterr().out


def test_a_changed_setting_shows_its_key_values_and_resolved_cells(tmp_path: Path, capsys) -> None:
    a = _tree(tmp_path / "a", 1.0, {"Naive": 0.0, "ReplayBR": 0.0})
    b = _tree(tmp_path / "b", 0.5, {"Naive": 0.0, "ReplayBR": 40.0}, jitter=10.0)
    result = diff_results(a, b)
    assert result.settings == [("distill.lr", "1.0", "0.5")]
    changed = {(c.cell, c.column): c for c in result.cells}
    assert not any(cell.startswith("Naive") for cell, _ in changed)  # same runs, same cells
    avg = changed[("ReplayBR/Avg", "mean")]
    assert avg.difference == pytest.approx(40.0, abs=5.0)
    low, high = avg.interval
    assert 0 < low < avg.difference < high  # the paired interval resolves a 40 degree shift
    assert main(["diff", str(a), str(b)]) == 1
    out = capsys.readouterr().out
    assert "distill.lr: 1.0 -> 0.5" in out and "ReplayBR/Avg mean:" in out


def test_a_shift_inside_the_episode_noise_has_an_interval_across_zero(tmp_path: Path) -> None:
    a = _tree(tmp_path / "a", 1.0, {"ReplayBR": 0.0})
    b = _tree(tmp_path / "b", 1.0, {"ReplayBR": 0.5}, jitter=10.0)
    (cube,) = [
        c for c in diff_results(a, b).cells if (c.cell, c.column) == ("ReplayBR/cube", "mean")
    ]
    assert cube.interval[0] < 0 < cube.interval[1]


def test_different_runs_get_no_paired_interval(tmp_path: Path) -> None:
    a = _tree(tmp_path / "a", 1.0, {"ReplayBR": 0.0})
    b = _tree(tmp_path / "b", 1.0, {"ReplayBR": 10.0})
    for path in (b / "cpd" / "ReplayBR" / "M100" / "kl" / "run2").iterdir():
        path.unlink()
    (avg,) = [c for c in diff_results(a, b).cells if (c.cell, c.column) == ("ReplayBR/Avg", "mean")]
    assert avg.interval is None


def test_a_directory_without_provenance_is_an_error(tmp_path: Path, capsys) -> None:
    a = _tree(tmp_path / "a", 1.0, {"Naive": 0.0})
    (tmp_path / "empty").mkdir()
    assert main(["diff", str(a), str(tmp_path / "empty")]) == 2
    assert "no provenance record" in capsys.readouterr().err
