"""Unseen objects: an all-zero one-hot, and every policy scored on them."""

from __future__ import annotations

import logging
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from conftest import tiny_config

import cpd.sim
from cpd.distill.student import make_student, save_student
from cpd.results.unseen import COLUMNS, score_unseen
from cpd.sim.objects import UNSEEN_NAMES


def test_unseen_objects_have_an_all_zero_one_hot() -> None:
    assert UNSEEN_NAMES == ("cylinder", "plank")
    for name in UNSEEN_NAMES:
        env = gym.make(cpd.sim.ENV_ID, object=name, reset_mode="snapshot")
        obs, _ = env.reset(seed=0)
        assert not obs[env.unwrapped.observation_layout["object_id"]].any()
        env.close()


def test_every_policy_is_scored_on_every_unseen_object(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    env = gym.make(cpd.sim.ENV_ID, object="cube")
    paths = []
    for seed in (0, 1):
        path = tmp_path / f"student{seed}.zip"
        save_student(make_student(env.observation_space, env.action_space, seed), path)
        paths.append(path)
    env.close()
    physics = tiny_config(
        physics={"bullet_time_step": 0.001, "solver_iterations": 10, "reset_mode": "snapshot"}
    ).physics
    with caplog.at_level(logging.INFO, logger="cpd.results.unseen"):
        table = score_unseen(
            {"Naive": paths, "expert-cube": paths[:1]}, ["cylinder"], physics, 1, 0
        )
    progress = [r.getMessage() for r in caplog.records if r.name == "cpd.results.unseen"]
    assert [m.split(";")[0] for m in progress] == [
        "policy 1/2 Naive done",
        "policy 2/2 expert-cube done",
    ]
    assert "ETA 0 s" in progress[-1]
    assert list(table.columns) == COLUMNS
    assert table["policy"].tolist() == ["Naive", "expert-cube"]
    assert table["n_models"].tolist() == [2, 1]
    assert np.isfinite(table["mean"]).all() and np.isnan(table["std"].iloc[1])
