"""Beyond the paper: experts and final students scored on objects never in the stream.

Unseen objects (``cpd.sim.objects.UNSEEN``) are observed with an all-zero
one-hot, so a policy cannot tell which object it holds and must act on the
object's state alone. Every policy is evaluated as the tables' rows are
(deterministic actions, the experts' evaluation episodes).
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from cpd.config import PhysicsConfig
from cpd.sim.evaluate import evaluate_policy
from cpd.store.inputs import load_model

COLUMNS = ["policy", "object", "mean", "std", "in_hand_mean", "n_models"]
logger = logging.getLogger(__name__)


def score_unseen(
    policies: Mapping[str, Sequence[str | os.PathLike[str]]],
    objects: Sequence[str],
    physics: PhysicsConfig,
    episodes: int,
    seed: int,
) -> pd.DataFrame:
    """Mean and std over a policy's models (e.g. runs) of its mean score (degrees) per object.

    ``in_hand_mean``: the same mean of the in-hand score, min(score, upright score) per
    episode (``EpisodeStats.in_hand_scores``), which a tumble cannot earn.

    ``policies`` maps a label (``expert-cube``, ``ReplayBR-M100``) to its model
    files; each is scored on every unseen object on ``episodes`` episodes.
    """
    records = []
    start = time.monotonic()
    for done, (label, paths) in enumerate(policies.items(), start=1):
        models = [load_model(path, producer="distill or select_expert") for path in paths]
        for name in objects:
            stats = [evaluate_policy(model, name, physics, episodes, seed) for model in models]
            means = [s.mean_score for s in stats]
            std = float(np.std(means, ddof=1)) if len(means) > 1 else float("nan")
            records.append(
                {
                    "policy": label,
                    "object": name,
                    "mean": float(np.mean(means)),
                    "std": std,
                    "in_hand_mean": float(np.mean([s.in_hand_scores.mean() for s in stats])),
                    "n_models": len(means),
                }
            )
        elapsed = time.monotonic() - start
        logger.info(
            "policy %d/%d %s done; elapsed %.0f s, ETA %.0f s",
            done,
            len(policies),
            label,
            elapsed,
            elapsed / done * (len(policies) - done),
        )
    return pd.DataFrame.from_records(records, columns=COLUMNS)
