"""Continual runs on tiny synthetic demonstrations, expert evaluation, and the rules' DAG."""

from __future__ import annotations

import json
import logging
import os
import re
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import REPO, snakemake, tiny_config
from stable_baselines3 import PPO

from cpd.config import PhysicsConfig
from cpd.demos.format import Demonstrations, write_demos
from cpd.distill import make_student, save_student
from cpd.distill.run import (
    FirstExperience,
    RunSeeds,
    distill_config_for,
    run_first_experience,
    run_stream,
    student_after_name,
)
from cpd.distill.scores import ScoreMatrix, read_scores, read_stream_scores, write_scores
from cpd.distill.settings import (
    FIRST_SHARED_STRATEGIES,
    REPLAY_STRATEGIES,
    relevant_distill_settings,
)
from cpd.distill.strategies import STRATEGIES, ReplayEX, Transitions
from cpd.experts.scores import evaluate_expert, read_expert_score, write_expert_scores
from cpd.seeds import expert_evaluation_seed
from cpd.sim.evaluate import make_env
from cpd.store.provenance import sha256_file

OBJECTS = ("cube", "rect")
# Schema defaults, but the coarsest substep the schema allows (10 substeps per action
# keeps rollouts fast), one epoch and one evaluation episode.
CONFIG = tiny_config(
    physics={"bullet_time_step": 0.001},
    distill={"epochs": 1, "batch_size": 20},
    eval={"episodes": 1, "seed": 0},
)
PHYSICS, DISTILL, EVAL = CONFIG.physics, CONFIG.distill, CONFIG.eval
EPISODES, STEPS = 3, 20


def synthetic_demos(object_name: str, seed: int) -> Demonstrations:
    """Random transitions with the simulator's shapes; only their shapes matter here."""
    env = make_env(object_name, PHYSICS)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    env.close()
    rng = np.random.default_rng(seed)
    n = EPISODES * STEPS
    actions = rng.uniform(-1, 1, (n, act_dim)).astype(np.float32)
    return Demonstrations(
        object_name=object_name,
        obs=rng.normal(size=(n, obs_dim)).astype(np.float32),
        actions=actions,
        action_mean=np.clip(actions + 0.1, -1, 1).astype(np.float32),
        action_log_std=np.full((n, act_dim), -1.0, dtype=np.float32),
        rewards=rng.normal(size=n).astype(np.float32),
        episode=np.repeat(np.arange(EPISODES), STEPS),
        episode_return=rng.normal(size=EPISODES),
        episode_score=rng.normal(size=EPISODES),
    )


@pytest.fixture(scope="module")
def demo_paths(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    directory = tmp_path_factory.mktemp("demos")
    paths = []
    for k, name in enumerate(OBJECTS):
        path = directory / f"{name}.h5"
        write_demos(path, synthetic_demos(name, k), {"seed": 0})
        paths.append(path)
    return paths


@pytest.fixture(scope="module")
def replay_run(demo_paths: list[Path], tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("ReplayRP")
    return run_stream(demo_paths, "ReplayRP", 1, "kl", 0, DISTILL, EVAL, PHYSICS, out, code="c0de")


def test_run_stream_writes_every_file(replay_run, demo_paths: list[Path]) -> None:
    files = replay_run.files
    assert [p.name for p in files.students_after] == [
        student_after_name(0, "cube"),
        student_after_name(1, "rect"),
    ]
    for path in (
        files.student,
        files.scores,
        files.train_log,
        files.meta,
        files.timing,
        *files.students_after,
    ):
        assert path.is_file(), path
    assert not list(files.scores.parent.glob(".*")), "temporary files left behind"
    assert replay_run.scores.shape == (len(OBJECTS), len(OBJECTS))
    assert np.all(np.isfinite(replay_run.scores))

    matrix = read_scores(files.scores)
    assert matrix.experiences == OBJECTS and matrix.objects == OBJECTS
    np.testing.assert_array_equal(matrix.scores, replay_run.scores)
    assert read_stream_scores(files.scores, OBJECTS).shape == (2, 2)
    with pytest.raises(ValueError, match="expected"):
        read_stream_scores(files.scores, ("rect", "cube"))

    log_lines = files.train_log.read_text().splitlines()
    assert log_lines[0] == "experience,trained_on,epoch,loss,samples"
    timing = json.loads(files.timing.read_text())
    assert timing["wall_s"] > 0 and all(e["seconds"] > 0 for e in timing["epochs"])
    assert len(log_lines) == 1 + len(OBJECTS) * DISTILL.epochs

    meta = json.loads(files.meta.read_text())
    provenance = meta["provenance"]
    assert provenance["code_hash"] == "c0de"
    assert provenance["config"]["memory_size"] == 1
    assert provenance["config"]["memory_episodes"] == 1  # the share 1/1000 of 3, at least 1
    assert provenance["inputs"] == {
        Path(os.path.relpath(p, files.meta.parent)).as_posix(): sha256_file(p) for p in demo_paths
    }
    assert meta["seeds"]["student"] == RunSeeds.derive(0, 2, EVAL.seed).student
    # M = 1 episode holds 100 transitions: all 60 of cube, replayed while training on rect.
    assert meta["training_transitions"] == [
        {"current": EPISODES * STEPS, "memory": 0},
        {"current": EPISODES * STEPS, "memory": EPISODES * STEPS},
    ]


def test_student_loads_with_ppo(replay_run) -> None:
    model = PPO.load(replay_run.files.student, device="cpu")
    obs = np.zeros(model.observation_space.shape, dtype=np.float32)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (8,)


def test_same_inputs_give_identical_scores(
    replay_run, demo_paths: list[Path], tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger="cpd.distill")
    again = run_stream(
        demo_paths, "ReplayRP", 1, "kl", 0, DISTILL, EVAL, PHYSICS, tmp_path, code="c0de"
    )
    assert again.files.scores.read_bytes() == replay_run.files.scores.read_bytes()
    progress = [r.getMessage() for r in caplog.records if "ETA" in r.getMessage()]
    assert len(progress) == len(OBJECTS) * (DISTILL.epochs + 1)
    assert any("sigma* = 1e-06, so values of order 1e12" in r.getMessage() for r in caplog.records)


@pytest.fixture(scope="module")
def first(demo_paths: list[Path], tmp_path_factory: pytest.TempPathFactory) -> FirstExperience:
    out = tmp_path_factory.mktemp("first")
    return run_first_experience(demo_paths, "kl", 0, DISTILL, EVAL, PHYSICS, out, code="c0de")


def _strategy_run(strategy: str, demo_paths: list[Path], out: Path, run: int = 0, **kwargs):
    memory_size = 1 if strategy in REPLAY_STRATEGIES else None
    return run_stream(
        demo_paths,
        strategy,
        memory_size,
        "kl",
        run,
        DISTILL,
        EVAL,
        PHYSICS,
        out,
        code="c0de",
        **kwargs,
    )


def _same_results(a, b) -> None:
    """Two runs wrote the same results, bit for bit (timings and provenance aside)."""
    for name in ("scores", "episodes", "train_log", "student"):
        assert getattr(a.files, name).read_bytes() == getattr(b.files, name).read_bytes(), name
    for x, y in zip(a.files.students_after, b.files.students_after, strict=True):
        assert x.read_bytes() == y.read_bytes(), x.name
    meta_a, meta_b = (json.loads(r.files.meta.read_text()) for r in (a, b))
    for key in ("seeds", "training_transitions", "students_sha256"):
        assert meta_a[key] == meta_b[key], key


@pytest.mark.parametrize(
    "strategy",
    [
        pytest.param(s, marks=() if s == "ReplayRP" else pytest.mark.slow)
        for s in FIRST_SHARED_STRATEGIES
    ],
)
def test_a_shared_first_experience_gives_the_same_run(
    strategy: str,
    first: FirstExperience,
    replay_run,
    demo_paths: list[Path],
    tmp_path: Path,
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level(logging.INFO, logger="cpd.distill")
    alone = (
        replay_run
        if strategy == "ReplayRP"
        else _strategy_run(strategy, demo_paths, tmp_path / "a")
    )
    shared = _strategy_run(strategy, demo_paths, tmp_path / "shared", first=first)
    _same_results(alone, shared)
    assert any("is the shared first experience" in r.getMessage() for r in caplog.records)
    inputs = json.loads(shared.files.meta.read_text())["provenance"]["inputs"]
    assert {Path(k).name for k in inputs} >= {"first.json", first.student.name}
    epochs = json.loads(shared.files.timing.read_text())["epochs"]
    assert {e["experience"] for e in epochs} == {1}, "the first experience was timed by its job"


def test_first_experience_files_are_deterministic(
    first: FirstExperience, demo_paths: list[Path], tmp_path: Path
) -> None:
    again = run_first_experience(demo_paths, "kl", 0, DISTILL, EVAL, PHYSICS, tmp_path, code="c0de")
    assert again.record.read_bytes() == first.record.read_bytes()
    assert again.student.read_bytes() == first.student.read_bytes()
    assert first.trained_on == "cube" and first.objects == OBJECTS
    assert len(first.scores) == len(OBJECTS) and len(first.train_log) == DISTILL.epochs


def test_strategies_that_share_train_on_the_first_experience_alone(
    demo_paths: list[Path],
) -> None:
    experience = synthetic_demos("cube", 0)
    for name, cls in STRATEGIES.items():
        strategy = cls.build(memory_episodes=1, episode_length=STEPS, seed=0, priority="return")
        data = strategy.training_data(experience)
        alone = (
            data.memory is None
            and data.penalty is None
            and np.array_equal(data.current.obs, Transitions.from_demonstrations(experience).obs)
        )
        assert alone == cls.shares_first_experience or name == "Joint", name
    assert "ReplayEX" not in FIRST_SHARED_STRATEGIES and "Joint" not in FIRST_SHARED_STRATEGIES


def test_a_shared_first_experience_is_refused_where_it_does_not_hold(
    first: FirstExperience,
    demo_paths: list[Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    with pytest.raises(ValueError, match="does not train on its first experience alone"):
        _strategy_run("ReplayEX", demo_paths, tmp_path, first=first)
    with pytest.raises(ValueError, match=r"other settings .*\(run differ\)"):
        _strategy_run("Naive", demo_paths, tmp_path, run=1, first=first)
    # A class that claims to share but trains on something else fails before training.
    monkeypatch.setattr(ReplayEX, "shares_first_experience", True)
    monkeypatch.setattr(
        "cpd.distill.run.FIRST_SHARED_STRATEGIES", (*FIRST_SHARED_STRATEGIES, "ReplayEX")
    )
    with pytest.raises(RuntimeError, match="set shares_first_experience = False"):
        _strategy_run("ReplayEX", demo_paths, tmp_path, first=first)


def test_a_shared_student_that_is_not_the_recorded_one_is_refused(
    first: FirstExperience, tmp_path: Path
) -> None:
    student = tmp_path / first.student.name
    save_student(make_student(*_spaces(), seed=1), student)
    with pytest.raises(ValueError, match="sha256 differs"):
        FirstExperience.load(first.record, student)


def _spaces():
    env = make_env("cube", PHYSICS)
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def test_joint_trains_once_and_scores_every_object(demo_paths: list[Path], tmp_path: Path) -> None:
    result = run_stream(
        demo_paths, "Joint", None, "mse", 0, DISTILL, EVAL, PHYSICS, tmp_path, code="c0de"
    )
    assert result.scores.shape == (1, len(OBJECTS))
    assert result.matrix.experiences == ("joint",)
    assert [p.name for p in result.files.students_after] == [student_after_name(0, "joint")]
    assert read_stream_scores(result.files.scores, OBJECTS, joint=True).shape == (1, 2)


@pytest.mark.parametrize(
    ("strategy", "memory_size", "message"),
    [
        ("Naive", 10, "keeps no memory"),
        ("Cumulative", 10, "keeps no memory"),
        ("Joint", 10, "keeps no memory"),
        ("ReplayBR", None, "needs a memory_size"),
        ("ReplayEX", 0, "needs a memory_size"),
    ],
)
def test_memory_size_only_for_replay(
    strategy: str, memory_size: int | None, message: str, tmp_path: Path
) -> None:
    with pytest.raises(ValueError, match=message):
        run_stream(
            [], strategy, memory_size, "kl", 0, DISTILL, EVAL, PHYSICS, tmp_path, code="c0de"
        )


def test_stream_rejects_repeated_objects(demo_paths: list[Path], tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="once in a stream"):
        run_stream(
            [demo_paths[0], demo_paths[0]],
            "Naive",
            None,
            "kl",
            0,
            DISTILL,
            EVAL,
            PHYSICS,
            tmp_path,
            code="c0de",
        )


@pytest.mark.parametrize(
    ("strategy", "dropped"),
    [
        ("Naive", {"loss", "priority"}),
        ("Joint", {"loss", "priority"}),
        ("ReplayBR", {"loss", "priority"}),
        ("ReplayRPR", {"loss"}),
    ],
)
def test_runs_depend_on_relevant_distill_settings_only(strategy: str, dropped: set[str]) -> None:
    settings = relevant_distill_settings(strategy, asdict(DISTILL))
    assert set(settings) == set(asdict(DISTILL)) - dropped
    config = distill_config_for(strategy, "nll", settings)
    assert config.loss == "nll" and config.epochs == DISTILL.epochs


def test_prioritised_strategy_needs_priority() -> None:
    with pytest.raises(ValueError, match="priority"):
        distill_config_for("ReplayRP", "kl", relevant_distill_settings("Naive", asdict(DISTILL)))


def test_seeds_derive_from_run_and_experience() -> None:
    first, second = RunSeeds.derive(0, 3, eval_seed=0), RunSeeds.derive(1, 3, eval_seed=0)
    assert first == RunSeeds.derive(0, 3, eval_seed=0)
    assert first.student != second.student and first.strategy != second.strategy
    assert len(set(first.trainer)) == 3
    # Common random numbers: every row of every run and the experts share episodes.
    assert first.evaluation == second.evaluation == (expert_evaluation_seed(0),) * 3
    assert RunSeeds.derive(0, 3, eval_seed=1).evaluation != first.evaluation
    assert RunSeeds.derive(0, 3, eval_seed=1).student == first.student


def test_scores_round_trip_bytes(tmp_path: Path) -> None:
    matrix = ScoreMatrix(OBJECTS, OBJECTS, np.array([[1.5, -0.0], [2.25, 3.0]]))
    write_scores(tmp_path / "a.csv", matrix)
    assert (tmp_path / "a.csv").read_text() == (
        "experience,trained_on,cube,rect\n0,cube,1.5,0.0\n1,rect,2.25,3.0\n"
    )
    np.testing.assert_array_equal(read_scores(tmp_path / "a.csv").scores, matrix.scores + 0.0)


def test_expert_scores(tmp_path: Path) -> None:
    env = make_env("cube", PHYSICS)
    model = make_student(env.observation_space, env.action_space, seed=0)
    env.close()
    model_path = save_student(model, tmp_path / "expert.zip")
    seed = expert_evaluation_seed(EVAL.seed)
    stats = evaluate_expert(model_path, "cube", 2, seed, PHYSICS)
    reference = evaluate_expert(model_path, "cube", 2, seed, PHYSICS.reference())
    write_expert_scores(tmp_path / "scores.csv", "cube", stats, reference, seed, reference)
    lines = (tmp_path / "scores.csv").read_text().splitlines()
    assert lines[0] == (
        "object,episode,reset_seed,return,score,length,return_reference,score_reference,"
        "upright_score,upright_score_reference,score_paper_physics,upright_score_paper_physics,"
        "in_hand_score,in_hand_score_reference"
    )
    assert len(lines) == 3
    assert read_expert_score(tmp_path / "scores.csv") == pytest.approx(stats.mean_score)
    assert read_expert_score(tmp_path / "scores.csv", "score_reference") == pytest.approx(
        reference.mean_score
    )
    assert read_expert_score(tmp_path / "scores.csv", "upright_score_reference") == pytest.approx(
        float(reference.upright_scores.mean())
    )
    in_hand = np.minimum(reference.scores, reference.upright_scores)
    assert read_expert_score(tmp_path / "scores.csv", "in_hand_score_reference") == pytest.approx(
        float(in_hand.mean()), abs=1e-4
    )


def test_reference_physics_is_the_authors_whatever_the_preset() -> None:
    fast = PhysicsConfig.from_dict(
        {
            "bullet_time_step": 0.001,
            "solver_iterations": 20,
            "reset_mode": "snapshot",
            "init_noise": 0.02,
            "reward": "paper",
            "gait_clock": [20],
        }
    )
    reference = fast.reference()
    assert (reference.bullet_time_step, reference.solver_iterations) == (0.0004, None)
    assert reference.gait_clock == (20,)  # the observation is the policy's, at any physics
    assert reference.reset_mode == "settle"
    assert (reference.init_noise, reference.reward) == (0.02, "paper")
    assert reference.reference() == reference


def _job_counts(output: str) -> dict[str, int]:
    """The ``job  count`` table of a Snakemake dry run."""
    return {rule: int(n) for rule, n in re.findall(r"^(\w+)\s+(\d+)$", output, re.MULTILINE)}


def test_dry_run_computes_baselines_once_for_every_memory_size(workflow_copy: Path) -> None:
    config = yaml.safe_load((REPO / "workflow" / "configs" / "smoke.yaml").read_text())
    config.update(memory_sizes=[10, 100], runs=2)
    (workflow_copy / "two_m.yaml").write_text(yaml.safe_dump(config))
    targets = ["results-smoke/tables/cpd_M10.csv", "results-smoke/tables/cpd_M100.csv"]
    result = snakemake(workflow_copy, *targets, "-n", "--configfile", "two_m.yaml")
    assert result.returncode == 0, result.stdout
    counts = _job_counts(result.stdout)
    replay = [s for s in config["strategies"] if s in REPLAY_STRATEGIES]
    without_m = [s for s in config["strategies"] if s not in REPLAY_STRATEGIES]
    assert without_m == ["Naive", "Cumulative", "LwF", "OnlineEWC"]
    assert counts["distill_baseline"] == len(without_m) * config["runs"]  # once for both M
    assert counts["distill_replay"] == len(replay) * 2 * config["runs"]
    assert counts["table_cpd"] == 2
    assert "results-smoke/cpd/Naive/kl/run1/scores.csv" in result.stdout
    assert "results-smoke/cpd/Naive/M" not in result.stdout
    assert "results-smoke/cpd/LwF/kl/run1/scores.csv" in result.stdout
