"""Memory strategies for continual distillation: what to train on as experiences arrive.

One experience is one expert's ``Demonstrations``. A caller runs a stream as::

    strategy = make_strategy("ReplayBR", memory_episodes=100, seed=0)
    for experience in stream:
        data = strategy.training_data(experience)  # what to distil from now
        distill(student, data, ...)
        strategy.update(experience)  # commit the memory kept for later experiences

``training_data`` and ``update`` alternate, once each per experience, with the same
experience; anything else raises. All randomness comes from the numpy Generator seeded at
construction, so a strategy is deterministic given its seed and the stream.

The replay strategies share a storage policy (Avalanche's "experience balanced" buffer):
the memory holds at most M*T transitions (M episodes of T transitions); after k
experiences each experience's group holds floor(M*T/k) of them, or all of it if smaller.
They differ in how a group's transitions are ranked when it enters the memory; a group is
kept in rank order, so shrinking it keeps its best-ranked head, which is a subset of the
previous group:

- ReplayBR: a uniformly random order (a shrunk group is a uniform subset of the old one).
- ReplayRP: descending episode priority (return), ties by episode index then row.
- ReplayRPR: Efraimidis-Spirakis weighted sampling without replacement, see
  ``weighted_reservoir_order``.
- ReplayEX: ranks as ReplayBR but trains on the buffer only (Ex-Model replay).
- ReplayHerding (beyond the paper): episodes chosen by herding, iCaRL's exemplar rule.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence

import numpy as np

from cpd.config import PAPER_DEMO_EPISODES
from cpd.demos.record import Demonstrations
from cpd.distill.base import MemoryGroup, Priority, Strategy, TrainingData, Transitions
from cpd.distill.ewc import OnlineEWC
from cpd.distill.herding import herding_rows
from cpd.distill.lwf import LwF

__all__ = ["MemoryGroup", "Priority", "Strategy", "TrainingData", "Transitions"]

RESERVOIR_WEIGHT_FLOOR = 1e-3
"""Weight of an experience's worst episode in ReplayRPR, relative to a spread of 1."""


def concatenate_experiences(
    experiences: Sequence[Demonstrations], object_name: str = "joint"
) -> Demonstrations:
    """All experiences as one, episode indices renumbered; the single experience of Joint."""
    if not experiences:
        raise ValueError("cannot concatenate zero experiences")
    episode_offsets = np.cumsum([0] + [e.n_episodes for e in experiences[:-1]])
    return Demonstrations(
        object_name=object_name,
        obs=np.concatenate([e.obs for e in experiences]),
        actions=np.concatenate([e.actions for e in experiences]),
        action_mean=np.concatenate([e.action_mean for e in experiences]),
        action_log_std=np.concatenate([e.action_log_std for e in experiences]),
        rewards=np.concatenate([e.rewards for e in experiences]),
        episode=np.concatenate(
            [e.episode + offset for e, offset in zip(experiences, episode_offsets, strict=True)]
        ),
        episode_return=np.concatenate([e.episode_return for e in experiences]),
        episode_score=np.concatenate([e.episode_score for e in experiences]),
    )


def transition_priority(experience: Demonstrations, priority: Priority) -> np.ndarray:
    """Each transition's priority, (n_transitions,): its episode's return or task score."""
    if priority == "return":
        per_episode = experience.episode_return
    elif priority == "score":
        per_episode = experience.episode_score
    else:
        raise ValueError(f"unknown priority {priority!r}; valid priorities: return, score")
    per_episode = np.asarray(per_episode, dtype=np.float64)
    if not np.all(np.isfinite(per_episode)):
        raise ValueError(f"experience {experience.object_name!r} has non-finite {priority}s")
    return per_episode[experience.episode]


def priority_order(experience: Demonstrations, priority: Priority) -> np.ndarray:
    """Rows by descending episode priority; ties by episode index, then by row."""
    rows = np.arange(experience.n_transitions)
    return np.lexsort((rows, experience.episode, -transition_priority(experience, priority)))


def reservoir_weights(priority: np.ndarray) -> np.ndarray:
    """Positive weights from priorities of any sign: w = (p - min p) / (max p - min p) + floor.

    The shift makes every weight positive and the scaling makes the result independent of
    the priority's units; the worst episode keeps a small weight (``RESERVOIR_WEIGHT_FLOOR``)
    so it can still be drawn. Equal priorities give equal weights.
    """
    spread = float(priority.max() - priority.min())
    if spread == 0.0:
        return np.ones_like(priority)
    return (priority - priority.min()) / spread + RESERVOIR_WEIGHT_FLOOR


def weighted_reservoir_order(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Rows in the order of a weighted sample without replacement (Efraimidis-Spirakis).

    Each row gets the key u^(1/w), u ~ U(0, 1]; the n largest keys are a weighted sample of
    size n without replacement, for every n, so the order's head is one. Keys are compared
    as log(u)/w, which orders the same and does not underflow for small w.
    """
    u = 1.0 - rng.random(weights.shape[0])
    log_keys = np.log(u) / weights
    return np.lexsort((np.arange(weights.shape[0]), -log_keys))


class Naive(Strategy):
    """Fine-tune on each new experience only: the lower bound (catastrophic forgetting)."""

    name = "Naive"
    baseline = True
    shares_first_experience = True

    def _prepare(self, experience: Demonstrations) -> TrainingData:
        return TrainingData(Transitions.from_demonstrations(experience))

    def _commit(self, experience: Demonstrations) -> None:
        """Naive keeps nothing."""


class Cumulative(Strategy):
    """Train on every experience seen so far, the current one included: the upper bound."""

    name = "Cumulative"
    baseline = True
    shares_first_experience = True
    stores = "episodes"

    def __init__(self) -> None:
        super().__init__()
        self._groups: list[MemoryGroup] = []

    @property
    def memory(self) -> tuple[MemoryGroup, ...]:
        return tuple(self._groups)

    def _prepare(self, experience: Demonstrations) -> TrainingData:
        parts = [g.transitions for g in self._groups]
        parts.append(Transitions.from_demonstrations(experience))
        return TrainingData(Transitions.concatenate(parts))

    def _commit(self, experience: Demonstrations) -> None:
        rows = np.arange(experience.n_transitions)
        transitions = Transitions.from_demonstrations(experience)
        self._groups.append(MemoryGroup(experience.object_name, rows, transitions))


class Joint(Strategy):
    """Train once on all experts together (the loss comparison).

    Its stream is a single experience, ``concatenate_experiences(stream)``; a second
    experience raises.
    """

    name = "Joint"

    def _prepare(self, experience: Demonstrations) -> TrainingData:
        if self.n_experiences > 0:
            raise RuntimeError(
                "Joint trains once: pass concatenate_experiences(stream) as its only experience"
            )
        return TrainingData(Transitions.from_demonstrations(experience))

    def _commit(self, experience: Demonstrations) -> None:
        """Joint has no later experience to keep anything for."""


class _BalancedReplay(Strategy):
    """Experience-balanced memory of M*T transitions; trains on current + memory replay."""

    keeps_memory = True
    shares_first_experience = True  # the memory is empty until the first commit
    stores = "episodes"

    @classmethod
    def build(
        cls,
        memory_episodes: int | None,
        episode_length: int,
        seed: int,
        priority: Priority,
    ) -> Strategy:
        if memory_episodes is None:
            raise ValueError(
                f"strategy {cls.name} needs memory_episodes (the episodes its memory keeps)"
            )
        ranking = (priority,) if cls.ranks_episodes else ()
        return cls(memory_episodes, episode_length, seed, *ranking)

    def __init__(self, memory_episodes: int, episode_length: int = 100, seed: int = 0):
        super().__init__()
        if memory_episodes < 1 or episode_length < 1:
            raise ValueError(
                f"{self.name}: memory_episodes ({memory_episodes}) and "
                f"episode_length ({episode_length}) must be positive"
            )
        self.memory_episodes = memory_episodes
        self.episode_length = episode_length
        self.capacity = memory_episodes * episode_length  # transitions
        self._rng = np.random.default_rng(seed)
        self._groups: tuple[MemoryGroup, ...] = ()
        self._next_groups: tuple[MemoryGroup, ...] = ()

    @property
    def memory(self) -> tuple[MemoryGroup, ...]:
        return self._groups

    def quota(self, n_experiences: int) -> int:
        """Transitions kept per experience once ``n_experiences`` have been seen."""
        return self.capacity // n_experiences

    @abstractmethod
    def _rank(self, experience: Demonstrations) -> np.ndarray:
        """The experience's rows, best first: the order in which they enter the memory."""

    def _prepare(self, experience: Demonstrations) -> TrainingData:
        quota = self.quota(self.n_experiences + 1)
        rows = self._rank(experience)[:quota]
        new_group = MemoryGroup(
            experience.object_name, rows, Transitions.from_demonstrations(experience).take(rows)
        )
        self._next_groups = (*(g.head(quota) for g in self._groups), new_group)
        return self._training_data(experience)

    def _training_data(self, experience: Demonstrations) -> TrainingData:
        """The full current experience, replaying the memory built from earlier ones."""
        current = Transitions.from_demonstrations(experience)
        if sum(g.transitions.n_transitions for g in self._groups) == 0:
            return TrainingData(current)
        return TrainingData(current, Transitions.concatenate([g.transitions for g in self._groups]))

    def _commit(self, experience: Demonstrations) -> None:
        self._groups = self._next_groups
        self._next_groups = ()


class ReplayBR(_BalancedReplay):
    """Experience-balanced replay: each group a uniformly random subset of its experience."""

    name = "ReplayBR"

    def _rank(self, experience: Demonstrations) -> np.ndarray:
        return self._rng.permutation(experience.n_transitions)


class ReplayEX(ReplayBR):
    """Ex-Model replay: subsample the stored groups and the new experience to floor(M*T/k)
    each, then train on that buffer only (Algorithm 1 of the paper)."""

    name = "ReplayEX"
    shares_first_experience = False  # trains on a subsample of even the first

    def _training_data(self, experience: Demonstrations) -> TrainingData:
        return TrainingData(Transitions.concatenate([g.transitions for g in self._next_groups]))


class ReplayRP(_BalancedReplay):
    """Reward-prioritised replay: each group the transitions of its highest-priority
    episodes (return by default, task score as an option)."""

    name = "ReplayRP"
    ranks_episodes = True

    def __init__(
        self,
        memory_episodes: int,
        episode_length: int = 100,
        seed: int = 0,
        priority: Priority = "return",
    ):
        super().__init__(memory_episodes, episode_length, seed)
        if priority not in ("return", "score"):
            raise ValueError(f"unknown priority {priority!r}; valid priorities: return, score")
        self.priority = priority

    def _rank(self, experience: Demonstrations) -> np.ndarray:
        return priority_order(experience, self.priority)


class ReplayRPR(ReplayRP):
    """Reward-weighted reservoir replay: each group a weighted sample without replacement,
    weight = episode priority shifted and scaled to be positive (``reservoir_weights``)."""

    name = "ReplayRPR"

    def _rank(self, experience: Demonstrations) -> np.ndarray:
        weights = reservoir_weights(transition_priority(experience, self.priority))
        return weighted_reservoir_order(weights, self._rng)


class ReplayHerding(_BalancedReplay):
    """Experience-balanced replay whose groups are chosen by herding (iCaRL): the episodes
    whose mean feature best approximates the experience's (:mod:`cpd.distill.herding`)."""

    name = "ReplayHerding"
    in_paper = False

    def _rank(self, experience: Demonstrations) -> np.ndarray:
        return herding_rows(experience)


STRATEGIES: dict[str, type[Strategy]] = {
    cls.name: cls
    for cls in (
        Naive,
        Cumulative,
        Joint,
        ReplayBR,
        ReplayEX,
        ReplayRP,
        ReplayRPR,
        ReplayHerding,
        LwF,
        OnlineEWC,
    )
}
"""Every strategy by name: the package's, then those :func:`register_strategy` added."""


def register_strategy(cls: type[Strategy]) -> type[Strategy]:
    """Class decorator: add a strategy defined outside the package (docs/extending.md) to
    :data:`STRATEGIES`; everything else (rules, tables, schema check) follows from there."""
    if not (isinstance(cls, type) and issubclass(cls, Strategy)):
        raise TypeError(f"register_strategy: {cls!r} is not a Strategy subclass")
    name = cls.__dict__.get("name")
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"register_strategy: {cls.__name__} needs a name (an identifier)")
    if STRATEGIES.get(name, cls) is not cls:
        raise ValueError(f"register_strategy: a strategy named {name!r} exists already")
    STRATEGIES[name] = cls
    return cls


def episodes_kept(memory_size: int, demo_episodes: int) -> int:
    """The episodes a memory of size M keeps when a demonstration has ``demo_episodes``.

    M counts episodes of the paper's demonstration of 1000, so a memory keeps the
    paper's share of a demonstration (M = 10 / 100 / 1000: 1% / 10% / 100%) whatever
    the scale samples: at 500 episodes per expert M = 100 keeps 50. At least one.
    """
    return max(1, round(memory_size * demo_episodes / PAPER_DEMO_EPISODES))


def make_strategy(
    name: str,
    memory_episodes: int | None = None,
    episode_length: int = 100,
    seed: int = 0,
    priority: Priority = "return",
) -> Strategy:
    """The strategy registered under ``name`` (a key of ``STRATEGIES``).

    ``memory_episodes`` (M, in episodes of ``episode_length`` transitions) is required
    by the replay strategies and ignored by Naive, Cumulative and Joint, which do not depend
    on it; ``priority`` applies to ReplayRP and ReplayRPR only.
    """
    if name not in STRATEGIES:
        raise ValueError(f"unknown strategy {name!r}; valid strategies: {', '.join(STRATEGIES)}")
    return STRATEGIES[name].build(memory_episodes, episode_length, seed, priority)


def _load_environment_modules() -> None:
    # A job started by the workflow: the strategy files its config named (cpd.distill.plugins).
    from cpd.distill.plugins import load_strategy_modules, modules_from_environment

    load_strategy_modules(modules_from_environment())


_load_environment_modules()
