"""Learning without Forgetting for policy distillation: no demonstration is kept.

Li and Hoiem (2016, "Learning without Forgetting", ECCV; TPAMI 2017) keep old knowledge
by distilling the previous network's own outputs on the new task's inputs: the loss is
the new task's loss plus a distillation loss towards the outputs the network gave those
same inputs before training on them. Here the new task's loss is distillation from the
current expert, and the old network's outputs are the previous student's Gaussian (mean,
log-std) on the current experience's observations. Both terms use the run's loss; every
minibatch is half expert targets, half the previous student's targets on a random
permutation of the same observations (the trainer's replay split), which weights the two
equally (Li and Hoiem's lambda_o = 1). What is kept between experiences is one set of
student parameters, never a demonstration: the privacy argument of the paper's
introduction.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import numpy as np

from cpd.demos.record import Demonstrations
from cpd.distill.base import Strategy, TrainingData, Transitions

CHUNK = 8192
"""Observations per forward pass when the previous student labels an experience."""


def student_targets(policy: Any, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A policy's Gaussian (mean, log-std; float32, (n, act_dim) each) on ``obs`` (n, obs_dim)."""
    import torch

    from cpd.distill.student import policy_gaussian

    means, log_stds = [], []
    with torch.no_grad():
        for first in range(0, obs.shape[0], CHUNK):
            batch = torch.as_tensor(obs[first : first + CHUNK], dtype=torch.float32)
            mean, log_std = policy_gaussian(policy, batch)
            means.append(mean.numpy())
            log_stds.append(log_std.numpy())
    return np.concatenate(means), np.concatenate(log_stds)


class LwF(Strategy):
    """Learning without Forgetting: the previous student's outputs on the new experience's
    observations are the old-knowledge targets, beside the expert's."""

    name = "LwF"
    in_paper = False
    shares_first_experience = True  # nothing to keep before the first experience
    stores = "parameters"

    def __init__(self) -> None:
        super().__init__()
        self._previous: Any = None  # a frozen copy of the last trained student's policy
        self._observed: Any = None  # the copy taken after training on the pending experience

    def _prepare(self, experience: Demonstrations) -> TrainingData:
        current = Transitions.from_demonstrations(experience)
        if self._previous is None:
            return TrainingData(current)
        mean, log_std = student_targets(self._previous, experience.obs)
        # The previous student's deterministic action is its mean: the target of MSE.
        return TrainingData(current, Transitions(experience.obs, mean, mean, log_std))

    def observe(self, student: Any, loss: str | Callable[..., Any]) -> None:
        previous = copy.deepcopy(student.policy)
        previous.set_training_mode(False)
        self._observed = previous

    def _commit(self, experience: Demonstrations) -> None:
        self._previous, self._observed = self._observed, None
