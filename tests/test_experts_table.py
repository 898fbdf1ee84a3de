"""The experts table: both physics, the paper, and training time, from real files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cpd.experts.scores import write_expert_scores
from cpd.results.experts_table import HEADERS, expert_row, experts_table, readable
from cpd.results.paper import load_paper, paper_expert_level
from cpd.sim.evaluate import EpisodeStats


def _stats(scores: list[float], upright: list[float] | None = None) -> EpisodeStats:
    n = len(scores)
    upright_scores = np.asarray(upright if upright is not None else scores)
    return EpisodeStats(np.zeros(n), np.asarray(scores), np.full(n, 100), upright_scores)


def test_row_reads_selection_both_physics_and_every_seeds_time(tmp_path: Path) -> None:
    (tmp_path / "selected.json").write_text(json.dumps({"seed": 1}))
    write_expert_scores(
        tmp_path / "scores.csv",
        "cube",
        _stats([100.0, 140.0]),
        _stats([60.0, 80.0], upright=[70.0, 20.0]),
        seed=0,
        paper=_stats([50.0, 30.0]),
    )
    metas, timings = [], []
    for seed, wall in ((0, 600.0), (1, 1200.0)):
        path = tmp_path / f"meta{seed}.json"
        path.write_text(json.dumps({"result": {"seed": seed, "total_timesteps": 2000}}))
        metas.append(path)
        timings.append(tmp_path / f"timing{seed}.json")
        timings[-1].write_text(json.dumps({"wall_s": wall}))
    row = expert_row(
        "cube", tmp_path / "selected.json", tmp_path / "scores.csv", metas, timings, 192.0
    )
    assert (row.seed, row.steps) == (1, 2000)
    assert (row.score, row.score_std) == (120.0, 20.0)
    assert (row.score_reference, row.score_reference_std) == (70.0, 10.0)
    # In hand: min(score, upright) per episode, so episode 0's 70 upright counts as its 60.
    assert row.in_hand_reference == 40.0 and row.score_paper_physics == 40.0
    assert row.reference_over_paper == pytest.approx(70 / 192)
    assert (row.wall_min, row.wall_min_all_seeds) == (20.0, 30.0)
    assert list(experts_table([row])["object"]) == ["cube"]
    assert set(readable(experts_table([row])).columns) == set(HEADERS.values())

    (tmp_path / "selected.json").write_text(json.dumps({"seed": 7}))
    with pytest.raises(ValueError, match="selected seed 7"):
        expert_row(
            "cube", tmp_path / "selected.json", tmp_path / "scores.csv", metas, timings, 192.0
        )


def test_paper_expert_level_is_table_two_naive_diagonal() -> None:
    """The paper states no expert score; its single-expert students are the level."""
    assert paper_expert_level(load_paper()) == {
        "cube": 242,
        "rect": 128,
        "bunny": 108,
        "cross": 128,
        "teddy": 126,
    }
