"""Distillation throughput: cpd's trainer against a plain PyTorch loop.

Both train the experts' actor shape (262 -> [64, 64] tanh -> 8) with Adadelta (lr 1.0),
minibatch 100 and the MSE loss on the same synthetic transitions, one thread. Prints the
samples/s of each and their ratio (cpd / plain; 1.0 means no overhead).

    python benchmarks/distill_speed.py --transitions 100000 --epochs 1 --repeats 5
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch

from cpd.distill.strategies import TrainingData, Transitions
from cpd.distill.student import make_student
from cpd.distill.trainer import distill

OBS_DIM, ACT_DIM, BATCH_SIZE = 262, 8, 100


def synthetic_transitions(n_transitions: int, seed: int) -> Transitions:
    """Random observations with actions from a fixed random linear map, clipped to [-1, 1]."""
    rng = np.random.default_rng(seed)
    obs = rng.standard_normal((n_transitions, OBS_DIM), dtype=np.float32)
    weights = rng.standard_normal((OBS_DIM, ACT_DIM), dtype=np.float32) / np.sqrt(OBS_DIM)
    actions = np.clip(obs @ weights, -1.0, 1.0)
    log_std = np.full_like(actions, -1.0)
    return Transitions(obs, actions, actions.copy(), log_std)


def cpd_samples_per_s(data: Transitions, epochs: int) -> float:
    """Throughput of ``cpd.distill.trainer.distill`` on an SB3 PPO student."""
    observation_space = gym.spaces.Box(-np.inf, np.inf, (OBS_DIM,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (ACT_DIM,), np.float32)
    student = make_student(observation_space, action_space, seed=0)
    start = time.perf_counter()
    distill(student, TrainingData(data), "mse", epochs=epochs, batch_size=BATCH_SIZE, seed=0)
    return epochs * data.n_transitions / (time.perf_counter() - start)


def plain_actor(obs_dim: int = OBS_DIM, act_dim: int = ACT_DIM) -> torch.nn.Sequential:
    """The experts' actor shape as a bare nn.Sequential: obs -> [64, 64] tanh -> actions."""
    torch.manual_seed(0)
    return torch.nn.Sequential(
        torch.nn.Linear(obs_dim, 64),
        torch.nn.Tanh(),
        torch.nn.Linear(64, 64),
        torch.nn.Tanh(),
        torch.nn.Linear(64, act_dim),
    )


def plain_samples_per_s(data: Transitions, epochs: int) -> float:
    """Throughput of the textbook loop: an nn.Sequential, randperm, index, step."""
    net = plain_actor()
    optimizer = torch.optim.Adadelta(net.parameters(), lr=1.0)
    obs = torch.from_numpy(data.obs)
    actions = torch.from_numpy(data.actions)
    generator = torch.Generator().manual_seed(0)
    start = time.perf_counter()
    for _ in range(epochs):
        permutation = torch.randperm(data.n_transitions, generator=generator)
        for rows in torch.split(permutation, BATCH_SIZE):
            loss = (net(obs[rows]) - actions[rows]).pow(2).sum(dim=-1).mean()
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
    return epochs * data.n_transitions / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--transitions", type=int, default=100_000)
    parser.add_argument("--epochs", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=5, help="alternating runs of each")
    args = parser.parse_args()
    torch.set_num_threads(1)
    data = synthetic_transitions(args.transitions, seed=0)
    # Alternate the two and keep each one's best run, so that load from other processes on
    # a shared machine penalises neither more than the other.
    plain, cpd = 0.0, 0.0
    for _ in range(args.repeats):
        plain = max(plain, plain_samples_per_s(data, args.epochs))
        cpd = max(cpd, cpd_samples_per_s(data, args.epochs))
    print(
        f"transitions {args.transitions}, epochs {args.epochs}, batch {BATCH_SIZE}, "
        f"best of {args.repeats}, 1 thread"
    )
    print(f"plain PyTorch loop: {plain:10.0f} samples/s")
    print(f"cpd trainer:        {cpd:10.0f} samples/s")
    print(f"ratio cpd / plain:  {cpd / plain:10.3f}")


if __name__ == "__main__":
    main()
