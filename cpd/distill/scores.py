"""Score matrices S[i, j] of continual runs (degrees): the CSV format, read and checked.

Rows are experiences, columns the stream's objects in order; a Joint run has
one row, ``joint``. Scores are written exactly (shortest round-trip text), so
equal matrices give byte-identical files.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cpd.store.rows import format_score, write_rows

JOINT = "Joint"
JOINT_EXPERIENCE = "joint"
"""Name of Joint's single experience (all demonstrations concatenated)."""

SCORE_INDEX_COLUMNS = ("experience", "trained_on")
"""Leading columns of ``scores.csv``; one column per evaluated object follows (degrees)."""


EPISODE_COLUMNS = ("experience", "trained_on", "object", "episode", "score")
"""Columns of ``episodes.csv``: every evaluation episode behind ``scores.csv`` (degrees).

Episode ``k`` starts from the same reset seed in every row, run and strategy
(common random numbers), so per-episode differences between settings pair up.
"""


@dataclass(frozen=True)
class ScoreMatrix:
    """``scores[i, j]``: degrees of the student after experience ``i`` on ``objects[j]``."""

    experiences: tuple[str, ...]  # what each row trained on
    objects: tuple[str, ...]  # evaluated objects, stream order
    scores: np.ndarray  # (len(experiences), len(objects)) float64


def write_scores(path: str | os.PathLike[str], matrix: ScoreMatrix) -> None:
    """Write the score matrix as CSV (``SCORE_INDEX_COLUMNS`` then objects), atomically.

    Scores are written exactly (shortest round-trip text), so equal matrices give
    byte-identical files.
    """
    rows = [
        {
            "experience": i,
            "trained_on": name,
            **{
                obj: format_score(s)
                for obj, s in zip(matrix.objects, matrix.scores[i], strict=True)
            },
        }
        for i, name in enumerate(matrix.experiences)
    ]
    write_rows(Path(path), [*SCORE_INDEX_COLUMNS, *matrix.objects], rows)


def read_scores(path: str | os.PathLike[str]) -> ScoreMatrix:
    """Read a ``scores.csv`` written by ``write_scores``."""
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        columns = reader.fieldnames or []
        if tuple(columns[:2]) != SCORE_INDEX_COLUMNS or len(columns) < 3:
            raise ValueError(
                f"{path}: columns {columns}, expected {list(SCORE_INDEX_COLUMNS)} then objects"
            )
        rows = list(reader)
    objects = tuple(columns[2:])
    scores = np.array([[float(row[obj]) for obj in objects] for row in rows], dtype=np.float64)
    return ScoreMatrix(
        tuple(row["trained_on"] for row in rows), objects, scores.reshape(len(rows), len(objects))
    )


def read_stream_scores(
    path: str | os.PathLike[str], stream: Sequence[str], joint: bool = False
) -> np.ndarray:
    """The score matrix at ``path``, checked against the stream it must belong to.

    A continual run has one row per object of ``stream``, a Joint run (``joint``) one row;
    columns are ``stream`` in order. Raises naming the file otherwise (e.g. results of an
    older config).
    """
    matrix = read_scores(path)
    expected_rows = (JOINT_EXPERIENCE,) if joint else tuple(stream)
    if matrix.objects != tuple(stream) or matrix.experiences != expected_rows:
        raise ValueError(
            f"{path}: rows {list(matrix.experiences)} x columns {list(matrix.objects)}, "
            f"expected {list(expected_rows)} x {list(stream)}; rerun it with this config"
        )
    return matrix.scores


def write_episode_scores(
    path: str | os.PathLike[str], matrix: ScoreMatrix, episodes: np.ndarray
) -> None:
    """Write ``episodes[i, j, k]`` (experience, object, episode; degrees) as ``episodes.csv``."""
    n_rows, n_objects = len(matrix.experiences), len(matrix.objects)
    if episodes.shape[:2] != (n_rows, n_objects):
        raise ValueError(
            f"episode scores of shape {episodes.shape} for a {n_rows} x {n_objects} matrix"
        )
    rows = [
        {
            "experience": i,
            "trained_on": name,
            "object": obj,
            "episode": k,
            "score": format_score(episodes[i, j, k]),
        }
        for i, name in enumerate(matrix.experiences)
        for j, obj in enumerate(matrix.objects)
        for k in range(episodes.shape[2])
    ]
    write_rows(Path(path), EPISODE_COLUMNS, rows)


def read_episode_scores(path: str | os.PathLike[str], stream: Sequence[str]) -> np.ndarray:
    """``episodes[i, j, k]`` (degrees) from an ``episodes.csv``, columns in ``stream`` order."""
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        if tuple(reader.fieldnames or ()) != EPISODE_COLUMNS:
            raise ValueError(
                f"{path}: columns {reader.fieldnames}, expected {list(EPISODE_COLUMNS)}"
            )
        rows = list(reader)
    n_rows = 1 + max(int(r["experience"]) for r in rows)
    n_episodes = 1 + max(int(r["episode"]) for r in rows)
    column = {name: j for j, name in enumerate(stream)}
    episodes = np.full((n_rows, len(stream), n_episodes), np.nan)
    for r in rows:
        episodes[int(r["experience"]), column[r["object"]], int(r["episode"])] = float(r["score"])
    if np.isnan(episodes).any():
        raise ValueError(f"{path}: not every (experience, object, episode) has a score")
    return episodes


def read_score_runs(
    paths: Mapping[str, Sequence[str | os.PathLike[str]]],
    stream: Sequence[str],
    joint: bool = False,
) -> dict[str, list[np.ndarray]]:
    """Every run's score matrix per key (strategy or loss), as the table builders take them."""
    return {
        key: [read_stream_scores(p, stream, joint) for p in runs] for key, runs in paths.items()
    }
