"""The typed sections the code reads, built from a validated config.

They have no defaults of their own: defaults live in the schema only, so build
them from a config that :func:`cpd.config.validate_config` accepted. They add
the checks a schema cannot express (e.g. that the PPO budget is a whole number
of rollouts).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any, Self

from cpd.config.errors import ConfigError

REFERENCE_TIME_STEP = 0.0004
"""The authors' PyBullet substep (seconds): with the default solver, the reference physics."""
PAPER_TIME_STEP = 0.0002
"""The substep the paper trained at (``paper.yaml``); the authors' code defaults to 0.0004 s."""

PAPER_DEMO_EPISODES = 1000
"""Episodes per demonstration in the paper: its M = 10 / 100 / 1000 are 1% / 10% / 100%."""


class _Section:
    """Construction of a config dataclass from its (validated) mapping."""

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self:
        names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown, missing = sorted(set(data) - names), sorted(names - set(data))
        if unknown or missing:
            raise ConfigError(
                f"{cls.__name__}: unknown keys {unknown}, missing keys {missing};"
                " build sections from a config that validate_config accepted"
            )
        return cls(**data)


@dataclass(frozen=True)
class PhysicsConfig(_Section):
    """Simulator settings; the same for training, demonstrations and evaluation."""

    bullet_time_step: float  # seconds per PyBullet substep
    init_noise: float
    reward: str
    solver_iterations: int | None  # None: PyBullet's default
    reset_mode: str  # "settle" (the authors' reset) or "snapshot"
    gait_clock: tuple[int, ...]  # periods (env steps) whose phase the observation carries

    def __post_init__(self) -> None:
        object.__setattr__(self, "gait_clock", tuple(self.gait_clock))

    def reference(self) -> PhysicsConfig:
        """The authors' physics with this config's noise and reward: substep 0.0004 s,
        PyBullet's 50 solver iterations, the settling reset.

        Experts are also scored here, so a score earned by exploiting a faster
        preset shows as a gap between the two.
        """
        return replace(
            self, bullet_time_step=REFERENCE_TIME_STEP, solver_iterations=None, reset_mode="settle"
        )

    def paper_physics(self) -> PhysicsConfig:
        """The reference physics at the paper's substep, 0.0002 s: what its experts met."""
        return replace(self.reference(), bullet_time_step=PAPER_TIME_STEP)

    def env_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``gymnasium.make("cpd/InHandRotation-v0", ...)``."""
        return {
            "bullet_time_step": self.bullet_time_step,
            "init_noise": self.init_noise,
            "reward": self.reward,
            "solver_iterations": self.solver_iterations,
            "reset_mode": self.reset_mode,
            "gait_periods": self.gait_clock,
        }


@dataclass(frozen=True)
class PPOConfig(_Section):
    """PPO hyper-parameters and the evaluation schedule of expert training.

    Step counts are environment steps summed over the ``n_envs`` environments.
    """

    total_timesteps: int
    n_envs: int
    n_steps: int
    batch_size: int
    n_epochs: int
    learning_rate: float
    gamma: float
    gae_lambda: float
    clip_range: float
    ent_coef: float
    vf_coef: float
    max_grad_norm: float
    log_std_init: float
    reward_scale: float  # training reward multiplier; evaluations report unscaled returns
    eval_every: int
    eval_episodes: int

    @property
    def rollout_steps(self) -> int:
        """Environment steps per PPO update (``n_steps`` in each of ``n_envs`` envs)."""
        return self.n_steps * self.n_envs

    def __post_init__(self) -> None:
        # PPO only stops and evaluates between rollouts, so budgets that are not
        # whole rollouts would silently overshoot; say so instead.
        rollout = self.rollout_steps
        for name in ("total_timesteps", "eval_every"):
            value = getattr(self, name)
            if value % rollout:
                raise ConfigError(
                    f"ppo.{name} = {value} is not a multiple of ppo.n_steps * ppo.n_envs"
                    f" = {rollout}; use e.g. {max(rollout, value - value % rollout)}"
                )
        if self.batch_size > rollout:
            raise ConfigError(
                f"ppo.batch_size = {self.batch_size} exceeds the rollout of {rollout} steps"
            )


@dataclass(frozen=True)
class GaitConfig(_Section):
    """The CMA-ES gait primitive of ``expert_method: gait_residual`` and its residual's bound."""

    period: int  # env steps
    harmonics: int
    popsize: int
    generations: int
    starts: int  # perturbed starts per candidate
    sigma: float
    objective: str  # "upright_score" or "score"
    check_every: int  # generations
    check_episodes: int
    residual_scale: float

    @property
    def n_params(self) -> int:
        """Fourier coefficients: an offset and a cos/sin pair per harmonic, per torque."""
        return 8 * (2 * self.harmonics + 1)


@dataclass(frozen=True)
class DemosConfig(_Section):
    """How many stochastic expert episodes each demonstration holds."""

    episodes: int
    seed: int


@dataclass(frozen=True)
class RecordConfig(_Section):
    """Seed of the recorded rollouts."""

    seed: int


@dataclass(frozen=True)
class DistillConfig(_Section):
    """Supervised training of the student on one experience."""

    epochs: int
    batch_size: int  # transitions
    optimizer: str
    lr: float
    loss: str
    priority: str


@dataclass(frozen=True)
class SelectionConfig(_Section):
    """Choosing each object's expert: re-scoring the best checkpoints on fresh starts."""

    top_k: int  # checkpoints per seed, by training evaluation
    episodes: int  # selection episodes per checkpoint


@dataclass(frozen=True)
class EvalConfig(_Section):
    """Deterministic evaluation of students and experts on every object."""

    episodes: int
    seed: int


@dataclass(frozen=True)
class Config:
    """The whole validated configuration."""

    results_dir: str
    logs_dir: str
    objects: tuple[str, ...]
    expert_seeds: tuple[int, ...]
    expert_method: str  # "ppo" or "gait_residual"
    gait: GaitConfig
    physics: PhysicsConfig
    ppo: PPOConfig
    demos: DemosConfig
    record: RecordConfig
    distill: DistillConfig
    strategies: tuple[str, ...]
    strategy_modules: tuple[str, ...]  # files registering strategies of their own
    memory_sizes: tuple[int, ...]  # episodes of the paper's 1000-episode demonstration
    losses: tuple[str, ...]
    unseen_objects: tuple[str, ...]
    runs: int
    eval: EvalConfig
    selection: SelectionConfig
    expert_overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Config:
        """Typed view of a config that :func:`validate_config` accepted."""
        return cls(
            results_dir=data["results_dir"],
            logs_dir=data["logs_dir"],
            objects=tuple(data["objects"]),
            expert_seeds=tuple(data["expert_seeds"]),
            expert_method=data["expert_method"],
            gait=GaitConfig.from_dict(data["gait"]),
            physics=PhysicsConfig.from_dict(data["physics"]),
            ppo=PPOConfig.from_dict(data["ppo"]),
            demos=DemosConfig.from_dict(data["demos"]),
            record=RecordConfig.from_dict(data["record"]),
            distill=DistillConfig.from_dict(data["distill"]),
            strategies=tuple(data["strategies"]),
            strategy_modules=tuple(data["strategy_modules"]),
            memory_sizes=tuple(data["memory_sizes"]),
            losses=tuple(data["losses"]),
            unseen_objects=tuple(data["unseen_objects"]),
            runs=int(data["runs"]),
            eval=EvalConfig.from_dict(data["eval"]),
            selection=SelectionConfig.from_dict(data["selection"]),
            expert_overrides=copy.deepcopy(dict(data.get("expert_overrides", {}))),
        )

    def __post_init__(self) -> None:
        if (
            self.expert_method == "gait_residual"
            and self.gait.period not in self.physics.gait_clock
        ):
            raise ConfigError(
                f"expert_method gait_residual needs the gait's period ({self.gait.period}) in"
                f" physics.gait_clock (now {list(self.physics.gait_clock)}): the residual reads"
                f" the gait's phase from the observation; e.g. gait_clock: [{self.gait.period}]"
            )
