"""Expert recipes: PPO variants, off-policy learners and a gait clock, scored at both physics.

For every (object, recipe, seed): the deterministic evaluation score (degrees,
the evaluation episodes of ``evaluate_expert``) at each budget in ``--budgets``
at the training physics and at the reference physics (substep 0.0004 s,
PyBullet's 50 solver iterations, the authors' settling reset), and the wall
time to reach it. Recipes that train at the reference physics keep the
snapshot reset during training. ``train_cpu_s`` is the process CPU time spent
training (evaluations excluded): with ``torch.set_num_threads(1)`` the
core-seconds a budget cost, whatever else the machine ran. Off-policy recipes
(``tqc``, ``sac-plain``, ``crossq``) take one gradient step per environment step on
rewards scaled to order 1 per step; ``clock*`` recipes are the config's PPO
with a gait clock in the observation (``gait_periods`` of the env). Rows are
appended to ``--out`` as they are measured, so a stopped run keeps what it
finished. ``--save-models DIR`` also keeps the policy of every budget
(``{object}-{recipe}-seed{seed}-{steps}.zip``, with ``...-vecnormalize.pkl`` for
normalising recipes) to record or score it later.

    python benchmarks/expert_recipes.py --objects cube --recipes baseline vecnorm \\
        --seeds 0 --budgets 50000 100000 200000 --out recipes.csv
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import functools
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch
from sb3_contrib import TQC, CrossQ
from stable_baselines3 import SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from cpd.config import Config, PhysicsConfig, load_config
from cpd.experts.train import monitored_env, new_model
from cpd.seeds import expert_evaluation_seed
from cpd.sim import ENV_ID
from cpd.sim.evaluate import run_episodes

PYBULLET_SOLVER_ITERATIONS = 50  # PyBullet's default: a config's solver_iterations null


@dataclasses.dataclass(frozen=True)
class Recipe:
    """A PPO variant: overrides of the config's PPO keys plus training options."""

    ppo: dict[str, Any] = dataclasses.field(default_factory=dict)
    normalize: bool = False  # VecNormalize observations and rewards (no reward scale)
    net_arch: tuple[int, ...] | None = None
    use_sde: bool = False
    sde_sample_freq: int = -1  # gSDE: resample the exploration matrix every n steps
    reference_physics: bool = False  # train at the reference physics, not the config's
    sac: bool = False  # SAC (tanh-squashed Gaussian) instead of PPO; ``ppo`` is ignored
    gait_periods: tuple[int, ...] = ()  # the env's gait clock (periods in env steps)
    # An off-policy learner instead of PPO ("tqc", "sac" or "crossq"), built by ``new_off_policy``
    # with these overrides; ``ppo`` is ignored but for gamma.
    off_policy: str | None = None
    off_policy_kwargs: dict[str, Any] = dataclasses.field(default_factory=dict)
    reward_scale: float | None = None  # None: the config's (PPO's) reward scale


RECIPES: dict[str, Recipe] = {
    "baseline": Recipe(),
    "ref": Recipe(reference_physics=True),
    "vecnorm": Recipe(normalize=True),
    "vecnorm-ent": Recipe(normalize=True, ppo={"ent_coef": 0.005}),
    "vecnorm-wide": Recipe(normalize=True, net_arch=(256, 256)),
    "vecnorm-sde": Recipe(normalize=True, use_sde=True),
    "vecnorm-lowlr": Recipe(normalize=True, ppo={"learning_rate": 3e-4, "batch_size": 200}),
    "vecnorm-ref": Recipe(normalize=True, reference_physics=True),
    # gSDE as rl-zoo's PyBullet PPO: exploration noise that persists for 4 steps,
    # which the torque ramp (8 actions from -65 to 65) does not average away.
    "sde": Recipe(use_sde=True, sde_sample_freq=4, ppo={"log_std_init": -2.0}),
    "logstd-1": Recipe(ppo={"log_std_init": -1.0}),
    "ent": Recipe(ppo={"ent_coef": 0.001}),
    "wide": Recipe(net_arch=(256, 256)),
    "lowlr": Recipe(ppo={"learning_rate": 3e-4}),
    "sac": Recipe(sac=True),
    # PPO as in config.yaml with a gait clock, at the reference physics.
    "clock20": Recipe(reference_physics=True, gait_periods=(20,)),
    "clock50": Recipe(reference_physics=True, gait_periods=(50,)),
    "clock20-50": Recipe(reference_physics=True, gait_periods=(20, 50)),
    # Off-policy, one gradient step per env step. Paper reward x 0.05: a step
    # that turns the object 1 degree earns 0.87 (1000 x 0.01745 rad x 0.05).
    # Learning rate 1e-4 (SB3's 3e-4 was fast, then unstable, in the issue's probe).
    "tqc": Recipe(reference_physics=True, off_policy="tqc", reward_scale=0.05),
    "sac-plain": Recipe(reference_physics=True, off_policy="sac", reward_scale=0.05),
    # CrossQ as sb3-contrib ships it (learning rate 1e-3, a policy update every 3
    # critic updates, batch renormalisation instead of target networks), its
    # critics narrowed from 1024-1024 to 256-256 for this machine.
    "crossq": Recipe(
        reference_physics=True,
        off_policy="crossq",
        reward_scale=0.05,
        off_policy_kwargs={
            "learning_rate": 1e-3,
            "policy_kwargs": {"net_arch": {"pi": [128, 128], "qf": [256, 256]}},
        },
    ),
}

# 128-128 networks and batches of 128: a gradient step of TQC costs 20 ms of one
# core here (SAC 12 ms) against 44 ms at 256-256 and 256 (SAC 24 ms), on top of
# the env's 7-9 ms per step.
OFF_POLICY_DEFAULTS: dict[str, Any] = {
    "learning_rate": 1e-4,
    "buffer_size": 300_000,
    "batch_size": 128,
    "tau": 0.005,
    "train_freq": 1,
    "gradient_steps": 1,
    "learning_starts": 2000,
}


def new_sac(env: DummyVecEnv, gamma: float, seed: int) -> SAC:
    """SAC with rl-zoo's PyBullet settings (gSDE, 400-300 networks), sized for 100k steps."""
    return SAC(
        "MlpPolicy",
        env,
        learning_rate=7.3e-4,
        buffer_size=300_000,
        batch_size=256,
        gamma=gamma,
        tau=0.02,
        train_freq=8,
        gradient_steps=8,
        learning_starts=10_000,
        use_sde=True,
        policy_kwargs={"log_std_init": -3.0, "net_arch": [400, 300]},
        seed=seed,
        device="cpu",
        verbose=0,
    )


def new_off_policy(
    env: DummyVecEnv, kind: str, gamma: float, seed: int, overrides: dict[str, Any]
) -> TQC | SAC | CrossQ:
    """TQC (2 critics of 25 quantiles, 2 dropped per critic), SAC or CrossQ, 128-128, no gSDE."""
    kwargs = {**OFF_POLICY_DEFAULTS, **overrides}
    policy_kwargs: dict[str, Any] = {"net_arch": [128, 128]}
    if kind == "tqc":
        policy_kwargs |= {"n_critics": 2, "n_quantiles": 25}
        kwargs.setdefault("top_quantiles_to_drop_per_net", 2)
    elif kind == "crossq":
        del kwargs["tau"]  # no target networks to average
    elif kind != "sac":
        raise ValueError(f"unknown off-policy learner {kind!r}")
    policy_kwargs |= kwargs.pop("policy_kwargs", {})
    cls = {"tqc": TQC, "sac": SAC, "crossq": CrossQ}[kind]
    return cls(
        "MlpPolicy",
        env,
        gamma=gamma,
        policy_kwargs=policy_kwargs,
        seed=seed,
        device="cpu",
        verbose=0,
        **kwargs,
    )


def recipe_env(name: str, physics: PhysicsConfig, gait_periods: tuple[int, ...]) -> gym.Env:
    """``cpd.sim.evaluate.make_env`` with the recipe's gait clock (none: the same env)."""
    extra = {"gait_periods": gait_periods} if gait_periods else {}
    return gym.make(ENV_ID, object=name, **physics.env_kwargs(), **extra)


def training_env(
    name: str, physics: PhysicsConfig, reward_scale: float, gait_periods: tuple[int, ...]
) -> gym.Env:
    """``cpd.experts.train.monitored_env`` with the recipe's gait clock."""
    if not gait_periods:
        return monitored_env(name, physics, reward_scale)
    env = Monitor(recipe_env(name, physics, gait_periods))
    if reward_scale == 1.0:
        return env
    return gym.wrappers.TransformReward(env, lambda reward: reward_scale * reward)


class NormalizedPolicy:
    """An SB3 model acting on observations normalised with frozen VecNormalize statistics."""

    def __init__(self, model: BaseAlgorithm, normalizer: VecNormalize | None) -> None:
        self.model = model
        self.normalizer = normalizer

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        if self.normalizer is not None:
            observation = self.normalizer.normalize_obs(observation)
        return self.model.predict(observation, deterministic=deterministic)


class _AtBudgets(BaseCallback):
    """Calls ``on_budget(steps)`` after the first rollout that reaches each budget."""

    def __init__(self, budgets: list[int], on_budget: Callable[[int], None]) -> None:
        super().__init__()
        self.pending = sorted(budgets)
        self.on_budget = on_budget

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        while self.pending and self.num_timesteps >= self.pending[0]:
            self.on_budget(self.pending.pop(0))


def physics_label(physics: PhysicsConfig) -> str:
    """What a run trained at, for the table: substep, solver iterations, reset."""
    iterations = physics.solver_iterations or PYBULLET_SOLVER_ITERATIONS
    return f"dt {physics.bullet_time_step}, {iterations} iterations, {physics.reset_mode} reset"


def run(
    name: str,
    recipe_name: str,
    seed: int,
    config: Config,
    budgets: list[int],
    writer: Any,
    save_dir: Path | None = None,
) -> None:
    recipe = RECIPES[recipe_name]
    ppo = dataclasses.replace(config.ppo, **recipe.ppo)
    reference = config.physics.reference()
    physics = config.physics
    if recipe.reference_physics:
        # Training at the reference physics keeps the cheap snapshot reset (history-free too).
        physics = dataclasses.replace(reference, reset_mode="snapshot")
    scale = 1.0 if recipe.normalize else ppo.reward_scale
    if recipe.reward_scale is not None:
        scale = recipe.reward_scale
    periods = recipe.gait_periods
    env = DummyVecEnv([functools.partial(training_env, name, physics, scale, periods)] * ppo.n_envs)
    if recipe.normalize:
        env = VecNormalize(env, gamma=ppo.gamma)
    if recipe.off_policy is not None:
        model = new_off_policy(env, recipe.off_policy, ppo.gamma, seed, recipe.off_policy_kwargs)
    elif recipe.sac:
        model = new_sac(env, ppo.gamma, seed)
    else:
        model = new_model(env, ppo, seed, use_sde=recipe.use_sde, net_arch=recipe.net_arch)
        # PPO reads it only while collecting rollouts; set here so that cpd.experts.train
        # (whose code hash every expert carries) stays as the pipeline uses it.
        model.sde_sample_freq = recipe.sde_sample_freq
    normalizer = env if recipe.normalize else None
    episodes, eval_seed = config.eval.episodes, expert_evaluation_seed(config.eval.seed)
    start, start_cpu = time.monotonic(), time.process_time()
    eval_s = eval_cpu_s = 0.0

    def score(physics_: PhysicsConfig) -> float:
        if normalizer is not None:
            normalizer.training = False
        try:
            policy = NormalizedPolicy(model, normalizer)
            eval_env = recipe_env(name, physics_, periods)
            try:
                return run_episodes(policy, eval_env, episodes, eval_seed).mean_score
            finally:
                eval_env.close()
        finally:
            if normalizer is not None:
                normalizer.training = True

    def on_budget(steps: int) -> None:
        nonlocal eval_s, eval_cpu_s
        train_wall = time.monotonic() - start - eval_s
        train_cpu = time.process_time() - start_cpu - eval_cpu_s
        began, began_cpu = time.monotonic(), time.process_time()
        row = {
            "object": name,
            "recipe": recipe_name,
            "seed": seed,
            "steps": steps,
            "train_physics": physics_label(physics),
            "train_wall_s": round(train_wall, 1),
            "train_cpu_s": round(train_cpu, 1),
            "score_train_physics": round(score(physics), 2),
            "score_reference_physics": round(score(reference), 2),
        }
        if save_dir is not None:
            stem = save_dir / f"{name}-{recipe_name}-seed{seed}-{steps}"
            model.save(stem.with_suffix(".zip"))
            if normalizer is not None:
                normalizer.save(f"{stem}-vecnormalize.pkl")
        eval_s += time.monotonic() - began
        eval_cpu_s += time.process_time() - began_cpu
        writer(row)

    model.learn(total_timesteps=budgets[-1], callback=_AtBudgets(budgets, on_budget))
    env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--objects", nargs="+", default=["cube"])
    parser.add_argument("--recipes", nargs="+", default=list(RECIPES), choices=list(RECIPES))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--budgets", nargs="+", type=int, default=[50_000, 100_000, 200_000])
    parser.add_argument("--out", type=Path, default=Path("expert_recipes.csv"))
    parser.add_argument("--save-models", type=Path, default=None, metavar="DIR")
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.save_models is not None:
        args.save_models.mkdir(parents=True, exist_ok=True)
    config = Config.from_dict(load_config(args.config))
    fields = [
        "object",
        "recipe",
        "seed",
        "steps",
        "train_physics",
        "train_wall_s",
        "train_cpu_s",
        "score_train_physics",
        "score_reference_physics",
    ]
    older = [field for field in fields if field != "train_cpu_s"]  # files before train_cpu_s
    new_file = not args.out.exists()
    if not new_file:
        with open(args.out, newline="") as handle:
            header = next(csv.reader(handle), [])
        if header not in (fields, older):
            parser.error(f"{args.out} has the columns {header}, not {fields}: name a new --out")
        fields = header
    with open(args.out, "a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields, extrasaction="ignore")
        if new_file:
            writer.writeheader()

        def write(row: dict[str, Any]) -> None:
            writer.writerow(row)
            handle.flush()
            print(" ".join(f"{k}={v}" for k, v in row.items()), flush=True)

        for name in args.objects:
            for recipe in args.recipes:
                for seed in args.seeds:
                    run(name, recipe, seed, config, sorted(args.budgets), write, args.save_models)


if __name__ == "__main__":
    main()
