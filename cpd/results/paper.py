"""The paper as data, and every cell we produce placed beside the paper's.

``cpd/results/data/paper_results.csv`` holds the paper's Tables I-III, one cell
per row keyed by (table, key, memory_size, experience, object), in the stream's
names. The paper gives no expert score in its text; an expert's paper level is
the student distilled from it alone (Table II, Naive, the diagonal), since a
student is seldom better than its teacher. :func:`our_cells` reads the same cells from
the workflow's long tables (mean over runs and its 95% t-interval over runs), and
:func:`compare` joins the two with the ratio ours / paper.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from cpd.config import PAPER_DEMO_EPISODES
from cpd.distill.strategies import episodes_kept

PAPER_DATA = Path(__file__).resolve().parent / "data" / "paper_results.csv"
KEYS = ["table", "key", "memory_size", "experience", "object"]
COMPARISON_COLUMNS = [*KEYS, "paper", "ours", "ci_low", "ci_high", "n_runs", "ratio"]


def memory_note(memory_sizes: Sequence[int], demo_episodes: int) -> str:
    """What each M keeps here beside the paper: the same share of a demonstration."""
    parts = []
    for m in memory_sizes:
        n = episodes_kept(m, demo_episodes)
        parts.append(f"M = {m}: {n} episode{'' if n == 1 else 's'}, {n / demo_episodes:.0%}")
    kept = "; ".join(parts)
    if demo_episodes == PAPER_DEMO_EPISODES:
        return f"Memory sizes are the paper's, in episodes of one demonstration ({kept})."
    return (
        f"M counts episodes of the paper's {PAPER_DEMO_EPISODES}-episode demonstration; a"
        f" demonstration has {demo_episodes} episodes here, so each memory keeps the paper's"
        f" share of it ({kept})."
    )


#: The experts' rows of the comparison: each is set beside :func:`paper_expert_level`.
EXPERT_KEYS = ("Expert", "Expert, reference physics", "Expert in hand, reference physics")


def load_paper(path: str | os.PathLike[str] = PAPER_DATA) -> pd.DataFrame:
    """The paper's cells, and the experts' rows at :func:`paper_expert_level`.

    ``memory_size`` is text ("" where a table has none).
    """
    paper = pd.read_csv(path, comment="#", dtype=str, keep_default_na=False)
    paper["value"] = paper["value"].astype(float)
    paper = paper.rename(columns={"value": "paper"})
    level = paper_expert_level(paper)
    experts = pd.DataFrame(
        [
            {
                "table": "experts",
                "key": key,
                "memory_size": "",
                "experience": "",
                "object": name,
                "paper": value,
            }
            for key in EXPERT_KEYS
            for name, value in level.items()
        ]
    )
    return pd.concat([paper, experts], ignore_index=True)


def paper_expert_level(paper: pd.DataFrame) -> dict[str, float]:
    """Table II's Naive diagonal by object: the paper's student distilled from that expert alone.

    The level the paper's experts reached at least; ours are compared with it.
    """
    naive = paper[(paper["table"] == "baselines") & (paper["key"] == "Naive")]
    diagonal = naive[naive["experience"] == naive["object"]]
    return dict(zip(diagonal["object"], diagonal["paper"], strict=True))


def _long(path: str | os.PathLike[str], table: str, **columns: str) -> pd.DataFrame:
    """A long table's cells renamed onto the comparison keys (``columns``: ours -> key)."""
    long = pd.read_csv(path, dtype={c: str for c in columns})
    cells = long.rename(columns=columns).assign(table=table)
    for key in KEYS:
        if key not in cells:
            cells[key] = ""
    return cells.rename(columns={"mean": "ours"})[[*KEYS, "ours", "ci_low", "ci_high", "n_runs"]]


def our_cells(
    cpd_long: Mapping[int, str | os.PathLike[str]],
    loss_long: str | os.PathLike[str],
    baselines_long: str | os.PathLike[str],
    expert_scores: Mapping[str, Mapping[str, float]],
) -> pd.DataFrame:
    """Every cell the workflow produced, keyed like :func:`load_paper`.

    ``expert_scores`` maps a key of :data:`EXPERT_KEYS` to the scores by object.
    """
    parts = [
        _long(loss_long, "loss", loss="key"),
        _long(baselines_long, "baselines", strategy="key"),
    ]
    for memory_size, path in cpd_long.items():
        cells = _long(path, "cpd", strategy="key")
        cells["memory_size"] = str(memory_size)
        parts.append(cells)
    for key, scores in expert_scores.items():
        parts.append(
            pd.DataFrame(
                {
                    "table": "experts",
                    "key": key,
                    "memory_size": "",
                    "experience": "",
                    "object": list(scores),
                    "ours": list(scores.values()),
                    "ci_low": np.nan,
                    "ci_high": np.nan,
                    "n_runs": 1,
                }
            )
        )
    return pd.concat(parts, ignore_index=True)


def compare(paper: pd.DataFrame, ours: pd.DataFrame) -> pd.DataFrame:
    """Cells present in both, in the paper's order, with ``ratio`` = ours / paper."""
    joined = paper.merge(ours, on=KEYS, how="inner")
    joined["ratio"] = np.where(joined["paper"] != 0, joined["ours"] / joined["paper"], np.nan)
    return joined[COMPARISON_COLUMNS].reset_index(drop=True)


#: How each paper table is laid out: (title, row keys, column key), as in the paper.
LAYOUTS = {
    "experts": ("Experts (degrees; paper: Table II's Naive diagonal)", ["key"], "object"),
    "loss": ("Table I: losses (Joint training)", ["key"], "object"),
    "baselines": ("Table II: Naive and Cumulative", ["key", "experience"], "object"),
    "cpd": ("Table III: replay strategies", ["experience"], "key"),
}


def _cell_text(cell: pd.Series) -> str:
    interval = (
        f" [{round(cell.ci_low)}, {round(cell.ci_high)}]"
        if np.isfinite(cell.ci_low) and cell.ci_low != cell.ci_high
        else ""
    )
    return f"{round(cell.ours)}{interval} / {round(cell.paper)}"


def _grid(cells: pd.DataFrame, rows: list[str], column: str) -> list[str]:
    """A Markdown table in the paper's shape, each cell "ours [95% CI] / paper"."""
    columns = list(dict.fromkeys(cells[column]))
    row_keys = list(dict.fromkeys(map(tuple, cells[rows].to_numpy())))
    text = {(tuple(c[r] for r in rows), c[column]): _cell_text(c) for _, c in cells.iterrows()}
    lines = [
        "| " + " | ".join([*rows, *columns]) + " |",
        "|" + "---|" * len(rows) + "---:|" * len(columns),
    ]
    for key in row_keys:
        values = [text.get((key, name), "") for name in columns]
        lines.append("| " + " | ".join([*map(str, key), *values]) + " |")
    ratio = cells["ratio"].replace([np.inf, -np.inf], np.nan).dropna()
    if not ratio.empty:
        median = f"{ratio.median():.2f}".replace("-0.00", "0.00")
        lines += ["", f"Median ours / paper over these cells: {median}."]
    return lines


def comparison_markdown(comparison: pd.DataFrame, title_note: str = "", cpd_note: str = "") -> str:
    """The paper's tables in their own shapes, every cell "ours [95% CI] / paper" (degrees).

    ``title_note`` follows the title (e.g. the scale); ``cpd_note`` heads Table III
    (e.g. what each memory size keeps of a demonstration).
    The ratio of every cell is in the comparison's CSV.
    """
    sections = []
    for table, (title, rows, column) in LAYOUTS.items():
        cells = comparison[comparison["table"] == table]
        if cells.empty:
            continue
        if table != "cpd":
            sections.append("\n".join([f"## {title}", "", *_grid(cells, rows, column)]))
            continue
        for memory, part in cells.groupby("memory_size", sort=False):
            lines = [f"## {title}, M = {memory}", ""]
            if cpd_note:
                lines += [cpd_note, ""]
            sections.append("\n".join([*lines, *_grid(part, rows, column)]))
    title = f"# Our results beside the paper's{title_note}"
    header = "Each cell: ours [95% t-interval over runs] / the paper's, in degrees."
    return title + "\n\n" + header + "\n\n" + "\n\n".join(sections) + "\n"
