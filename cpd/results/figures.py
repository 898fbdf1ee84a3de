"""Figures of the results, one PNG per call, drawn with matplotlib's Agg canvas.

Figures are built on ``matplotlib.figure.Figure`` (no pyplot, no global
backend switch), written atomically, and deterministic: equal inputs give
byte-identical PNGs with the same matplotlib version.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cpd.results.tables import STRATEGIES, summarize_runs
from cpd.store.provenance import atomic_path

DPI = 100
CURVE_COLUMNS = ("steps", "return", "score")
"""Columns an expert learning-curve CSV must have (score in degrees)."""


def plot_score_matrix(
    path: str | os.PathLike[str],
    score_runs: Sequence[np.ndarray],
    stream: Sequence[str],
    title: str,
    limit: float | None = None,
) -> None:
    """Heatmap of the score matrix S (degrees), mean over runs, annotated per cell.

    ``score_runs`` holds one (len(stream), len(stream)) matrix per run; rows are
    experiences, columns the evaluated objects, both in stream order. The
    colour scale runs from ``-limit`` to ``limit`` (default: the largest |S|).
    """
    runs = np.asarray(score_runs, dtype=np.float64)
    n = len(stream)
    if runs.ndim != 3 or runs.shape[1:] != (n, n) or runs.shape[0] == 0:
        raise ValueError(f"score_runs has shape {runs.shape}, expected (n_runs >= 1, {n}, {n})")
    matrix = runs.mean(axis=0)
    fig = Figure(figsize=(1.2 * n + 2.5, 1.0 * n + 1.5), dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    # Centred on 0 (clockwise is negative), the same scale for every figure that
    # passes the same ``limit``, so colours compare across strategies.
    limit = limit or float(np.max(np.abs(matrix))) or 1.0
    image = ax.imshow(matrix, cmap="RdBu_r", vmin=-limit, vmax=limit)
    fig.colorbar(image, ax=ax, label="task score [deg]")
    ax.set_xticks(range(n), labels=list(stream))
    ax.set_yticks(range(n), labels=list(stream))
    ax.set_xlabel("evaluated object")
    ax.set_ylabel("after experience")
    for i in range(n):
        for j in range(n):
            color = "white" if abs(matrix[i, j]) > 0.6 * limit else "black"
            ax.text(j, i, f"{matrix[i, j]:.0f}", ha="center", va="center", color=color)
    n_runs = runs.shape[0]
    ax.set_title(f"{title} (mean of {n_runs} run{'s' if n_runs != 1 else ''})")
    fig.tight_layout()
    _save(fig, path)


def plot_avg_vs_memory(
    path: str | os.PathLike[str],
    avg_by_memory: Mapping[str, Mapping[int, Sequence[float]]],
    references: Mapping[str, Sequence[float]] | None = None,
) -> None:
    """Table III's Avg (degrees) per replay strategy against memory size M (episodes).

    ``avg_by_memory[strategy][M]`` holds one Avg per run; lines show the mean,
    error bars the std over runs. ``references`` (e.g. Naive and Cumulative,
    which do not depend on M) are drawn as horizontal lines at their mean.
    """
    if not avg_by_memory:
        raise ValueError("avg_by_memory holds no strategy")
    fig = Figure(figsize=(6.0, 4.0), dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for strategy in _ordered(avg_by_memory):
        memory_sizes = sorted(avg_by_memory[strategy])
        summaries = [summarize_runs(avg_by_memory[strategy][m]) for m in memory_sizes]
        means = [s.mean for s in summaries]
        stds = [0.0 if np.isnan(s.std) else s.std for s in summaries]
        ax.errorbar(memory_sizes, means, yerr=stds, marker="o", capsize=3, label=strategy)
    for index, name in enumerate(_ordered(references or {})):
        ax.axhline(
            summarize_runs(references[name]).mean,
            linestyle="--",
            color=f"C{len(avg_by_memory) + index}",
            label=name,
        )
    ax.set_xscale("log")
    ax.set_xlabel("memory size M [episodes]")
    ax.set_ylabel("Avg task score [deg]")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    _save(fig, path)


def plot_learning_curves(
    path: str | os.PathLike[str],
    curves: Mapping[str, str | os.PathLike[str]],
    title: str = "",
    selected: str | None = None,
) -> None:
    """Expert learning curves: evaluation return and task score (degrees) vs env steps.

    ``curves`` maps a label (e.g. ``cube seed 3``) to a CSV with columns
    ``steps``, ``return``, ``score``; one line per CSV in each of two panels.
    The ``selected`` label is drawn thick and marked in the legend.
    """
    if not curves:
        raise ValueError("no learning curve given")
    fig = Figure(figsize=(10.0, 4.0), dpi=DPI)
    FigureCanvasAgg(fig)
    ax_return, ax_score = fig.subplots(1, 2, sharex=True)
    for label, csv_path in curves.items():
        curve = pd.read_csv(csv_path)
        missing = [column for column in CURVE_COLUMNS if column not in curve.columns]
        if missing:
            raise ValueError(f"{csv_path}: learning curve lacks columns {missing}")
        chosen = label == selected
        style = {
            "linewidth": 2.5 if chosen else 1.0,
            "label": f"{label} (selected)" if chosen else label,
        }
        ax_return.plot(curve["steps"], curve["return"], **style)
        ax_score.plot(curve["steps"], curve["score"], **style)
    ax_return.set_ylabel("evaluation return")
    ax_score.set_ylabel("task score [deg]")
    for ax in (ax_return, ax_score):
        ax.set_xlabel("environment steps")
        ax.grid(True, alpha=0.3)
    ax_score.legend()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    _save(fig, path)


def _ordered(names: Mapping[str, object]) -> list[str]:
    """Known strategies in ``STRATEGIES`` order, then any other names as given."""
    known = [name for name in STRATEGIES if name in names]
    return known + [name for name in names if name not in STRATEGIES]


def plot_ours_vs_paper(comparison: pd.DataFrame, path: str | os.PathLike[str], title: str) -> None:
    """Every compared cell, ours against the paper's, one marker per paper table, and y = x.

    ``comparison`` is :func:`cpd.results.paper.compare`'s frame. Cells on the line
    reproduce the paper's number; below it, ours is lower.
    """
    fig = Figure(figsize=(6.5, 6.0), dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    markers = {"experts": "*", "loss": "s", "baselines": "o", "cpd": "^"}
    for table, cells in comparison.groupby("table", sort=False):
        ax.scatter(
            cells["paper"],
            cells["ours"],
            marker=markers.get(str(table), "x"),
            alpha=0.7,
            label=f"{table} ({len(cells)} cells)",
        )
    values = np.concatenate([comparison["paper"], comparison["ours"]])
    low, high = float(np.nanmin(values)), float(np.nanmax(values))
    margin = 0.05 * (high - low or 1.0)
    ax.plot(
        [low - margin, high + margin], [low - margin, high + margin], "k--", lw=1, label="y = x"
    )
    ax.set_xlabel("paper [deg]")
    ax.set_ylabel("ours [deg]")
    ax.set_title(title)
    ax.legend(loc="upper left")
    fig.tight_layout()
    _save(fig, path)


def _save(fig: Figure, path: str | os.PathLike[str]) -> None:
    with atomic_path(path) as tmp_path:
        fig.savefig(tmp_path, format="png", dpi=DPI)
