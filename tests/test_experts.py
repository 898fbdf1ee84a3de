"""Expert training on the real hand (tiny budgets), resuming from checkpoints, selection."""

from __future__ import annotations

import csv
import hashlib
import json
import zipfile
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import tiny_config
from stable_baselines3.common.callbacks import BaseCallback

import cpd.sim
from cpd.experts.checkpoints import (
    EVALUATION_COLUMNS,
    Checkpoints,
    Evaluation,
    TrainingState,
    read_evaluations,
    write_evaluations,
)
from cpd.experts.select import (
    Candidate,
    check_starts_apart,
    choose,
    chosen_sha256,
    load_expert,
    select_expert,
)
from cpd.experts.top import load_model_bytes, ranked, read_archive
from cpd.experts.train import ExpertFiles, train_expert
from cpd.seeds import SELECTION_STREAM, derive_seed, selection_seed
from cpd.sim.evaluate import episode_seeds, evaluate_policy, make_env, run_episodes
from cpd.store.provenance import make_provenance

# One rollout = one 100-step episode, so resuming after a rollout is exact.
TINY_PPO = {
    "total_timesteps": 300,
    "n_steps": 100,
    "batch_size": 100,
    "n_epochs": 2,
    "eval_every": 100,
    "eval_episodes": 1,
}


class Interrupted(Exception):
    """Stands for the job being killed."""


class KillAfter(BaseCallback):
    """Raise at the start of the first rollout after ``steps`` steps (after their checkpoint)."""

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = steps

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        if self.num_timesteps >= self.steps:
            raise Interrupted


def files_in(directory: Path) -> ExpertFiles:
    return ExpertFiles(
        best_model=directory / "best_model.zip",
        top_models=directory / "top_models.zip",
        final_model=directory / "final_model.zip",
        evaluations=directory / "evaluations.csv",
        meta=directory / "meta.json",
        timing=directory / "timing.json",
    )


def train(
    directory: Path,
    callback: BaseCallback | None = None,
    seed: int = 0,
    object_name: str = "cube",
    init_noise: float = 0.0,
    ppo: dict | None = None,
):
    ppo = TINY_PPO if ppo is None else ppo
    config = tiny_config(ppo=ppo, physics={"init_noise": init_noise})
    provenance = make_provenance("train_expert", {"ppo": ppo}, "test-code", seed=seed)
    return train_expert(
        object_name,
        seed,
        config.ppo,
        config.physics,
        files_in(directory / "out"),
        directory / "out.ckpt",
        provenance,
        callback=callback,
        top_k=2,
    )


def outputs(files: ExpertFiles) -> list[Path]:
    """Every output of an expert job but its attempt's own timing."""
    return [getattr(files, field.name) for field in fields(files) if field.name != "timing"]


def actor_weights(path: Path) -> list[torch.Tensor]:
    return [p.detach().clone() for p in load_expert(path).policy.parameters()]


@pytest.mark.slow
def test_tiny_training_writes_every_output(tmp_path: Path) -> None:
    result = train(tmp_path)
    files = files_in(tmp_path / "out")
    assert result.total_timesteps == 300 and result.resumed_from_step == 0
    with open(files.evaluations, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == EVALUATION_COLUMNS
    assert [int(r["steps"]) for r in rows] == [100, 200, 300]
    best = max(read_evaluations(files.evaluations), key=lambda e: e.mean_return)
    assert result.best_step == best.steps
    meta = json.loads(files.meta.read_text())
    assert meta["result"]["best_return"] == pytest.approx(best.mean_return)
    assert meta["provenance"]["seed"] == 0 and meta["provenance"]["code_hash"] == "test-code"
    model = load_expert(files.final_model)
    assert model.observation_space.shape == (262,) and model.num_timesteps == 300
    assert model.learning_rate == 1e-3 and model.batch_size == 100
    assert load_expert(files.best_model).num_timesteps == result.best_step
    # The two best by training return, best first; the first is best_model.zip.
    kept = read_archive(files.top_models)
    curve = read_evaluations(files.evaluations)
    assert [m.steps for m, _ in kept] == [e.steps for e in ranked(curve, 2)]
    assert kept[0][1] == files.best_model.read_bytes()
    assert kept[0][0].training_return == pytest.approx(best.mean_return)
    # The last checkpoint stays until a later attempt replaces it: a job killed
    # after writing its outputs but before Snakemake recorded them resumes here.
    pointer = json.loads((tmp_path / "out.ckpt" / "latest.json").read_text())
    assert pointer["steps"] == 300
    # So does a second job that waited for this one's lock (cpd.attempts.ExpertLock): it
    # resumes at the end and rewrites every output with the same bytes; only the
    # attempt's own timing.json differs.
    first = {path: path.read_bytes() for path in outputs(files)}
    again = train(tmp_path)
    assert again.resumed_from_step == 300 and again.final_return == result.final_return
    assert {path: path.read_bytes() for path in outputs(files)} == first
    assert json.loads(files.timing.read_text())["resumed_from_step"] == 300


@pytest.mark.slow
@pytest.mark.parametrize("object_name", cpd.sim.OBJECT_NAMES)
def test_killed_training_resumes_from_its_checkpoint(tmp_path: Path, object_name: str) -> None:
    """Exact for every object: resets do not depend on the episodes before them."""

    def run(directory: Path, callback: BaseCallback | None = None):
        return train(directory, callback, object_name=object_name, init_noise=0.02)

    with pytest.raises(Interrupted):
        run(tmp_path / "killed", callback=KillAfter(100))
    pointer = json.loads((tmp_path / "killed" / "out.ckpt" / "latest.json").read_text())
    assert pointer["steps"] == 100
    assert not (tmp_path / "killed" / "out" / "final_model.zip").exists()

    resumed = run(tmp_path / "killed")
    assert resumed.resumed_from_step == 100 and resumed.total_timesteps == 300
    evaluations = read_evaluations(tmp_path / "killed" / "out" / "evaluations.csv")
    assert [e.steps for e in evaluations] == [100, 200, 300]

    # Rollouts end on episode boundaries, resets are history-free and their
    # noise comes from the restored RNG states, so the resumed run is exactly
    # the uninterrupted one.
    straight = run(tmp_path / "straight")
    assert straight.final_return == resumed.final_return
    top = "out/top_models.zip"
    assert (tmp_path / "killed" / top).read_bytes() == (tmp_path / "straight" / top).read_bytes()
    for a, b in zip(
        actor_weights(tmp_path / "killed" / "out" / "final_model.zip"),
        actor_weights(tmp_path / "straight" / "out" / "final_model.zip"),
        strict=True,
    ):
        assert torch.equal(a, b)


@pytest.mark.slow
def test_training_killed_mid_episode_resumes_exactly(tmp_path: Path) -> None:
    """Rollouts of 50 steps end mid-episode: the resumed env replays its episode's actions."""
    ppo = {**TINY_PPO, "total_timesteps": 200, "n_steps": 50, "batch_size": 50, "eval_every": 100}

    def run(directory: Path, callback: BaseCallback | None = None):
        return train(directory, callback, init_noise=0.02, ppo=ppo)

    with pytest.raises(Interrupted):
        run(tmp_path / "killed", callback=KillAfter(150))
    pointer = json.loads((tmp_path / "killed" / "out.ckpt" / "latest.json").read_text())
    assert pointer["steps"] == 150  # half-way through the second episode
    resumed = run(tmp_path / "killed")
    straight = run(tmp_path / "straight")
    assert resumed.resumed_from_step == 150 and straight.final_return == resumed.final_return
    for a, b in zip(
        actor_weights(tmp_path / "killed" / "out" / "final_model.zip"),
        actor_weights(tmp_path / "straight" / "out" / "final_model.zip"),
        strict=True,
    ):
        assert torch.equal(a, b)


class FakeModel:
    """Saves as an SB3 model does: a zip archive, to a path or a file object."""

    def save(self, path, exclude=None) -> None:
        with zipfile.ZipFile(path, "w") as archive:
            archive.writestr("data", "{}")


def test_checkpoint_of_other_settings_is_not_resumed(tmp_path: Path) -> None:
    state = TrainingState(
        fingerprint="settings-a",
        num_timesteps=100,
        evaluations=[Evaluation(100, 1.0, 2.0, 0.0, 0.0)],
    )
    Checkpoints(tmp_path, "settings-a").save(FakeModel(), state, top_dir=None)
    state = replace(state, num_timesteps=200)
    step_dir = Checkpoints(tmp_path, "settings-a").save(FakeModel(), state, top_dir=None)
    assert [p.name for p in tmp_path.glob("step*")] == [step_dir.name]
    latest = Checkpoints(tmp_path, "settings-a").latest()
    assert latest is not None and latest[1].num_timesteps == 200
    assert Checkpoints(tmp_path, "settings-b").latest() is None


def test_best_evaluation_is_the_earliest_highest_return() -> None:
    evaluations = [Evaluation(s, r, 0.0, 0.0, 0.0) for s, r in ((1, 5.0), (2, 7.0), (3, 7.0))]
    assert TrainingState("f", 3, evaluations).best.steps == 2
    assert TrainingState("f", 0).best is None


def test_evaluations_roundtrip(tmp_path: Path) -> None:
    evaluations = [Evaluation(100, -1.5, 3.25, 0.5, 0.25), Evaluation(200, 2.0, 60.0, 0.0, 0.0)]
    write_evaluations(tmp_path / "e.csv", evaluations)
    assert read_evaluations(tmp_path / "e.csv") == evaluations


def _candidate(seed: int, steps: int, in_hand: float) -> Candidate:
    return Candidate(seed, steps, 0.0, 0.0, in_hand + 5, in_hand + 1, in_hand, f"{seed}-{steps}")


def test_selection_takes_the_best_in_hand_score_then_lower_seed_then_earlier_step() -> None:
    pool = [_candidate(0, 200, 10.0), _candidate(1, 300, 30.0), _candidate(1, 100, 30.0)]
    assert (choose(pool).seed, choose(pool).steps) == (1, 100)
    pool.append(_candidate(0, 400, 30.0))
    assert (choose(pool).seed, choose(pool).steps) == (0, 400)
    with pytest.raises(ValueError, match="no candidate"):
        choose([])


def test_selection_starts_are_apart_from_evaluation_and_demo_starts() -> None:
    check_starts_apart(0, 10, 5, range(0, 500))
    first = episode_seeds(derive_seed(0, SELECTION_STREAM), 1)[0]
    with pytest.raises(ValueError, match="also evaluation or demo starts"):
        check_starts_apart(0, 10, 5, range(first, first + 1))


@pytest.mark.slow
def test_selection_rescores_every_kept_checkpoint_of_every_seed(tmp_path: Path) -> None:
    """Real tiny experts, each seed's two kept checkpoints re-scored on 10 fresh episodes."""
    tops = {}
    for seed in (0, 1):
        train(tmp_path / f"s{seed}", seed=seed)
        tops[seed] = tmp_path / f"s{seed}" / "out" / "top_models.zip"
    fast = {"init_noise": 0.02, "bullet_time_step": 0.001, "solver_iterations": 20}
    physics = tiny_config(physics=fast).physics  # the smoke preset: selection is 4000 steps
    selection, model = select_expert("cube", tops, physics, 10, eval_seed=0)
    assert [(c.seed, c.steps) for c in selection.candidates] == [
        (seed, kept.steps) for seed in (0, 1) for kept, _ in read_archive(tops[seed])
    ]
    assert selection.chosen == choose(selection.candidates) and selection.episodes == 10
    assert hashlib.sha256(model).hexdigest() == chosen_sha256(selection.to_dict())
    stats = evaluate_policy(load_model_bytes(model), "cube", physics, 10, selection_seed(0))
    assert selection.chosen.in_hand_score == pytest.approx(float(stats.in_hand_scores.mean()))
    assert all(c.in_hand_score <= c.score + 1e-9 for c in selection.candidates)


class ConstantPolicy:
    """Holds one action; stands for a trained policy in evaluation tests."""

    def __init__(self, value: float) -> None:
        self.action = np.full(8, value, dtype=np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        assert observation.shape == (262,)
        return self.action, None


def test_evaluation_runs_whole_episodes_reproducibly() -> None:
    env = make_env("cube", tiny_config().physics)
    try:
        first = run_episodes(ConstantPolicy(0.5), env, n_episodes=1, seed=3)
        again = run_episodes(ConstantPolicy(0.5), env, n_episodes=1, seed=3)
    finally:
        env.close()
    assert first.lengths.tolist() == [100]
    assert np.isfinite(first.scores).all() and first.summary()["score"] == first.mean_score
    np.testing.assert_array_equal(first.returns, again.returns)


def test_evaluation_seeds_are_apart_from_training_seeds() -> None:
    seeds = episode_seeds(0, 5)
    assert seeds == episode_seeds(0, 5) and len(set(seeds)) == 5
    assert not set(seeds) & set(range(100)) and seeds != episode_seeds(1, 5)
