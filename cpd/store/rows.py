"""CSV rows written atomically, with floats as exact text (equal values, equal bytes)."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

from cpd.store.provenance import atomic_path


def format_score(value: float) -> str:
    """The shortest text that reads back as the same float (-0.0 written as 0.0)."""
    return repr(float(value) + 0.0)


def write_rows(path: Path, columns: Sequence[str], rows: Sequence[dict[str, object]]) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
