"""Gait primitives (CMA-ES search) and the residual expert built on them, on the real hand."""

from __future__ import annotations

import csv
import json
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import tiny_config
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv

import cpd.sim  # noqa: F401  (registers the env)
from cpd.config import ConfigError
from cpd.demos.sample import sample_demos
from cpd.experts.gait import Gait, GaitFiles, read_gait, search_gait
from cpd.experts.residual import ResidualGaitPolicy
from cpd.experts.train import ExpertFiles, Residual, new_model, train_expert
from cpd.sim.evaluate import make_env
from cpd.store.provenance import make_provenance

FAST = {"bullet_time_step": 0.001, "solver_iterations": 20, "reset_mode": "snapshot"}
CONFIG = tiny_config(
    expert_method="gait_residual",
    physics={**FAST, "gait_clock": [20]},
    gait={"popsize": 2, "generations": 2, "starts": 1, "check_every": 1, "check_episodes": 1},
    ppo={
        "total_timesteps": 200,
        "n_steps": 100,
        "batch_size": 100,
        "n_epochs": 1,
        "eval_every": 100,
    },
)


def some_gait(seed: int = 0, harmonics: int = 2) -> Gait:
    params = np.random.default_rng(seed).normal(0.0, 0.8, (8, 2 * harmonics + 1))
    return Gait(20, params)


def test_a_residual_needs_the_gaits_clock_in_the_observation() -> None:
    with pytest.raises(ConfigError, match=r"gait's period \(20\) in physics.gait_clock"):
        tiny_config(expert_method="gait_residual")
    with pytest.raises(ConfigError, match="gait_clock"):
        tiny_config(expert_method="gait_residual", physics={"gait_clock": [50]})


def test_the_policy_reads_the_gait_from_the_observation_clock() -> None:
    """The network's gait equals the open-loop gait at every step (two clocks, 2 harmonics)."""
    physics = replace(CONFIG.physics, gait_clock=(50, 20))
    gait = some_gait()
    env = make_env("cube", physics)
    model = new_model(
        DummyVecEnv([lambda: make_env("cube", physics)]),
        CONFIG.ppo,
        0,
        residual=Residual(gait, physics.gait_clock, 0.5),
    )
    obs, _ = env.reset(seed=1)
    for t in range(30):
        features, _ = model.policy.obs_to_tensor(obs)
        network = model.policy.mlp_extractor.gait(features).detach().numpy()[0]
        np.testing.assert_allclose(network, gait.action(t), atol=1e-5)
        obs, *_ = env.step(gait.action(t))
    env.close()


def test_an_untrained_residual_acts_as_its_gait_with_the_scaled_std(tmp_path: Path) -> None:
    gait = some_gait(1)
    venv = DummyVecEnv([lambda: make_env("cube", CONFIG.physics)])
    model = new_model(venv, CONFIG.ppo, 0, residual=Residual(gait, (20,), 0.5))
    env = make_env("cube", CONFIG.physics)
    obs, _ = env.reset(seed=2)
    for t in range(5):
        action, _ = model.predict(obs, deterministic=True)
        # SB3 initialises the output layer with gain 0.01: the residual starts near zero.
        assert np.abs(action - gait.action(t)).max() < 0.05
        obs, *_ = env.step(action)
    distribution = model.policy.get_distribution(model.policy.obs_to_tensor(obs)[0])
    np.testing.assert_allclose(distribution.distribution.scale.detach().numpy(), 0.5)
    model.save(tmp_path / "expert.zip")
    loaded = PPO.load(tmp_path / "expert.zip", device="cpu")
    assert isinstance(loaded.policy, ResidualGaitPolicy)
    np.testing.assert_array_equal(
        loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
    )
    env.close()


def test_demonstrations_record_the_executed_gaussian() -> None:
    """action_mean is gait + scaled residual mean: what the env is given before noise."""
    gait = some_gait(2)
    venv = DummyVecEnv([lambda: make_env("cube", CONFIG.physics)])
    model = new_model(venv, CONFIG.ppo, 0, residual=Residual(gait, (20,), 0.5))
    with torch.no_grad():
        model.policy.action_net.linear.weight.normal_(0.0, 0.3)  # a residual that does something
    demos = sample_demos(
        model.policy, lambda: make_env("cube", CONFIG.physics), 1, 0, object_name="cube"
    )
    latent = model.policy.mlp_extractor.inner.forward_actor(torch.as_tensor(demos.obs))
    with torch.no_grad():
        residual = model.policy.action_net.linear(latent).numpy()
    expected = np.stack([gait.action(t) for t in range(len(demos.obs))]) + 0.5 * residual
    np.testing.assert_allclose(demos.action_mean, expected, atol=1e-5)
    assert np.abs(demos.action_mean - np.stack([gait.action(t) for t in range(100)])).max() > 0.05
    np.testing.assert_allclose(demos.action_log_std, np.log(0.5), atol=1e-6)


def search(tmp_path: Path, name: str, seed: int = 0) -> GaitFiles:
    files = GaitFiles(tmp_path / f"{name}.json", tmp_path / f"{name}.csv")
    provenance = make_provenance("search_gait", {"object": "cube"}, "code", seed=seed)
    search_gait("cube", seed, CONFIG.gait, CONFIG.physics, files, provenance)
    return files


def test_a_gait_search_is_deterministic_and_keeps_its_best_check(tmp_path: Path) -> None:
    first, second = search(tmp_path, "a"), search(tmp_path, "b")
    record = json.loads(first.gait.read_text())
    assert record["gait"] == json.loads(second.gait.read_text())["gait"]
    checks = [check["upright_score"] for check in record["checks"]]  # the default objective
    assert len(checks) == 2 and record["check_upright_score"] == max(checks)
    assert record["chosen_generation"] == 1 + checks.index(max(checks))
    assert record["episodes"] == 2 * 2 * 1  # generations x popsize x starts
    rows = list(csv.DictReader(first.generations.open()))
    assert [int(row["generation"]) for row in rows] == [1, 2]
    assert read_gait(first.gait).params.shape == (8, 3)
    other = json.loads(search(tmp_path, "c", seed=1).gait.read_text())["gait"]
    assert other != record["gait"]


@pytest.mark.slow
def test_a_residual_expert_trains_from_its_gait(tmp_path: Path) -> None:
    files = search(tmp_path, "gait")
    residual = Residual(read_gait(files.gait), (20,), CONFIG.gait.residual_scale)
    out = tmp_path / "expert"
    out.mkdir()
    expert = ExpertFiles(
        *(
            out / name
            for name in ("best.zip", "final.zip", "evals.csv", "m.json", "t.json", "top.zip")
        )
    )
    provenance = make_provenance("train_expert", {"x": 1}, "code", 0, [files.gait], at=expert.meta)
    result = train_expert(
        "cube",
        0,
        CONFIG.ppo,
        CONFIG.physics,
        expert,
        tmp_path / "ckpt",
        provenance,
        residual=residual,
    )
    steps = [int(row["steps"]) for row in csv.DictReader(expert.evaluations.open())]
    assert steps == [0, 100, 200]  # the gait itself is evaluated before any update
    assert result.total_timesteps == 200
    assert isinstance(PPO.load(expert.best_model, device="cpu").policy, ResidualGaitPolicy)
    assert (
        gym.spaces.utils.flatdim(make_env("cube", CONFIG.physics).observation_space)
        == (PPO.load(expert.final_model, device="cpu").observation_space.shape[0])
    )
