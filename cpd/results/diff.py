"""What differs between two results trees: settings, code, and every table cell.

DVC's ``params diff`` and ``metrics diff`` for this workflow. Everything is
read from the trees themselves: the settings and stage code hashes from the
provenance every artifact carries (the union over a tree's records, so a
setting shows as the set of values its jobs ran with), the cells from the
``tables/*.csv`` files. Where both trees hold the continual runs behind a
Table III cell with the same runs and evaluation episodes, the difference gets
the 95% t-interval of the paired run-level differences (the runs share seeds;
cpd.results.stats, as every table and finding), so a user who changed one
setting sees whether the runs can tell.
"""

from __future__ import annotations

import json
import os
from collections import defaultdict
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from cpd.distill.scores import read_episode_scores
from cpd.results import stats
from cpd.results.findings import avg_rows, score_matrices

#: A table file's cells are keyed by its non-numeric columns; these hold values.
VALUE_COLUMNS = {"mean", "std", "ci_low", "ci_high", "n_runs", "ratio", "paper", "ours"}


def _records(results: Path) -> Iterator[tuple[Path, dict[str, Any]]]:
    """Every provenance record under ``results`` (``*.json`` with a ``provenance`` key)."""
    for path in sorted(results.rglob("*.json")):
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(data, dict) and isinstance(data.get("provenance"), dict):
            yield path, data["provenance"]


def _flatten(value: Any, prefix: str = "") -> Iterator[tuple[str, str]]:
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _flatten(item, f"{prefix}.{key}" if prefix else str(key))
    else:
        yield prefix, json.dumps(value, sort_keys=True)


@dataclass
class TreeRecords:
    """A results tree's settings and code as its artifacts recorded them."""

    settings: dict[str, set[str]] = field(default_factory=lambda: defaultdict(set))
    code: dict[str, set[str]] = field(default_factory=lambda: defaultdict(set))
    versions: dict[str, set[str]] = field(default_factory=lambda: defaultdict(set))
    runs: list[tuple[dict[str, Any], Path]] = field(default_factory=list)


def read_tree(results: str | os.PathLike[str]) -> TreeRecords:
    """Collect ``results``' provenance; raises if it holds none (not a results tree)."""
    root = Path(results)
    if not root.is_dir():
        raise ValueError(f"{root}: not a directory")
    tree = TreeRecords()
    for path, record in _records(root):
        for key, value in _flatten(record.get("config") or {}):
            tree.settings[key].add(value)
        tree.code[str(record.get("stage"))].add(str(record.get("code_hash"))[:12])
        for name, version in (record.get("versions") or {}).items():
            tree.versions[name].add(str(version))
        if record.get("stage") == "distill" and (path.parent / "episodes.csv").exists():
            tree.runs.append((record.get("config") or {}, path.parent / "episodes.csv"))
    if not tree.code:
        raise ValueError(f"{root}: no provenance record found (is it a results directory?)")
    return tree


def _shown(values: set[str] | None) -> str:
    if not values:
        return "(absent)"
    return next(iter(values)) if len(values) == 1 else "{" + ", ".join(sorted(values)) + "}"


def _set_changes(
    a: Mapping[str, set[str]], b: Mapping[str, set[str]]
) -> list[tuple[str, str, str]]:
    return [
        (key, _shown(a.get(key)), _shown(b.get(key)))
        for key in sorted(set(a) | set(b))
        if a.get(key) != b.get(key)
    ]


@dataclass(frozen=True)
class CellChange:
    """One table cell that differs; ``interval`` the paired 95% interval of ``b - a``."""

    table: str
    cell: str
    column: str
    a: float | None
    b: float | None
    interval: tuple[float, float] | None = None

    @property
    def difference(self) -> float | None:
        return None if self.a is None or self.b is None else self.b - self.a


def _keyed(frame: pd.DataFrame) -> pd.DataFrame:
    keys = [
        c
        for c in frame.columns
        if c not in VALUE_COLUMNS and not pd.api.types.is_numeric_dtype(frame[c])
    ]
    if not keys:
        keys = [frame.columns[0]]
    return frame.set_index(keys)


def _number(value: Any) -> float | None:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return None if np.isnan(number) else number


def _table_changes(name: str, a: Path, b: Path) -> list[CellChange]:
    frames = [_keyed(pd.read_csv(path)) for path in (a, b)]
    changes = []
    index = frames[0].index.union(frames[1].index, sort=False)
    columns = [c for c in frames[0].columns.union(frames[1].columns, sort=False)]
    for key in index:
        for column in columns:
            values = [
                _number(f.at[key, column]) if key in f.index and column in f.columns else None
                for f in frames
            ]
            if values[0] != values[1]:
                cell = "/".join(map(str, key)) if isinstance(key, tuple) else str(key)
                changes.append(CellChange(name, cell, str(column), values[0], values[1]))
    return changes


def _run_samples(
    runs: list[tuple[dict[str, Any], Path]], strategy: str, memory: int, loss: str
) -> tuple[list[str], list[np.ndarray]]:
    """(experiences, episode scores of each run) behind a Table III row, in run order."""
    chosen = sorted(
        (int(config.get("run", 0)), path)
        for config, path in runs
        if config.get("strategy") == strategy
        and config.get("loss") == loss
        and (not strategy.startswith("Replay") or config.get("memory_size") == memory)
    )
    experiences, scores = [], []
    for _, path in chosen:
        meta = json.loads((path.parent / "meta.json").read_text())
        experiences = meta["experiences"]
        scores.append(read_episode_scores(path, meta["objects"]))
    return experiences, scores


def _paired_interval(
    trees: tuple[TreeRecords, TreeRecords], table: str, cell: str
) -> tuple[float, float] | None:
    """The paired interval of a ``cpd_M{m}_long`` mean, where both trees hold its runs."""
    if not (table.startswith("cpd_M") and table.endswith("_long.csv")):
        return None
    memory = int(table[len("cpd_M") : -len("_long.csv")])
    strategy, _, experience = cell.partition("/")
    losses = [tree.settings.get("loss", set()) for tree in trees]
    if len(losses[0]) != 1 or losses[0] != losses[1]:
        return None
    loss = json.loads(next(iter(losses[0])))
    (experiences, a), (_, b) = (_run_samples(tree.runs, strategy, memory, loss) for tree in trees)
    if not a or np.shape(a) != np.shape(b):
        return None  # not the same runs and episodes: no paired comparison
    matrices = [score_matrices({"runs": s})["runs"] for s in (a, b)]
    if experience == "Avg":
        values = [avg_rows(m) for m in matrices]
    elif experience in experiences:
        row = experiences.index(experience)
        values = [m[:, row, : row + 1].mean(axis=-1) for m in matrices]
    else:
        return None
    result = stats.interval(values[1] - values[0])
    return (result.low, result.high) if np.isfinite(result.low) else None


@dataclass(frozen=True)
class Diff:
    """Everything that differs between results trees ``a`` and ``b``."""

    settings: list[tuple[str, str, str]]
    code: list[tuple[str, str, str]]
    versions: list[tuple[str, str, str]]
    cells: list[CellChange]
    only_in: dict[str, list[str]]

    @property
    def empty(self) -> bool:
        return not (
            self.settings or self.code or self.versions or self.cells or any(self.only_in.values())
        )

    def report(self, a: str, b: str) -> str:
        if self.empty:
            return f"no difference between {a} and {b}"
        lines = [f"a = {a}", f"b = {b}"]
        for title, rows in (
            ("settings", self.settings),
            ("code (stage code hashes)", self.code),
            ("package versions", self.versions),
        ):
            if rows:
                lines += ["", f"{title}:", *(f"  {k}: {old} -> {new}" for k, old, new in rows)]
        for side, names in self.only_in.items():
            if names:
                lines += ["", f"tables only in {side}: {', '.join(names)}"]
        if self.cells:
            lines += ["", "table cells (b - a; [paired 95% interval] where both hold the runs):"]
            for c in self.cells:
                shown = [("-" if v is None else f"{v:.2f}") for v in (c.a, c.b)]
                delta = "" if c.difference is None else f"  {c.difference:+.2f}"
                interval = (
                    "" if c.interval is None else f" [{c.interval[0]:+.1f}, {c.interval[1]:+.1f}]"
                )
                lines.append(
                    f"  {c.table} {c.cell} {c.column}: {shown[0]} -> {shown[1]}{delta}{interval}"
                )
        return "\n".join(lines)


def diff_results(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> Diff:
    """Compare results trees ``a`` and ``b`` (each a config's ``results_dir``)."""
    roots = (Path(a), Path(b))
    trees = (read_tree(roots[0]), read_tree(roots[1]))
    tables = [
        {p.name: p for p in (root / "tables").glob("*.csv")} if (root / "tables").is_dir() else {}
        for root in roots
    ]
    cells = []
    for name in sorted(set(tables[0]) & set(tables[1])):
        for change in _table_changes(name, tables[0][name], tables[1][name]):
            if change.column == "mean" and change.difference is not None:
                interval = _paired_interval(trees, name, change.cell)
                change = replace(change, interval=interval)
            cells.append(change)
    return Diff(
        settings=_set_changes(trees[0].settings, trees[1].settings),
        code=_set_changes(trees[0].code, trees[1].code),
        versions=_set_changes(trees[0].versions, trees[1].versions),
        cells=cells,
        only_in={
            "a": sorted(set(tables[0]) - set(tables[1])),
            "b": sorted(set(tables[1]) - set(tables[0])),
        },
    )
