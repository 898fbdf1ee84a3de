"""Supervised distillation of a PPO student on expert transitions.

The loop in ``distill`` is the whole algorithm, CleanRL style: shuffle row indices, cut
them into minibatches, run the student's Gaussian on the observations, take the loss
against the expert's targets, step the optimiser. Data live as tensors in memory and
minibatches are gathered by index, never sample by sample.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import torch
from stable_baselines3 import PPO

from cpd.distill.losses import ExpertTargets, LossFn, get_loss
from cpd.distill.strategies import TrainingData, Transitions
from cpd.distill.student import actor_parameters, policy_gaussian

logger = logging.getLogger(__name__)

GATHER_BATCHES = 64
"""Minibatches gathered from the data at once (64 x 100 rows x 262 floats: 6.7 MB)."""

OPTIMIZERS: dict[str, type[torch.optim.Optimizer]] = {
    "adadelta": torch.optim.Adadelta,
    "adam": torch.optim.Adam,
    "sgd": torch.optim.SGD,
}


@dataclass(frozen=True)
class EpochLog:
    """Progress after one epoch of distillation."""

    epoch: int  # 1-based
    mean_loss: float  # loss averaged over the epoch's samples
    samples: int  # transitions trained on this epoch, replayed ones included
    seconds: float  # wall-clock time of the epoch

    @property
    def samples_per_s(self) -> float:
        return self.samples / self.seconds if self.seconds > 0 else float("inf")


def make_optimizer(
    name: str, parameters: Iterable[torch.nn.Parameter], lr: float
) -> torch.optim.Optimizer:
    """The optimiser registered under ``name`` (a key of ``OPTIMIZERS``), other settings
    at PyTorch's defaults."""
    if name not in OPTIMIZERS:
        raise ValueError(f"unknown optimizer {name!r}; valid optimizers: {', '.join(OPTIMIZERS)}")
    return OPTIMIZERS[name](parameters, lr=lr)


def minibatch_rows(
    n_current: int, n_memory: int, batch_size: int, generator: torch.Generator
) -> list[torch.Tensor]:
    """One epoch's minibatches as rows of the stacked data [current; memory].

    Every current row appears exactly once, in a random order. Without memory
    (``n_memory == 0``) a minibatch is ``batch_size`` current rows. With memory, a minibatch
    is ``batch_size / 2`` current rows followed by as many memory rows, drawn from
    back-to-back random permutations of the memory so every memory row is replayed equally
    often (to within one); the last minibatch may be smaller, still half and half.
    """
    current = torch.randperm(n_current, generator=generator)
    if n_memory == 0:
        return list(torch.split(current, batch_size))
    if batch_size < 2 or batch_size % 2:
        raise ValueError(f"replay splits each minibatch in half: batch_size {batch_size} is odd")
    n_permutations = -(-n_current // n_memory)
    memory = torch.cat(
        [torch.randperm(n_memory, generator=generator) for _ in range(n_permutations)]
    )
    memory = memory[:n_current] + n_current
    half = batch_size // 2
    return [
        torch.cat(pair)
        for pair in zip(torch.split(current, half), torch.split(memory, half), strict=True)
    ]


def _stack(parts: list[Transitions], field: str, device: torch.device) -> torch.Tensor:
    """One field of the parts, stacked as a float32 tensor on ``device``.

    A single float32 part on the CPU is shared with numpy, not copied: Cumulative's data
    can be several hundred MB.
    """
    arrays = [torch.as_tensor(getattr(p, field), dtype=torch.float32) for p in parts]
    stacked = arrays[0] if len(arrays) == 1 else torch.cat(arrays)
    return stacked.to(device)


def distill(
    student: PPO,
    data: TrainingData,
    loss: str | LossFn = "mse",
    epochs: int = 10,
    batch_size: int = 100,
    optimizer: str = "adadelta",
    lr: float = 1.0,
    seed: int = 0,
    on_epoch: Callable[[EpochLog], None] | None = None,
) -> list[float]:
    """Train the student's actor on ``data`` by supervised learning, in place.

    ``loss`` is a name in ``cpd.distill.losses.LOSSES`` or a loss function; ``optimizer``
    one of ``OPTIMIZERS`` (the authors: Adadelta, lr 1.0, 10 epochs, minibatch 100). The
    minibatch order comes from a torch generator seeded with ``seed``, so on one thread the
    same student, data and seed give bit-identical weights. Each epoch is logged (INFO) and
    passed to ``on_epoch``. Returns the mean loss of each epoch (``data.penalty``, when set,
    is added to every minibatch's loss and counted in it).
    """
    loss_fn = get_loss(loss) if isinstance(loss, str) else loss
    if data.current.n_transitions == 0:
        raise ValueError("nothing to distil: the current training data has no transitions")
    if batch_size < 1:
        raise ValueError(f"batch_size must be positive, got {batch_size}")
    policy = student.policy
    parts = [data.current] if data.memory is None else [data.current, data.memory]
    obs = _stack(parts, "obs", policy.device)
    actions = _stack(parts, "actions", policy.device)
    action_mean = _stack(parts, "action_mean", policy.device)
    action_log_std = _stack(parts, "action_log_std", policy.device)
    targets = (actions, action_mean, action_log_std)
    n_current = data.current.n_transitions
    n_memory = obs.shape[0] - n_current
    penalty = data.penalty

    optim = make_optimizer(optimizer, actor_parameters(policy), lr)
    generator = torch.Generator().manual_seed(seed)
    policy.set_training_mode(True)
    epoch_losses: list[float] = []
    for epoch in range(1, epochs + 1):
        start = time.perf_counter()
        loss_sum, n_samples = 0.0, 0
        batches = minibatch_rows(n_current, n_memory, batch_size, generator)
        for first in range(0, len(batches), GATHER_BATCHES):
            group = batches[first : first + GATHER_BATCHES]
            rows = torch.cat(group)
            # One gather per group of minibatches; each minibatch is then a view.
            fields = [torch.index_select(x, 0, rows) for x in (obs, *targets)]
            offset = 0
            for size in (b.shape[0] for b in group):
                o, a, m, s = (x[offset : offset + size] for x in fields)
                offset += size
                mean, log_std = policy_gaussian(policy, o)
                batch_loss = loss_fn(mean, log_std, ExpertTargets(a, m, s))
                if penalty is not None:
                    batch_loss = batch_loss + penalty(policy)
                optim.zero_grad(set_to_none=True)
                batch_loss.backward()
                optim.step()
                loss_sum += batch_loss.item() * size
                n_samples += size
        record = EpochLog(epoch, loss_sum / n_samples, n_samples, time.perf_counter() - start)
        epoch_losses.append(record.mean_loss)
        logger.info(
            "epoch %d/%d  loss %.6g  %.0f samples/s",
            epoch,
            epochs,
            record.mean_loss,
            record.samples_per_s,
        )
        if on_epoch is not None:
            on_epoch(record)
    policy.set_training_mode(False)
    return epoch_losses
