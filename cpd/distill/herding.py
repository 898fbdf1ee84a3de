"""Herding exemplar selection (iCaRL), a storage policy for replay: which episodes to keep.

Rebuffi et al. (2017, "iCaRL: Incremental Classifier and Representation Learning",
CVPR) keep, for each class, the exemplars chosen one at a time so that the mean of
those chosen so far is the nearest to the class mean in feature space (herding,
Welling 2009): ``p_k = argmin_x || mu - (x + sum_{j<k} p_j) / k ||``. The order is a
prefix order, so a memory that shrinks keeps the first ones, as iCaRL's does.

Here a class is an experience and an exemplar is an episode (the unit M counts). An
episode's feature is the mean of its observations, each observation dimension
standardised over the experience (so no dimension wins by its units) and the feature
then L2-normalised, as iCaRL normalises its features. The student network's own
features (iCaRL's choice) would change as it trains; the observations are the
representation that every student of the stream shares.
"""

from __future__ import annotations

import numpy as np

from cpd.demos.record import Demonstrations


def episode_features(experience: Demonstrations) -> np.ndarray:
    """Each episode's mean standardised observation, L2-normalised: (n_episodes, obs_dim)."""
    obs = np.asarray(experience.obs, dtype=np.float64)
    spread = obs.std(axis=0)
    standard = (obs - obs.mean(axis=0)) / np.where(spread > 0, spread, 1.0)
    sums = np.zeros((experience.n_episodes, obs.shape[1]))
    np.add.at(sums, experience.episode, standard)
    means = sums / np.maximum(experience.episode_length, 1)[:, None]
    norms = np.linalg.norm(means, axis=1, keepdims=True)
    return means / np.where(norms > 0, norms, 1.0)


def herding_order(features: np.ndarray) -> np.ndarray:
    """Row indices of ``features`` in herding order (ties to the lower index)."""
    n = features.shape[0]
    target = features.mean(axis=0)
    chosen = np.zeros(n, dtype=bool)
    total = np.zeros(features.shape[1])
    order = np.empty(n, dtype=np.int64)
    for k in range(1, n + 1):
        distance = np.linalg.norm(target - (total + features) / k, axis=1)
        distance[chosen] = np.inf
        pick = int(np.argmin(distance))
        order[k - 1] = pick
        chosen[pick] = True
        total += features[pick]
    return order


def herding_rows(experience: Demonstrations) -> np.ndarray:
    """The experience's rows, episodes in herding order, rows in time order within each."""
    order = herding_order(episode_features(experience))
    rank = np.empty(experience.n_episodes, dtype=np.int64)
    rank[order] = np.arange(experience.n_episodes)
    rows = np.arange(experience.n_transitions)
    return np.lexsort((rows, rank[experience.episode]))
