"""Tests for metrics, tables and figures against hand-computed fixtures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cpd.results import figures, tables

STREAM = ["cube", "rect", "bunny"]
EXPERTS = {"cube": 200.0, "rect": 120.0, "bunny": 100.0}

# Avg after experience: [240, 90, 53.333...], Avg row 127.777...
S_RUN_1 = np.array([[240.0, 40.0, 20.0], [60.0, 120.0, 90.0], [30.0, 30.0, 100.0]])
# Avg after experience: [200, 120, 90], Avg row 136.666...
S_RUN_2 = np.array([[200.0, 50.0, 10.0], [100.0, 140.0, 80.0], [60.0, 90.0, 120.0]])
# Avg after experience: [100, 50, 20], Avg row 56.666...
S_NAIVE = np.array([[100.0, 0.0, 0.0], [0.0, 100.0, 0.0], [-40.0, 0.0, 100.0]])


@pytest.fixture
def scores() -> dict[str, list[np.ndarray]]:
    # Deliberately not in Table III order.
    return {"Cumulative": [S_RUN_1, S_RUN_2], "ReplayRP": [S_RUN_2], "Naive": [S_NAIVE]}


def test_avg_after_experience_and_avg_row() -> None:
    np.testing.assert_allclose(tables.avg_after_experience(S_RUN_1), [240.0, 90.0, 160.0 / 3])
    assert tables.avg_row(S_RUN_1) == pytest.approx((240.0 + 90.0 + 160.0 / 3) / 3)


def test_forgetting_and_backward_transfer() -> None:
    # cube: best of (240, 60) minus 30; rect: 120 minus 30.
    np.testing.assert_allclose(tables.forgetting(S_RUN_1), [210.0, 90.0])
    assert tables.backward_transfer(S_RUN_1) == pytest.approx(((30 - 240) + (30 - 120)) / 2)
    # Naive: cube best 100, final -40; rect best 100, final 0.
    np.testing.assert_allclose(tables.forgetting(S_NAIVE), [140.0, 100.0])
    with pytest.raises(ValueError, match="two experiences"):
        tables.backward_transfer(S_RUN_1[:1])


def test_expert_ratio() -> None:
    ratio = tables.expert_ratio(S_RUN_1[-1], np.array([200.0, 120.0, 100.0]))
    np.testing.assert_allclose(ratio, [0.15, 0.25, 1.0])
    with pytest.raises(ValueError, match="non-zero"):
        tables.expert_ratio(S_RUN_1[-1], np.zeros(3))


def test_summarize_runs_gives_the_t_interval_over_runs() -> None:
    summary = tables.summarize_runs([1.0, 2.0, 3.0, 4.0])
    assert summary.mean == pytest.approx(2.5)
    assert summary.std == pytest.approx(np.sqrt(5.0 / 3.0))
    assert summary.n_runs == 4
    half = 3.182446305284263 * np.sqrt(5.0 / 3.0) / 2  # t(0.975, 3) x sd / sqrt(4)
    assert (summary.ci_low, summary.ci_high) == pytest.approx((2.5 - half, 2.5 + half))


def test_three_runs_no_longer_span_just_their_range() -> None:
    summary = tables.summarize_runs([93.0, 105.0, 117.0])
    assert summary.ci_low < 93.0 and summary.ci_high > 117.0


def test_summarize_single_run() -> None:
    summary = tables.summarize_runs([42.0])
    assert np.isnan(summary.std) and np.isnan(summary.ci_low) and np.isnan(summary.ci_high)
    assert (summary.mean, summary.n_runs) == (42.0, 1)


def test_cpd_table(scores: dict[str, list[np.ndarray]]) -> None:
    table = tables.cpd_table(scores, STREAM)
    assert list(table.columns) == ["experience", "Naive", "ReplayRP", "Cumulative"]
    assert list(table["experience"]) == [*STREAM, "Avg"]
    np.testing.assert_allclose(table["Cumulative"], [220.0, 105.0, 215.0 / 3, 1190.0 / 9])
    np.testing.assert_allclose(table["Naive"], [100.0, 50.0, 20.0, 170.0 / 3])
    np.testing.assert_allclose(table["ReplayRP"], [200.0, 120.0, 90.0, 410.0 / 3])
    # The Avg row is the mean of the rows above.
    for column in ("Naive", "ReplayRP", "Cumulative"):
        assert table[column].iloc[-1] == pytest.approx(table[column].iloc[:-1].mean())


def test_cpd_table_long(scores: dict[str, list[np.ndarray]]) -> None:
    long = tables.cpd_table_long(scores, STREAM)
    assert list(long.columns) == [
        "strategy",
        "experience",
        "mean",
        "std",
        "ci_low",
        "ci_high",
        "n_runs",
    ]
    assert len(long) == 3 * 4
    cell = long[(long["strategy"] == "Cumulative") & (long["experience"] == "rect")].iloc[0]
    assert cell["mean"] == pytest.approx(105.0)
    assert cell["std"] == pytest.approx(np.std([90.0, 120.0], ddof=1))
    assert cell["n_runs"] == 2
    half = 12.706204736174698 * cell["std"] / np.sqrt(2)  # t(0.975, 1): two runs say little
    assert (cell["ci_low"], cell["ci_high"]) == pytest.approx((105.0 - half, 105.0 + half))
    avg = long[(long["strategy"] == "Cumulative") & (long["experience"] == "Avg")].iloc[0]
    assert avg["mean"] == pytest.approx(1190.0 / 9)


def test_table_input_errors(scores: dict[str, list[np.ndarray]]) -> None:
    with pytest.raises(ValueError, match="unknown strategies"):
        tables.cpd_table({"Joint": [S_RUN_1]}, STREAM)
    with pytest.raises(ValueError, match="shape"):
        tables.cpd_table({"Naive": [S_RUN_1[:2]]}, STREAM)
    with pytest.raises(ValueError, match="no run"):
        tables.cpd_table({"Naive": []}, STREAM)
    with pytest.raises(ValueError, match="unique"):
        tables.cpd_table(scores, ["cube", "cube", "rect"])


def test_loss_table() -> None:
    joint = {"MSE": [[210.0, 130.0, 110.0], [190.0, 126.0, 120.0]], "KL": [[220.0, 127.0, 121.0]]}
    table = tables.loss_table(joint, EXPERTS, STREAM)
    assert list(table.columns) == ["loss", *STREAM, "Avg"]
    assert list(table["loss"]) == ["MSE", "KL", "Expert"]
    np.testing.assert_allclose(table.iloc[0, 1:].astype(float), [200.0, 128.0, 115.0, 443.0 / 3])
    np.testing.assert_allclose(table.iloc[1, 1:].astype(float), [220.0, 127.0, 121.0, 156.0])
    np.testing.assert_allclose(table.iloc[2, 1:].astype(float), [200.0, 120.0, 100.0, 140.0])
    long = tables.loss_table_long(joint, STREAM)
    mse_cube = long[(long["loss"] == "MSE") & (long["object"] == "cube")].iloc[0]
    assert mse_cube["std"] == pytest.approx(np.std([210.0, 190.0], ddof=1))


def test_baselines_table(scores: dict[str, list[np.ndarray]]) -> None:
    table = tables.baselines_table({"Cumulative": scores["Cumulative"]}, EXPERTS, STREAM)
    assert list(table.columns) == ["strategy", "experience", *STREAM, "Avg"]
    assert list(table["strategy"]) == ["Cumulative"] * 3 + ["Expert"]
    assert list(table["experience"]) == [*STREAM, ""]
    mean = (S_RUN_1 + S_RUN_2) / 2
    np.testing.assert_allclose(table.loc[:2, STREAM].to_numpy(dtype=float), mean)
    np.testing.assert_allclose(table.loc[:2, "Avg"], [220.0, 105.0, 215.0 / 3])
    np.testing.assert_allclose(table.loc[3, [*STREAM, "Avg"]].astype(float), [200, 120, 100, 140])
    both = tables.baselines_table(scores | {"ReplayRP": scores["ReplayRP"]}, EXPERTS, STREAM)
    assert list(dict.fromkeys(both["strategy"])) == ["Naive", "ReplayRP", "Cumulative", "Expert"]


def test_metrics_table(scores: dict[str, list[np.ndarray]]) -> None:
    metrics = tables.metrics_table({"Naive": scores["Naive"]}, STREAM, EXPERTS)
    assert list(metrics.columns[:3]) == ["strategy", "stores", "metric"]
    assert set(metrics["stores"]) == {"nothing"}
    by_name = metrics.set_index("metric")["mean"]
    assert by_name["avg"] == pytest.approx(170.0 / 3)
    assert by_name["final_avg"] == pytest.approx(20.0)
    assert by_name["forgetting"] == pytest.approx(120.0)
    assert by_name["bwt"] == pytest.approx(((-40 - 100) + (0 - 100)) / 2)
    assert by_name["expert_ratio"] == pytest.approx((-40 / 200 + 0 / 120 + 100 / 100) / 3)


def test_csv_is_rounded_and_byte_identical(
    tmp_path: Path, scores: dict[str, list[np.ndarray]]
) -> None:
    table = tables.cpd_table(scores, STREAM)
    first, second = tmp_path / "a" / "cpd_M10.csv", tmp_path / "b" / "cpd_M10.csv"
    tables.write_csv(table, first)
    tables.write_csv(tables.cpd_table(scores, STREAM), second)
    assert first.read_bytes() == second.read_bytes()
    lines = first.read_text().splitlines()
    assert lines[0] == "experience,Naive,ReplayRP,Cumulative"
    assert lines[-1] == "Avg,56.67,136.67,132.22"
    assert [p.name for p in first.parent.iterdir()] == ["cpd_M10.csv"]
    long_path = tmp_path / "long.csv"
    tables.write_csv(tables.cpd_table_long(scores, STREAM), long_path)
    assert pd.read_csv(long_path)["n_runs"].tolist()[:4] == [1, 1, 1, 1]


def test_csv_negative_zero_and_nan(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    tables.write_csv(pd.DataFrame({"name": ["a", "b"], "value": [-0.001, float("nan")]}), path)
    assert path.read_text() == "name,value\na,0.00\nb,\n"


def test_markdown(tmp_path: Path, scores: dict[str, list[np.ndarray]]) -> None:
    path = tmp_path / "cpd_M10.md"
    tables.write_markdown(tables.cpd_table(scores, STREAM), path)
    lines = path.read_text().splitlines()
    assert lines[0] == "| experience | Naive | ReplayRP | Cumulative |"
    assert lines[1] == "| --- | ---: | ---: | ---: |"
    assert lines[-1] == "| Avg | 56.67 | 136.67 | 132.22 |"
    tables.write_markdown(tables.cpd_table(scores, STREAM), path, title="Table III (scale: smoke)")
    titled = path.read_text().splitlines()
    assert titled[:2] == ["# Table III (scale: smoke)", ""] and titled[2:] == lines


def _assert_png(path: Path) -> bytes:
    content = path.read_bytes()
    assert content.startswith(b"\x89PNG\r\n\x1a\n")
    assert len(content) > 1000
    assert [p.name for p in path.parent.iterdir()] == [path.name]
    return content


def test_score_matrix_figure(tmp_path: Path) -> None:
    first, second = tmp_path / "a" / "s.png", tmp_path / "b" / "s.png"
    figures.plot_score_matrix(first, [S_RUN_1, S_RUN_2], STREAM, "Cumulative")
    figures.plot_score_matrix(second, [S_RUN_1, S_RUN_2], STREAM, "Cumulative")
    assert _assert_png(first) == _assert_png(second)
    with pytest.raises(ValueError, match="shape"):
        figures.plot_score_matrix(first, [S_RUN_1[:2]], STREAM, "Cumulative")


def test_avg_vs_memory_figure(tmp_path: Path) -> None:
    path = tmp_path / "avg.png"
    figures.plot_avg_vs_memory(
        path,
        {"ReplayRP": {10: [150.0, 156.0], 100: [168.0], 1000: [174.0, 170.0]}},
        references={"Naive": [89.0], "Cumulative": [170.0, 168.0]},
    )
    _assert_png(path)


def test_learning_curves_figure(tmp_path: Path) -> None:
    curve = tmp_path / "curves" / "cube.csv"
    curve.parent.mkdir()
    pd.DataFrame({"steps": [0, 100, 200], "return": [0.0, 5.0, 9.0], "score": [0, 30, 60]}).to_csv(
        curve, index=False
    )
    path = tmp_path / "fig" / "curves.png"
    figures.plot_learning_curves(path, {"cube seed 0": curve})
    _assert_png(path)
    bad = tmp_path / "curves" / "bad.csv"
    pd.DataFrame({"steps": [0], "return": [0.0]}).to_csv(bad, index=False)
    with pytest.raises(ValueError, match="score"):
        figures.plot_learning_curves(path, {"bad": bad})


def test_ours_vs_paper_figure(tmp_path: Path) -> None:
    comparison = pd.DataFrame(
        {
            "table": ["cpd", "cpd", "experts"],
            "paper": [161.0, 89.0, 242.0],
            "ours": [102.0, 56.0, 85.0],
        }
    )
    first, second = tmp_path / "a" / "f.png", tmp_path / "b" / "f.png"
    figures.plot_ours_vs_paper(comparison, first, "Ours against the paper (scale: default)")
    figures.plot_ours_vs_paper(comparison, second, "Ours against the paper (scale: default)")
    assert _assert_png(first) == _assert_png(second)
