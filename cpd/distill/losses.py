"""Distillation losses on the student's diagonal Gaussian policy.

Every loss has the signature ``loss(mean, log_std, target) -> scalar``: ``mean`` and
``log_std`` are the student's Gaussian parameters, shape (B, A); ``target`` carries what
the expert did at the same B states. Each loss is summed over the A action dimensions
and averaged over the batch, so the trainer never needs to know which one it runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import torch

DETERMINISTIC_EXPERT_STD = 1e-6
"""sigma* of the paper's KL: a sampled expert action is treated as the mean of a Gaussian
this narrow, i.e. an (almost) deterministic expert."""

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


@dataclass(frozen=True)
class ExpertTargets:
    """What the expert did at a batch of states; every tensor has shape (B, A)."""

    actions: torch.Tensor  # a*, the sampled expert action
    action_mean: torch.Tensor  # mu_e, the expert Gaussian's mean
    action_log_std: torch.Tensor  # log sigma_e, the expert Gaussian's log-std


LossFn = Callable[[torch.Tensor, torch.Tensor, ExpertTargets], torch.Tensor]


def mse(mean: torch.Tensor, log_std: torch.Tensor, target: ExpertTargets) -> torch.Tensor:
    """||mu(s) - a*||^2: the student's mean action, not a sample, against the expert action.

    ``log_std`` is unused (it receives no gradient), kept for the common signature.
    """
    return (mean - target.actions).pow(2).sum(dim=-1).mean()


def nll(mean: torch.Tensor, log_std: torch.Tensor, target: ExpertTargets) -> torch.Tensor:
    """-log pi(a* | s) under the student's diagonal Gaussian (nats)."""
    z = (target.actions - mean) * torch.exp(-log_std)
    log_prob = -0.5 * z.pow(2) - log_std - _LOG_SQRT_2PI
    return -log_prob.sum(dim=-1).mean()


def _gaussian_kl(
    mean: torch.Tensor,
    log_std: torch.Tensor,
    other_mean: torch.Tensor,
    other_log_std: torch.Tensor,
) -> torch.Tensor:
    """KL(N(mean, std^2) || N(other_mean, other_std^2)) per dimension, shape (B, A)."""
    variance_ratio = torch.exp(2.0 * (log_std - other_log_std))
    scaled_gap = (mean - other_mean) * torch.exp(-other_log_std)
    return other_log_std - log_std + 0.5 * (variance_ratio + scaled_gap.pow(2)) - 0.5


def kl(mean: torch.Tensor, log_std: torch.Tensor, target: ExpertTargets) -> torch.Tensor:
    """KL(pi(.|s) || N(a*, sigma*^2)) with sigma* = 1e-6, the paper's closed form.

    Per dimension: log(sigma*/sigma) + (sigma^2 + (mu - a*)^2) / (2 sigma*^2) - 1/2.
    Its scale is ~1e12 because of sigma*; Adadelta, the default optimiser, is insensitive
    to that scale.
    """
    expert_log_std = torch.full_like(mean, math.log(DETERMINISTIC_EXPERT_STD))
    return _gaussian_kl(mean, log_std, target.actions, expert_log_std).sum(dim=-1).mean()


def kl_exact(mean: torch.Tensor, log_std: torch.Tensor, target: ExpertTargets) -> torch.Tensor:
    """KL(pi(.|s) || N(mu_e, sigma_e^2)) against the stored expert Gaussian."""
    divergence = _gaussian_kl(mean, log_std, target.action_mean, target.action_log_std)
    return divergence.sum(dim=-1).mean()


LOSSES: dict[str, LossFn] = {"mse": mse, "nll": nll, "kl": kl, "kl_exact": kl_exact}


def get_loss(name: str) -> LossFn:
    """The loss registered under ``name`` (a key of ``LOSSES``)."""
    try:
        return LOSSES[name]
    except KeyError:
        raise ValueError(f"unknown loss {name!r}; valid losses: {', '.join(LOSSES)}") from None
