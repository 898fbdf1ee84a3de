"""Continual-learning metrics over score matrices, and the paper's tables.

A score matrix ``S`` has shape (n_experiences, n_objects): ``S[i, j]`` is the
task score in degrees of the student after experience ``i`` on object ``j`` of
the stream (stream order). One matrix per independent run; tables report the
mean over runs, long-format tables also std, the 95% t-interval over runs
(cpd.results.stats) and the number of runs.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from cpd.distill.strategies import STRATEGIES as REGISTRY
from cpd.results import stats
from cpd.store.provenance import atomic_path

PAPER_COLUMNS = ("Naive", "ReplayBR", "ReplayRP", "ReplayRPR", "ReplayEX", "Cumulative")
"""The paper's Table III columns, in its order."""
STRATEGIES = (*PAPER_COLUMNS, *(n for n in REGISTRY if n not in PAPER_COLUMNS and n != "Joint"))
"""Table columns: the paper's, then strategies of our own in the registry's order."""

AVG = "Avg"
EXPERT = "Expert"
DECIMALS = 2
"""Decimals of every number written to CSV or Markdown."""

STAT_COLUMNS = ("mean", "std", "ci_low", "ci_high", "n_runs")


@dataclass(frozen=True)
class RunSummary:
    """One quantity over independent runs: mean, sample std (ddof 1; NaN for one
    run) and the 95% t-interval of the mean over runs, in the quantity's units."""

    mean: float
    std: float
    ci_low: float
    ci_high: float
    n_runs: int


def avg_after_experience(scores: np.ndarray) -> np.ndarray:
    """Mean of ``S[i, :i+1]`` (objects encountered so far), shape (n_experiences,), degrees."""
    matrix = _matrix(scores)
    return np.array([matrix[i, : i + 1].mean() for i in range(matrix.shape[0])])


def avg_row(scores: np.ndarray) -> float:
    """Mean over experiences of ``avg_after_experience``: the table's Avg row, degrees."""
    return float(avg_after_experience(scores).mean())


def forgetting(scores: np.ndarray) -> np.ndarray:
    """Per object ``j`` seen before the last experience: its best score after any
    earlier experience ``l < last`` minus its final score (Chaudhry et al. 2018;
    an object can score before it is trained on, by transfer). Shape
    (n_experiences - 1,), degrees."""
    matrix = _matrix(scores)
    last = matrix.shape[0] - 1
    return np.array([matrix[:last, j].max() - matrix[last, j] for j in range(last)])


def backward_transfer(scores: np.ndarray) -> float:
    """Mean over ``j < last`` of ``S[last, j] - S[j, j]`` (negative: forgetting), degrees."""
    matrix = _matrix(scores)
    last = matrix.shape[0] - 1
    if last < 1:
        raise ValueError("backward transfer needs at least two experiences")
    return float(np.mean([matrix[last, j] - matrix[j, j] for j in range(last)]))


def expert_ratio(scores: np.ndarray, expert_scores: np.ndarray) -> np.ndarray:
    """Student score over expert score, elementwise; the last axis runs over objects."""
    expert = np.asarray(expert_scores, dtype=np.float64)
    if np.any(expert == 0):
        raise ValueError(f"expert scores must be non-zero for a ratio, got {expert}")
    return np.asarray(scores, dtype=np.float64) / expert


def summarize_runs(values: Sequence[float] | np.ndarray) -> RunSummary:
    """Mean, std and the 95% t-interval of the mean over runs (cpd.results.stats):
    NaN bounds and std for a single run, which gives no spread."""
    summary = stats.interval(values)
    return RunSummary(summary.estimate, summary.std, summary.low, summary.high, summary.n_runs)


def cpd_table_long(
    scores: Mapping[str, Sequence[np.ndarray]], stream: Sequence[str]
) -> pd.DataFrame:
    """Every cell of ``cpd_table`` with its run statistics.

    Columns: strategy, experience (stream names, then ``Avg``), mean, std,
    ci_low, ci_high, n_runs; rows strategy-major in ``STRATEGIES`` order.
    """
    _check_names(stream)
    records = []
    for strategy in _strategies(scores):
        runs = _runs(scores[strategy], len(stream), strategy)
        per_experience = np.array([avg_after_experience(s) for s in runs])
        for i, experience in enumerate(stream):
            records.append(
                _cell({"strategy": strategy, "experience": experience}, per_experience[:, i])
            )
        records.append(
            _cell({"strategy": strategy, "experience": AVG}, per_experience.mean(axis=1))
        )
    return pd.DataFrame.from_records(records)


def cpd_table(scores: Mapping[str, Sequence[np.ndarray]], stream: Sequence[str]) -> pd.DataFrame:
    """The paper's Table III section for one memory size.

    ``scores`` maps strategy names (from ``STRATEGIES``) to one score matrix per
    run, each (len(stream), len(stream)). Column ``experience`` holds the stream
    then ``Avg``; one column per present strategy, in ``STRATEGIES`` order, holds
    the mean over runs of the Avg after that experience (degrees); the Avg row is
    the mean of the rows above.
    """
    long = cpd_table_long(scores, stream)
    wide = long.pivot(index="experience", columns="strategy", values="mean")
    wide = wide.loc[[*stream, AVG], _strategies(scores)]
    wide.columns.name = None
    return wide.reset_index()


def loss_table_long(
    joint_scores: Mapping[str, Sequence[Sequence[float]]], objects: Sequence[str]
) -> pd.DataFrame:
    """Every run-based cell of ``loss_table``: loss, object (then ``Avg``), run statistics."""
    _check_names(objects)
    if not joint_scores:
        raise ValueError("no loss given")
    records = []
    for loss, rows in joint_scores.items():
        runs = np.asarray(rows, dtype=np.float64)
        if runs.ndim != 2 or runs.shape[1] != len(objects) or runs.shape[0] == 0:
            raise ValueError(
                f"joint scores of loss {loss!r} have shape {runs.shape}, "
                f"expected (n_runs >= 1, {len(objects)})"
            )
        for j, obj in enumerate(objects):
            records.append(_cell({"loss": loss, "object": obj}, runs[:, j]))
        records.append(_cell({"loss": loss, "object": AVG}, runs.mean(axis=1)))
    return pd.DataFrame.from_records(records)


def loss_table(
    joint_scores: Mapping[str, Sequence[Sequence[float]]],
    expert_scores: Mapping[str, float],
    objects: Sequence[str],
) -> pd.DataFrame:
    """The paper's Table I: Joint training per loss, mean over runs (degrees).

    ``joint_scores`` maps a loss name to one row of scores per run, ordered like
    ``objects``; ``expert_scores`` maps each object to its expert's score. Rows:
    the losses in the given order, then ``Expert``; columns: loss, the objects, Avg.
    """
    long = loss_table_long(joint_scores, objects)
    wide = long.pivot(index="loss", columns="object", values="mean")
    wide = wide.loc[list(joint_scores), [*objects, AVG]]
    wide.loc[EXPERT] = _expert_row(expert_scores, objects)
    wide.columns.name = None
    return wide.reset_index(names="loss")


def baselines_table_long(
    scores: Mapping[str, Sequence[np.ndarray]], stream: Sequence[str]
) -> pd.DataFrame:
    """Every run-based cell of ``baselines_table``: strategy, experience, object
    (the stream, then ``Avg`` = mean over encountered objects), run statistics."""
    _check_names(stream)
    records = []
    for strategy in _strategies(scores):
        runs = np.array(_runs(scores[strategy], len(stream), strategy))
        averages = np.array([avg_after_experience(s) for s in runs])
        for i, experience in enumerate(stream):
            keys = {"strategy": strategy, "experience": experience}
            for j, obj in enumerate(stream):
                records.append(_cell({**keys, "object": obj}, runs[:, i, j]))
            records.append(_cell({**keys, "object": AVG}, averages[:, i]))
    return pd.DataFrame.from_records(records)


def baselines_table(
    scores: Mapping[str, Sequence[np.ndarray]],
    expert_scores: Mapping[str, float],
    stream: Sequence[str],
) -> pd.DataFrame:
    """The paper's Table II: experience x object score matrices, mean over runs (degrees).

    ``scores`` is as for ``cpd_table`` (the paper passes Naive and Cumulative).
    Columns: strategy, experience, the stream's objects, Avg (over encountered
    objects). A final ``Expert`` row (empty experience) holds the experts' scores.
    """
    long = baselines_table_long(scores, stream)
    wide = long.pivot(index=["strategy", "experience"], columns="object", values="mean")
    order = [(strategy, experience) for strategy in _strategies(scores) for experience in stream]
    wide = wide.loc[order, [*stream, AVG]]
    wide.loc[(EXPERT, ""), :] = _expert_row(expert_scores, stream)
    wide.columns.name = None
    return wide.reset_index()


def metrics_table(
    scores: Mapping[str, Sequence[np.ndarray]],
    stream: Sequence[str],
    expert_scores: Mapping[str, float] | None = None,
) -> pd.DataFrame:
    """Continual-learning metrics beyond the paper, per strategy, over runs.

    Metrics: ``avg`` (Avg row), ``final_avg`` (Avg after the last experience),
    ``forgetting`` (mean over objects), ``bwt`` (backward transfer), all degrees,
    and with ``expert_scores`` ``expert_ratio`` (mean over objects of the final
    score over the expert's). Columns: strategy, what it keeps between experiences
    (``stores``: episodes, parameters or nothing; the paper's privacy question), metric,
    run statistics.
    """
    if len(stream) < 2:
        raise ValueError("forgetting and backward transfer need a stream of two or more")
    _check_names(stream)
    metrics = {
        "avg": avg_row,
        "final_avg": lambda s: float(avg_after_experience(s)[-1]),
        "forgetting": lambda s: float(forgetting(s).mean()),
        "bwt": backward_transfer,
    }
    if expert_scores is not None:
        expert = _expert_row(expert_scores, stream)[:-1]
        metrics["expert_ratio"] = lambda s: float(expert_ratio(s[-1], expert).mean())
    records = []
    for strategy in _strategies(scores):
        runs = _runs(scores[strategy], len(stream), strategy)
        for name, metric in metrics.items():
            values = [metric(s) for s in runs]
            keys = {"strategy": strategy, "stores": REGISTRY[strategy].stores, "metric": name}
            records.append(_cell(keys, values))
    return pd.DataFrame.from_records(records)


def to_markdown(table: pd.DataFrame, decimals: int = DECIMALS) -> str:
    """A GitHub pipe table; floats with ``decimals`` places, NaN as an empty cell."""
    header = [str(column) for column in table.columns]
    numeric = [pd.api.types.is_numeric_dtype(table[column]) for column in table.columns]
    lines = [
        "| " + " | ".join(header) + " |",
        "| " + " | ".join("---:" if is_num else "---" for is_num in numeric) + " |",
    ]
    for row in table.itertuples(index=False):
        lines.append("| " + " | ".join(_markdown_cell(value, decimals) for value in row) + " |")
    return "\n".join(lines) + "\n"


def write_csv(table: pd.DataFrame, path: str | os.PathLike[str], decimals: int = DECIMALS) -> None:
    """Write ``table`` as CSV with floats rounded to ``decimals``, atomically.

    Identical tables give byte-identical files (no index, ``\\n`` line ends, -0 as 0).
    """
    with atomic_path(path) as tmp_path:
        _rounded(table, decimals).to_csv(
            tmp_path, index=False, float_format=f"%.{decimals}f", lineterminator="\n"
        )


def write_markdown(
    table: pd.DataFrame,
    path: str | os.PathLike[str],
    decimals: int = DECIMALS,
    title: str | None = None,
) -> None:
    """Write ``to_markdown(table)`` to ``path``, atomically, under ``# title`` if given."""
    heading = f"# {title}\n\n" if title else ""
    with atomic_path(path) as tmp_path:
        tmp_path.write_text(heading + to_markdown(table, decimals), encoding="utf-8")


def _matrix(scores: np.ndarray) -> np.ndarray:
    matrix = np.asarray(scores, dtype=np.float64)
    if matrix.ndim != 2 or matrix.shape[0] < 1 or matrix.shape[0] > matrix.shape[1]:
        raise ValueError(
            f"score matrix must be (n_experiences, n_objects) with "
            f"1 <= n_experiences <= n_objects, got shape {matrix.shape}"
        )
    return matrix


def _strategies(scores: Mapping[str, object]) -> list[str]:
    """Present strategies in ``STRATEGIES`` order; unknown names are an error."""
    unknown = sorted(set(scores) - set(STRATEGIES))
    if unknown:
        raise ValueError(f"unknown strategies {unknown}; expected names from {STRATEGIES}")
    if not scores:
        raise ValueError("no strategy given")
    return [strategy for strategy in STRATEGIES if strategy in scores]


def _check_names(names: Sequence[str]) -> None:
    """Stream or object names label rows and columns: unique, and not ``Avg``/``Expert``."""
    if len(set(names)) != len(names) or AVG in names or EXPERT in names:
        raise ValueError(f"names must be unique and not {AVG!r} or {EXPERT!r}, got {list(names)}")


def _runs(runs: Sequence[np.ndarray], n: int, strategy: str) -> list[np.ndarray]:
    """Each run's score matrix, checked to be (n, n) for a stream of ``n`` objects."""
    matrices = [np.asarray(s, dtype=np.float64) for s in runs]
    if not matrices:
        raise ValueError(f"strategy {strategy!r} has no run")
    for k, matrix in enumerate(matrices):
        if matrix.shape != (n, n):
            raise ValueError(
                f"run {k} of strategy {strategy!r} has shape {matrix.shape}, "
                f"expected ({n}, {n}) for a stream of {n} objects"
            )
    return matrices


def _cell(keys: Mapping[str, str], values: Sequence[float] | np.ndarray) -> dict[str, object]:
    summary = summarize_runs(values)
    return {
        **keys,
        "mean": summary.mean,
        "std": summary.std,
        "ci_low": summary.ci_low,
        "ci_high": summary.ci_high,
        "n_runs": summary.n_runs,
    }


def _expert_row(expert_scores: Mapping[str, float], objects: Sequence[str]) -> np.ndarray:
    """Expert scores in ``objects`` order, then their mean (the Avg column)."""
    missing = [obj for obj in objects if obj not in expert_scores]
    if missing:
        raise ValueError(f"expert_scores lacks objects {missing}")
    row = np.array([float(expert_scores[obj]) for obj in objects])
    return np.append(row, row.mean())


def _rounded(table: pd.DataFrame, decimals: int) -> pd.DataFrame:
    """Floats rounded to ``decimals``; adding 0.0 turns -0.0 into 0.0."""
    rounded = table.copy()
    for column in rounded.columns:
        if pd.api.types.is_float_dtype(rounded[column]):
            rounded[column] = rounded[column].round(decimals) + 0.0
    return rounded


def _markdown_cell(value: object, decimals: int) -> str:
    if isinstance(value, float | np.floating):
        return "" if np.isnan(value) else f"{np.round(float(value), decimals) + 0.0:.{decimals}f}"
    return str(value).replace("|", "\\|")
