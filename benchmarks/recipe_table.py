"""The ablation table of ``expert_recipes.py``: one markdown row per object and recipe.

Each budget's cell is "training physics / reference physics", the mean over
the seeds measured (their number in the ``seeds`` column; with two or more,
the range of the reference-physics scores follows in brackets). The wall
column is the mean training time to the largest budget the row reached,
evaluations excluded. The "trained at" column is the CSV's ``train_physics``;
a file may be named ``PATH:LABEL`` to name it instead (older CSVs lack the
column: their physics was the ``--config`` of the run).

    python benchmarks/recipe_table.py "screen.csv:fast preset" "ref.csv:reference"
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd


def cell(scores: pd.DataFrame) -> str:
    train = scores["score_train_physics"].mean()
    reference = scores["score_reference_physics"].dropna()
    if reference.empty:  # older runs scored only the final policy at the reference physics
        return f"{train:.0f} / -"
    text = f"{train:.0f} / {reference.mean():.0f}"
    if len(reference) > 1:
        text += f" [{reference.min():.0f}, {reference.max():.0f}]"
    return text


def ablation_table(rows: pd.DataFrame) -> str:
    """Markdown: objects and recipes in the order first measured, budgets as columns."""
    budgets = sorted(rows["steps"].unique())
    header = [
        "object",
        "recipe",
        "trained at",
        "seeds",
        *(f"{b / 1000:g}k" for b in budgets),
        "wall (min)",
    ]
    lines = ["| " + " | ".join(header) + " |", "|---|---|---|---:|" + "---:|" * (len(budgets) + 1)]
    for (name, recipe, physics), group in rows.groupby(["object", "recipe", "physics"], sort=False):
        cells = [name, recipe, physics, str(group["seed"].nunique())]
        for budget in budgets:
            at = group[group["steps"] == budget]
            cells.append(cell(at) if len(at) else "-")
        last = group[group["steps"] == group["steps"].max()]
        cells.append(f"{last['train_wall_s'].mean() / 60:.0f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", nargs="+", help="PATH or PATH:LABEL")
    args = parser.parse_args()
    frames = []
    for spec in args.csv:
        path, _, label = spec.partition(":")
        frame = pd.read_csv(Path(path))
        frames.append(frame.assign(physics=label or frame.get("train_physics", "-")))
    rows = pd.concat(frames, ignore_index=True)
    print(ablation_table(rows))


if __name__ == "__main__":
    main()
