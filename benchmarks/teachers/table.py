"""The teachers' table: one markdown row per object, recipe and seed of expert_recipes CSVs.

Each budget's cell is the score at the reference physics (the settling reset,
5 evaluation episodes; degrees) and, in brackets, the core-minutes of training
to that budget (``train_cpu_s`` / 60: process CPU time, one torch thread,
evaluations excluded).

    python benchmarks/teachers/table.py benchmarks/teachers/clock.csv benchmarks/teachers/tqc.csv
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd


def table(rows: pd.DataFrame) -> str:
    budgets = sorted(rows["steps"].unique())
    header = ["object", "recipe", "seed", *(f"{b / 1000:g}k" for b in budgets)]
    lines = ["| " + " | ".join(header) + " |", "|---|---|---:|" + "---:|" * len(budgets)]
    for (name, recipe, seed), group in rows.groupby(["object", "recipe", "seed"], sort=False):
        cells = [name, recipe, str(seed)]
        for budget in budgets:
            at = group[group["steps"] == budget]
            if at.empty:
                cells.append("-")
                continue
            row = at.iloc[-1]
            cells.append(f"{row['score_reference_physics']:.1f} ({row['train_cpu_s'] / 60:.1f})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", nargs="+", type=Path)
    args = parser.parse_args()
    print(table(pd.concat([pd.read_csv(path) for path in args.csv], ignore_index=True)))


if __name__ == "__main__":
    main()
