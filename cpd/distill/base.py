"""What a continual-distillation strategy is: the data it hands the trainer, and its interface.

Apart from the strategies themselves (``cpd.distill.strategies`` registers them) so that a
strategy in another module (``cpd.distill.lwf``) subclasses :class:`Strategy` without an
import cycle. No torch here: the workflow's rule files import the registry at parse time.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from cpd.demos.record import Demonstrations

Priority = Literal["return", "score"]


@dataclass(frozen=True)
class Transitions:
    """(observation, expert action) pairs to distil from; row i of every array is one state.

    Shapes: ``obs`` (n, obs_dim), the others (n, act_dim); float32.
    """

    obs: np.ndarray
    actions: np.ndarray
    action_mean: np.ndarray
    action_log_std: np.ndarray

    @property
    def n_transitions(self) -> int:
        return int(self.obs.shape[0])

    @classmethod
    def from_demonstrations(cls, experience: Demonstrations) -> Transitions:
        """All transitions of an experience (no copy)."""
        return cls(
            experience.obs, experience.actions, experience.action_mean, experience.action_log_std
        )

    def take(self, rows: np.ndarray) -> Transitions:
        """A copy of the transitions at ``rows`` (integer indices), in that order."""
        return Transitions(
            self.obs[rows], self.actions[rows], self.action_mean[rows], self.action_log_std[rows]
        )

    @classmethod
    def concatenate(cls, parts: Sequence[Transitions]) -> Transitions:
        """The parts one after the other; at least one part."""
        if not parts:
            raise ValueError("cannot concatenate zero sets of transitions")
        return cls(
            np.concatenate([p.obs for p in parts]),
            np.concatenate([p.actions for p in parts]),
            np.concatenate([p.action_mean for p in parts]),
            np.concatenate([p.action_log_std for p in parts]),
        )


@dataclass(frozen=True)
class TrainingData:
    """What to distil from for one experience.

    Every epoch covers ``current`` once. When ``memory`` is set, every minibatch is half
    ``current`` and half ``memory`` (replay); when it is None, minibatches are ``current``
    only. ``penalty``, when set, maps the student's policy to a scalar tensor that the
    trainer adds to every minibatch's loss (a regulariser on parameters, as EWC's).
    """

    current: Transitions
    memory: Transitions | None = None
    penalty: Callable[[Any], Any] | None = None


@dataclass(frozen=True)
class MemoryGroup:
    """The transitions a strategy keeps from one experience, best-ranked first."""

    object_name: str
    rows: np.ndarray  # (n,) int64, row of each kept transition in the experience's arrays
    transitions: Transitions

    def head(self, n_transitions: int) -> MemoryGroup:
        """The group shrunk to its ``n_transitions`` best-ranked transitions.

        A copy, not a view, so the memory's footprint really shrinks to its quota.
        """
        kept = np.arange(min(n_transitions, self.rows.shape[0]))
        return MemoryGroup(self.object_name, self.rows[kept], self.transitions.take(kept))


class Strategy(ABC):
    """A memory strategy: ``training_data(experience)`` then ``update(experience)``, per
    experience. Subclasses say what to train on (``_prepare``) and what to keep
    (``_commit``)."""

    name: ClassVar[str]
    # Traits, declared once here; the workflow's rules, the schema test, the tables and
    # the findings derive everything else from them (cpd.distill.settings).
    keeps_memory: ClassVar[bool] = False
    """Keeps a replay memory of M episodes, so its runs depend on M (and need one)."""
    ranks_episodes: ClassVar[bool] = False
    """Ranks episodes by ``distill.priority``, so its runs depend on that key."""
    baseline: ClassVar[bool] = False
    """A bound of the paper's Table II (computed once for every M)."""
    in_paper: ClassVar[bool] = True
    """Named by the paper: its findings and its comparison take only these."""
    shares_first_experience: ClassVar[bool] = False
    """Trains on the first experience alone (no memory, no penalty), as Naive does, and
    keeps nothing that depends on more than the student and its own seed: its runs start
    from the one first experience computed per (loss, run) (rule distill_first), bit for
    bit what it would have trained itself; ``run_stream`` checks the data it would have
    trained on."""
    stores: ClassVar[str] = "nothing"
    """What it keeps for later experiences: "episodes" (demonstrations), "parameters" (of
    earlier students) or "nothing"; the privacy question of the paper's introduction."""

    def __init__(self) -> None:
        self.n_experiences = 0  # experiences trained on and committed
        self._pending: Demonstrations | None = None

    @classmethod
    def build(
        cls,
        memory_episodes: int | None,
        episode_length: int,
        seed: int,
        priority: Priority,
    ) -> Strategy:
        """The strategy from every setting a run has; each class takes what it uses."""
        return cls()

    @property
    def memory(self) -> tuple[MemoryGroup, ...]:
        """What is kept for later experiences, one group per experience."""
        return ()

    def training_data(self, experience: Demonstrations) -> TrainingData:
        """What to distil from now that ``experience`` arrives."""
        if self._pending is not None:
            raise RuntimeError(
                f"{self.name}: training_data called again before update for experience "
                f"{self._pending.object_name!r}"
            )
        if experience.n_transitions == 0:
            raise ValueError(f"experience {experience.object_name!r} has no transitions")
        data = self._prepare(experience)
        self._pending = experience
        return data

    def update(self, experience: Demonstrations) -> None:
        """Commit the memory after training on ``experience``."""
        if experience is not self._pending:
            raise RuntimeError(
                f"{self.name}: update({experience.object_name!r}) must follow "
                "training_data with the same experience"
            )
        self._commit(experience)
        self._pending = None
        self.n_experiences += 1

    def observe(self, student: Any, loss: str | Callable[..., Any]) -> None:
        """The student just trained on the pending experience under ``loss`` (a name of
        ``cpd.distill.losses.LOSSES`` or a loss function), before ``update``: a strategy
        that keeps parameters instead of data (:class:`cpd.distill.lwf.LwF`,
        :class:`cpd.distill.ewc.OnlineEWC`) reads it here; the others keep nothing of it."""
        return None

    @abstractmethod
    def _prepare(self, experience: Demonstrations) -> TrainingData: ...

    @abstractmethod
    def _commit(self, experience: Demonstrations) -> None: ...
