"""The student and the distillation loop, without physics."""

import logging

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO

from cpd.demos.format import Demonstrations
from cpd.distill.strategies import TrainingData, Transitions, make_strategy
from cpd.distill.student import actor_parameters, make_student, policy_gaussian, save_student
from cpd.distill.trainer import EpochLog, distill, minibatch_rows

OBS_DIM, ACT_DIM, T = 4, 2, 10
OBSERVATION_SPACE = gym.spaces.Box(-np.inf, np.inf, (OBS_DIM,), np.float32)
ACTION_SPACE = gym.spaces.Box(-1.0, 1.0, (ACT_DIM,), np.float32)
# Both tasks map the same kind of state x to opposite actions, +-tanh(x W); only the last
# observation (a task flag, +1 or -1) tells them apart, as the object one-hot does.
W = np.array([[1.0, -0.5], [0.5, 1.0], [-1.0, 0.5]], np.float32)


@pytest.fixture(autouse=True)
def one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def make_task(name: str, flag: float, n_episodes: int, seed: int) -> Demonstrations:
    rng = np.random.default_rng(seed)
    n = n_episodes * T
    x = rng.standard_normal((n, OBS_DIM - 1)).astype(np.float32)
    obs = np.concatenate([x, np.full((n, 1), flag, np.float32)], axis=1)
    actions = (flag * np.tanh(x @ W)).astype(np.float32)
    return Demonstrations(
        object_name=name,
        obs=obs,
        actions=actions,
        action_mean=actions.copy(),
        action_log_std=np.full_like(actions, -2.0),
        rewards=np.zeros(n, np.float32),
        episode=np.repeat(np.arange(n_episodes), T),
        episode_return=np.arange(n_episodes, dtype=np.float64),
        episode_score=np.arange(n_episodes, dtype=np.float64),
    )


def action_error(student: PPO, experience: Demonstrations) -> float:
    """Mean over states of ||mu(s) - a*||^2, the student's deterministic action error."""
    with torch.no_grad():
        mean, _ = policy_gaussian(student.policy, torch.from_numpy(experience.obs))
    return float(((mean.numpy() - experience.actions) ** 2).sum(axis=1).mean())


def test_policy_gaussian_is_what_predict_uses():
    student = make_student(OBSERVATION_SPACE, ACTION_SPACE, seed=0)
    obs = np.random.default_rng(0).standard_normal((16, OBS_DIM)).astype(np.float32) * 5
    mean, log_std = policy_gaussian(student.policy, torch.from_numpy(obs))
    distribution = student.policy.get_distribution(torch.from_numpy(obs)).distribution
    torch.testing.assert_close(mean, distribution.mean, rtol=0, atol=0)
    torch.testing.assert_close(log_std.exp(), distribution.stddev)
    assert log_std.shape == (16, ACT_DIM) and torch.all(log_std == 0)  # SB3's log_std init
    actions, _ = student.predict(obs, deterministic=True)
    np.testing.assert_array_equal(actions, np.clip(mean.detach().numpy(), -1, 1))


def test_saved_student_loads_with_ppo_load_and_predicts_the_same(tmp_path):
    student = make_student(OBSERVATION_SPACE, ACTION_SPACE, seed=3)
    distill(student, TrainingData(Transitions.from_demonstrations(make_task("a", 1, 4, 0))))
    path = save_student(student, tmp_path / "students" / "student.zip")
    loaded = PPO.load(path)
    obs = np.random.default_rng(1).standard_normal((32, OBS_DIM)).astype(np.float32)
    expected, _ = student.predict(obs, deterministic=True)
    actual, _ = loaded.predict(obs, deterministic=True)
    np.testing.assert_array_equal(actual, expected)
    with pytest.raises(ValueError, match=r"\.zip"):
        save_student(student, tmp_path / "student.pt")


def test_same_seed_gives_bit_identical_weights_other_seed_does_not():
    task, memory = make_task("a", 1, 6, 0), make_task("b", -1, 2, 1)
    data = TrainingData(
        Transitions.from_demonstrations(task), Transitions.from_demonstrations(memory)
    )

    def train(seed: int) -> list[torch.Tensor]:
        student = make_student(OBSERVATION_SPACE, ACTION_SPACE, seed=0)
        distill(student, data, "nll", epochs=2, batch_size=10, seed=seed)
        return [p.detach().clone() for p in student.policy.parameters()]

    first, second, other = train(5), train(5), train(6)
    assert all(torch.equal(a, b) for a, b in zip(first, second, strict=True))
    assert not all(torch.equal(a, b) for a, b in zip(first, other, strict=True))


def test_distill_trains_the_actor_only_and_reports_each_epoch(caplog):
    student = make_student(OBSERVATION_SPACE, ACTION_SPACE, seed=0)
    actor = {id(p) for p in actor_parameters(student.policy)}
    before = {name: p.detach().clone() for name, p in student.policy.named_parameters()}
    records: list[EpochLog] = []
    data = TrainingData(Transitions.from_demonstrations(make_task("a", 1, 5, 0)))
    with caplog.at_level(logging.INFO, logger="cpd.distill.trainer"):
        losses = distill(
            student, data, "kl_exact", epochs=3, batch_size=16, on_epoch=records.append
        )
    assert len(losses) == 3 and losses[-1] < losses[0]
    assert [r.epoch for r in records] == [1, 2, 3]
    assert [r.mean_loss for r in records] == losses
    assert all(r.samples == 50 and r.samples_per_s > 0 for r in records)
    assert sum("epoch 3/3" in message for message in caplog.messages) == 1
    for name, p in student.policy.named_parameters():
        changed = not torch.equal(p, before[name])
        assert changed == (id(p) in actor), name


def test_minibatches_cover_current_once_and_split_half_memory():
    generator = torch.Generator().manual_seed(0)
    n_current, n_memory = 23, 7
    batches = minibatch_rows(n_current, n_memory, batch_size=10, generator=generator)
    current = torch.cat([b[: b.shape[0] // 2] for b in batches])
    memory = torch.cat([b[b.shape[0] // 2 :] for b in batches])
    assert sorted(current.tolist()) == list(range(n_current))
    assert all(memory >= n_current) and all(memory < n_current + n_memory)
    assert [b.shape[0] for b in batches] == [10, 10, 10, 10, 6]  # 5 current + 5 memory
    counts = torch.bincount(memory - n_current, minlength=n_memory)
    assert counts.max() - counts.min() <= 1  # 23 replays spread over 7 rows: 3 or 4 each
    plain = minibatch_rows(n_current, 0, batch_size=10, generator=generator)
    assert sorted(torch.cat(plain).tolist()) == list(range(n_current))
    with pytest.raises(ValueError, match="odd"):
        minibatch_rows(n_current, n_memory, batch_size=9, generator=generator)


def test_unknown_optimizer_and_loss_raise():
    student = make_student(OBSERVATION_SPACE, ACTION_SPACE, seed=0)
    data = TrainingData(Transitions.from_demonstrations(make_task("a", 1, 1, 0)))
    with pytest.raises(ValueError, match="adadelta, adam, sgd"):
        distill(student, data, optimizer="rmsprop")
    with pytest.raises(ValueError, match="valid losses"):
        distill(student, data, loss="huber")


@pytest.mark.parametrize("optimizer, lr", [("adam", 1e-2), ("sgd", 0.1)])
def test_other_optimizers_reduce_the_loss(optimizer, lr):
    student = make_student(OBSERVATION_SPACE, ACTION_SPACE, seed=0)
    data = TrainingData(Transitions.from_demonstrations(make_task("a", 1, 5, 0)))
    losses = distill(student, data, epochs=5, batch_size=10, optimizer=optimizer, lr=lr)
    assert losses[-1] < 0.5 * losses[0]


def test_naive_forgets_the_first_task_while_cumulative_and_replay_keep_it():
    task_a, task_b = make_task("a", 1.0, 20, seed=0), make_task("b", -1.0, 20, seed=1)
    held_out_a = make_task("a", 1.0, 20, seed=2)
    errors = {}
    for name in ["Naive", "Cumulative", "ReplayBR"]:
        strategy = make_strategy(name, memory_episodes=5, episode_length=T, seed=0)
        student = make_student(OBSERVATION_SPACE, ACTION_SPACE, seed=0)
        for experience in (task_a, task_b):
            data = strategy.training_data(experience)
            distill(student, data, "mse", epochs=20, batch_size=20, seed=0)
            strategy.update(experience)
        errors[name] = (action_error(student, held_out_a), action_error(student, task_b))
    # Untrained or forgotten, the error is ~E||2 tanh(xW)||^2 ~ 4; learned, it is < 0.05.
    assert errors["Naive"][0] > 2.0, errors
    for name in ["Cumulative", "ReplayBR"]:
        assert errors[name][0] < 0.2, (name, errors)
    assert all(error_b < 0.2 for _, error_b in errors.values()), errors


def _stream(strategy_name: str, tasks: list[Demonstrations]) -> tuple[PPO, list[np.ndarray]]:
    """A student trained on ``tasks`` in turn under ``strategy_name`` (MSE, as run_stream
    calls a strategy); with the student's mean on the last task's states before it."""
    student = make_student(OBSERVATION_SPACE, ACTION_SPACE, seed=0)
    strategy = make_strategy(strategy_name, episode_length=T)
    before = []
    for i, task in enumerate(tasks):
        with torch.no_grad():
            before.append(policy_gaussian(student.policy, torch.from_numpy(task.obs))[0].numpy())
        distill(student, strategy.training_data(task), "mse", epochs=40, batch_size=20, seed=i)
        strategy.observe(student, "mse")
        strategy.update(task)
    return student, before


def test_lwf_keeps_the_previous_students_answers_on_the_new_states_without_storing_data():
    """Li and Hoiem's effect: on the new task's states the LwF student's actions lie between
    the new expert's and the previous student's (MSE with equal weights: near their mean),
    where Naive follows the new expert alone; and it forgets the old task less."""
    first, second = make_task("a", 1.0, 20, seed=0), make_task("b", -1.0, 20, seed=1)
    naive, _ = _stream("Naive", [first, second])
    lwf, before = _stream("LwF", [first, second])
    previous = before[1]  # the student after task a, on task b's states
    with torch.no_grad():
        naive_b = policy_gaussian(naive.policy, torch.from_numpy(second.obs))[0].numpy()
        lwf_b = policy_gaussian(lwf.policy, torch.from_numpy(second.obs))[0].numpy()

    def gap(x, y):
        return float(((x - y) ** 2).sum(axis=1).mean())

    assert gap(lwf_b, previous) < 0.5 * gap(naive_b, previous)
    assert gap(lwf_b, second.actions) > 2 * gap(naive_b, second.actions)
    midpoint = (previous + second.actions) / 2
    assert gap(lwf_b, midpoint) < 0.25 * gap(naive_b, midpoint)
    assert action_error(lwf, first) < action_error(naive, first)
    assert make_strategy("LwF").memory == () and make_strategy("LwF").stores == "parameters"


def test_output_curvature_is_each_losses_second_derivative_at_the_students_own_answer():
    """The Gauss-Newton weights EWC's Fisher uses: MSE 2 on the mean (nothing on the
    log-std), NLL 1/sigma^2, the paper's KL 1/sigma*^2 and 2 sigma^2/sigma*^2."""
    from cpd.distill.ewc import output_curvature
    from cpd.distill.losses import DETERMINISTIC_EXPERT_STD, get_loss

    mean = torch.tensor([[0.3, -1.2], [0.0, 2.0]])
    log_std = torch.tensor([[-0.5, 0.2], [-0.5, 0.2]])
    variance = torch.exp(2 * log_std)
    expected = {
        "mse": (torch.full_like(mean, 2.0), torch.zeros_like(mean)),
        "nll": (1 / variance, torch.zeros_like(mean)),
        "kl": (
            torch.full_like(mean, DETERMINISTIC_EXPERT_STD**-2),
            2 * variance / DETERMINISTIC_EXPERT_STD**2,
        ),
    }
    for name, (h_mean, h_log_std) in expected.items():
        got_mean, got_log_std = output_curvature(get_loss(name), mean, log_std)
        torch.testing.assert_close(got_mean, h_mean, rtol=1e-4, atol=1e-6, msg=name)
        torch.testing.assert_close(got_log_std, h_log_std, rtol=1e-4, atol=1e-6, msg=name)


def test_diagonal_fisher_equals_the_per_state_derivatives_one_by_one():
    """The vectorised Jacobians against a loop of autograd calls, one state and one action
    at a time: F_i = mean_x sum_j h_j (d mu_j / d theta_i)^2 under NLL (h = 1/sigma^2)."""
    from cpd.distill.ewc import diagonal_fisher
    from cpd.distill.losses import nll

    student = make_student(OBSERVATION_SPACE, ACTION_SPACE, seed=1)
    with torch.no_grad():
        student.policy.log_std.copy_(torch.tensor([-0.5, 0.3]))
    obs = make_task("a", 1.0, 7, seed=3).obs[:67]  # not a multiple of the chunk
    fisher = diagonal_fisher(student.policy, obs, nll)
    parameters = actor_parameters(student.policy)
    expected = [torch.zeros_like(p) for p in parameters]
    weights = torch.exp(-2 * student.policy.log_std.detach())
    for state in torch.from_numpy(obs):
        mean, _ = policy_gaussian(student.policy, state.reshape(1, -1))
        for j in range(ACT_DIM):
            grads = torch.autograd.grad(
                mean[0, j], parameters, retain_graph=True, allow_unused=True
            )
            for total, grad in zip(expected, grads, strict=True):
                if grad is not None:
                    total += weights[j] * grad.pow(2) / len(obs)
    for got, want in zip(fisher, expected, strict=True):
        torch.testing.assert_close(got, want, rtol=1e-4, atol=1e-7)


def test_online_ewc_holds_the_first_task_by_its_penalty_and_is_naive_without_it():
    """Kirkpatrick et al.'s effect on the toy stream: the Fisher-weighted pull towards the
    first task's parameters keeps that task (error under half of Naive's) at the cost of
    the second (learned less well than by Naive); with lambda = 0 the run is Naive's, bit
    for bit; nothing but parameters is kept."""
    from cpd.distill.ewc import OnlineEWC

    first, second = make_task("a", 1.0, 20, seed=0), make_task("b", -1.0, 20, seed=1)
    held_out = make_task("a", 1.0, 20, seed=2)
    naive, _ = _stream("Naive", [first, second])
    ewc, _ = _stream("OnlineEWC", [first, second])
    assert action_error(ewc, held_out) < 0.5 * action_error(naive, held_out)
    assert action_error(ewc, second) > action_error(naive, second)

    student = make_student(OBSERVATION_SPACE, ACTION_SPACE, seed=0)
    free = OnlineEWC(seed=0, strength=0.0)
    for i, task in enumerate([first, second]):
        distill(student, free.training_data(task), "mse", epochs=40, batch_size=20, seed=i)
        free.observe(student, "mse")
        free.update(task)
    pairs = zip(actor_parameters(student.policy), actor_parameters(naive.policy), strict=True)
    for got, want in pairs:
        torch.testing.assert_close(got, want, rtol=0, atol=0)
    assert free.memory == () and OnlineEWC.stores == "parameters"
