"""The paper as data, the comparison with it, and the findings' verdicts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from cpd.results.paper import compare, comparison_markdown, load_paper, memory_note, our_cells
from cpd.results.tables import baselines_table_long, cpd_table_long, loss_table_long, write_csv

STREAM = ["cube", "rect", "bunny", "cross", "teddy"]


def test_paper_data_holds_every_table() -> None:
    paper = load_paper()
    counts = paper.groupby("table").size().to_dict()
    assert counts == {"loss": 18, "baselines": 60, "cpd": 108, "experts": 15}
    avg = paper[(paper.table == "cpd") & (paper.experience == "Avg")]
    row = avg[avg.memory_size == "100"].set_index("key")["paper"]
    assert row.to_dict() == {
        "Naive": 89,
        "ReplayBR": 161,
        "ReplayRP": 168,
        "ReplayRPR": 170,
        "ReplayEX": 156,
        "Cumulative": 170,
    }
    naive_final = paper[(paper.key == "Naive") & (paper.experience == "teddy")]
    assert naive_final.set_index("object").loc["Avg", "paper"] == 21


def _matrices(final_old: float, runs: int = 3, seed: int = 0) -> list[np.ndarray]:
    """Score matrices that learn each object (200) and keep old ones at ``final_old``."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(runs):
        matrix = np.full((5, 5), 0.0)
        for i in range(5):
            matrix[i, :i] = final_old + rng.normal(0, 2, i)
            matrix[i, i] = 200 + rng.normal(0, 2)
        out.append(matrix)
    return out


def _tables(tmp_path: Path, naive_old: float, replay_old: dict[str, float]) -> pd.DataFrame:
    baselines = {"Naive": _matrices(naive_old), "Cumulative": _matrices(190)}
    write_csv(baselines_table_long(baselines, STREAM), tmp_path / "baselines_long.csv")
    joint = {
        loss: [[v] * 5 for v in (s, s + 1, s - 1)]
        for loss, s in (("mse", 140.0), ("nll", 100.0), ("kl", 142.0))
    }
    write_csv(loss_table_long(joint, STREAM), tmp_path / "loss_long.csv")
    paths = {}
    for m in (10, 100):
        scores = {
            **baselines,
            **{s: _matrices(v * (0.5 if m == 10 else 1)) for s, v in replay_old.items()},
        }
        write_csv(cpd_table_long(scores, STREAM), tmp_path / f"cpd_M{m}_long.csv")
        paths[m] = tmp_path / f"cpd_M{m}_long.csv"
    experts = dict(zip(STREAM, [190.0, 130.0, 120.0, 150.0, 110.0], strict=True))
    reference = {name: score / 2 for name, score in experts.items()}
    ours = our_cells(
        paths,
        tmp_path / "loss_long.csv",
        tmp_path / "baselines_long.csv",
        {"Expert": experts, "Expert, reference physics": reference},
    )
    return compare(load_paper(), ours)


def test_comparison_places_our_cells_beside_the_paper(tmp_path: Path) -> None:
    replay = {"ReplayBR": 180, "ReplayRP": 185, "ReplayRPR": 186, "ReplayEX": 150}
    comparison = _tables(tmp_path, naive_old=5, replay_old=replay)
    cell = comparison[(comparison.table == "loss") & (comparison.key == "kl")]
    cell = cell.set_index("object").loc["Avg"]
    assert cell.paper == 142 and cell.ours == 142 and cell.ratio == 1.0
    assert set(comparison.table) == {"loss", "baselines", "cpd", "experts"}
    assert not (comparison.memory_size == "1000").any()  # not produced, not compared
    assert "| kl |" in comparison_markdown(comparison)
    experts = comparison[comparison.table == "experts"].set_index(["key", "object"])
    assert experts.loc[("Expert", "cube")].ours == 190
    assert experts.loc[("Expert, reference physics", "cube")].ours == 95
    assert experts.loc[("Expert, reference physics", "cube")].ratio == 95 / 242


def test_memory_note_says_what_each_memory_keeps() -> None:
    note = memory_note([10, 100, 1000], 500)
    assert "a demonstration has 500 episodes here" in note
    assert "M = 10: 5 episodes, 1%; M = 100: 50 episodes, 10%; M = 1000: 500 episodes, 100%" in note
    assert memory_note([100], 1000).startswith("Memory sizes are the paper's")
    assert "M = 100: 1 episode, 50%" in memory_note([100], 2)
