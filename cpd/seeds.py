"""Every seed of the workflow, derived so that strategies share what they should.

A run is seeded by its index ``run`` alone, never by strategy, M or loss, so that
strategies are compared from the same initial student and on the same evaluation
episodes (common random numbers). Every seed is a 32-bit word drawn from
``numpy.random.SeedSequence(entropy, spawn_key=key)`` (``derive_seed``):

- student weights: ``derive_seed(run, 0)``;
- strategy RNG (which transitions enter the memory): ``derive_seed(run, 1)``;
- trainer (minibatch order) on experience ``i``: ``derive_seed(run, 2, i)``;
- evaluation, after every experience of every run and of the experts (the tables'
  reference row): ``derive_seed(eval.seed, 4)``, passed to ``cpd.sim.evaluate`` which resets
  episode ``k`` with its ``k``-th episode seed (``cpd.sim.evaluate.episode_seeds``). Common
  random numbers: every row S[i, .] and the expert scores are measured on the same
  episodes, so with start-pose noise a difference between rows (forgetting, backward
  transfer) is the student's, not the episodes'.
- gait search of expert seed ``s`` (``cpd.experts.gait``): CMA-ES ``s + 1``, the
  generations' starts a NumPy generator seeded ``s``, the checks' starts
  ``derive_seed(s, 5)``, so a gait is never chosen on the experts' evaluation episodes.
- selection among an object's expert checkpoints and seeds (``cpd.experts.select``):
  ``derive_seed(eval.seed, 6)``, one set of starts for every candidate, apart from the
  experts' evaluation episodes and the demonstrations' starts (``demos.seed + k``).
"""

from __future__ import annotations

import numpy as np

# Stream 3 (per-row evaluation seeds) is retired: every row uses the expert stream.
STUDENT_STREAM, STRATEGY_STREAM, TRAINER_STREAM, EXPERT_STREAM, GAIT_CHECK_STREAM = 0, 1, 2, 4, 5
SELECTION_STREAM = 6


def derive_seed(entropy: int, *key: int) -> int:
    """A 32-bit seed, independent of those of every other ``key`` for the same entropy."""
    return int(np.random.SeedSequence(entropy, spawn_key=key).generate_state(1)[0])


def expert_evaluation_seed(eval_seed: int) -> int:
    """The evaluation seed of every expert (reference row of the tables)."""
    return derive_seed(eval_seed, EXPERT_STREAM)


def selection_seed(eval_seed: int) -> int:
    """The seed of the selection episodes, shared by every candidate of every object."""
    return derive_seed(eval_seed, SELECTION_STREAM)
