"""Online EWC for policy distillation: a penalty on the student's parameters, no demonstration kept.

Elastic weight consolidation (Kirkpatrick et al. 2017, "Overcoming catastrophic forgetting
in neural networks", PNAS 114(13)) adds to a new task's loss a quadratic pull towards the
parameters learned before, each weighted by its diagonal Fisher information. The online
form (Schwarz et al. 2018, "Progress & Compress", ICML, section 2.2) keeps one anchor, the
parameters after the latest task, and one running importance ``F~_k = gamma F~_{k-1} +
F_k``; training on task k+1 minimises ``loss + (lambda / 2) sum_i F~_k,i (theta_i -
theta*_k,i)^2``.

``F_k`` is the diagonal Fisher in its generalised Gauss-Newton form for the run's own
loss: ``E_x[J(x)^T H(x) J(x)]``, with ``J`` the Jacobian of the student's Gaussian (mean,
log-std) in its parameters at state x and ``H`` the curvature of the run's loss in those
outputs when its target is the student's own Gaussian. For a likelihood loss this is the
Fisher (Martens 2020, "New insights and perspectives on the natural gradient method",
JMLR 21); for any loss, ``F_k / 2`` is the second-order growth of the run's loss against
the student's own answers on task k's states, so lambda means the same whatever the
loss's scale (the paper's KL is ~1e12). The expectation over x takes ``FISHER_STATES``
states of the experience, drawn with the strategy's seed, while the experience is still
at hand; only the anchor and the importance are kept.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cpd.demos.record import Demonstrations
from cpd.distill.base import Strategy, TrainingData, Transitions

FISHER_STATES = 2048
"""States of an experience over which its Fisher is averaged (20 of the default's episodes)."""
CHUNK = 64
"""States per vectorised Jacobian: 64 x 8 actions x ~21k actor weights x 4 bytes = 45 MB."""
STRENGTH = 1000.0
"""lambda. At 1 (the quadratic model of the loss against the previous student taken at
face value) the diagonal penalty barely holds the first task of the toy stream of
tests/test_trainer.py (its error 4.0 against Naive's 4.3); 1000 trades the two tasks
about as LwF does there (first task 1.39, second 0.69; LwF 0.96 and 1.05). Not tuned
at the default scale."""
DECAY = 1.0
"""gamma: 1 keeps every earlier experience's importance at full weight over five tasks."""


def output_curvature(loss: Callable[..., Any], mean: Any, log_std: Any) -> tuple[Any, Any]:
    """Per state, the curvature of ``loss`` in each mean and log-std output, (B, A) each,
    at a target equal to the student's own Gaussian; clipped at 0 (a Gauss-Newton matrix
    is positive semi-definite).

    Read off autograd as the row sums of the loss's Hessian in its outputs: exact for
    losses summed over action dimensions and averaged over states (cpd.distill.losses).
    """
    import torch

    from cpd.distill.losses import ExpertTargets

    mean = mean.detach().requires_grad_(True)
    log_std = log_std.detach().requires_grad_(True)
    target = ExpertTargets(mean.detach(), mean.detach(), log_std.detach())
    total = loss(mean, log_std, target) * mean.shape[0]
    grads = torch.autograd.grad(total, (mean, log_std), create_graph=True, allow_unused=True)
    curvatures = []
    for output, grad in zip((mean, log_std), grads, strict=True):
        second = None
        if grad is not None and grad.requires_grad:
            (second,) = torch.autograd.grad(
                grad.sum(), output, retain_graph=True, allow_unused=True
            )
        curvatures.append(
            torch.zeros_like(output) if second is None else second.detach().clamp(min=0.0)
        )
    return curvatures[0], curvatures[1]


def diagonal_fisher(policy: Any, obs: np.ndarray, loss: Callable[..., Any]) -> list[Any]:
    """The Gauss-Newton diagonal Fisher of the run's ``loss`` for each actor parameter
    (``cpd.distill.student.actor_parameters`` order), averaged over the states ``obs``."""
    import torch
    from torch.func import functional_call, jacrev, vmap

    from cpd.distill.student import actor_parameters, policy_gaussian

    class Mean(torch.nn.Module):
        """The policy's Gaussian mean as a module, for ``functional_call``."""

        def __init__(self) -> None:
            super().__init__()
            self.policy = policy

        def forward(self, state: Any) -> Any:
            return policy_gaussian(self.policy, state)[0]

    module = Mean()
    parameters = actor_parameters(policy)
    names = {id(p): name for name, p in policy.named_parameters()}
    mean_params = {names[id(p)]: p.detach() for p in parameters if p is not policy.log_std}

    def mean_of(params: dict[str, Any], state: Any) -> Any:
        return functional_call(module, {f"policy.{k}": v for k, v in params.items()}, state)

    jacobian = vmap(jacrev(mean_of), in_dims=(None, 0))
    totals = {name: torch.zeros_like(p) for name, p in mean_params.items()}
    log_std_total = torch.zeros_like(policy.log_std)
    states = torch.as_tensor(obs, dtype=torch.float32)
    with torch.no_grad():
        for first in range(0, states.shape[0], CHUNK):
            batch = states[first : first + CHUNK]
            mean, log_std = policy_gaussian(policy, batch)
            with torch.enable_grad():
                h_mean, h_log_std = output_curvature(loss, mean, log_std)
            log_std_total += h_log_std.sum(dim=0)
            for name, jac in jacobian(mean_params, batch.unsqueeze(1)).items():
                # jac: (B, 1, A, *shape); weight each action's squared derivative by H.
                squared = jac.squeeze(1).pow(2)
                weights = h_mean.reshape(*h_mean.shape, *([1] * (squared.dim() - 2)))
                totals[name] += (weights * squared).sum(dim=(0, 1))
    n = states.shape[0]
    return [
        log_std_total / n if p is policy.log_std else totals[names[id(p)]] / n for p in parameters
    ]


@dataclass(frozen=True)
class QuadraticPenalty:
    """``(strength / 2) sum_i importance_i (theta_i - anchor_i)^2`` over the actor's
    parameters, as the trainer adds it to every minibatch's loss."""

    anchor: Sequence[Any]
    importance: Sequence[Any]
    strength: float

    def __call__(self, policy: Any) -> Any:
        from cpd.distill.student import actor_parameters

        terms = [
            (f * (p - a).pow(2)).sum()
            for p, a, f in zip(actor_parameters(policy), self.anchor, self.importance, strict=True)
        ]
        return 0.5 * self.strength * sum(terms[1:], terms[0])


class OnlineEWC(Strategy):
    """Online elastic weight consolidation: after each experience, the student's parameters
    and their accumulated Fisher importance; no demonstration is kept."""

    name = "OnlineEWC"
    in_paper = False
    shares_first_experience = True  # nothing to keep before the first experience
    stores = "parameters"

    def __init__(self, seed: int = 0, strength: float = STRENGTH, decay: float = DECAY) -> None:
        super().__init__()
        self._rng = np.random.default_rng(seed)
        self.strength, self.decay = strength, decay
        self._penalty: QuadraticPenalty | None = None
        self._observed: QuadraticPenalty | None = None

    @classmethod
    def build(
        cls,
        memory_episodes: int | None,
        episode_length: int,
        seed: int,
        priority: Any,
    ) -> OnlineEWC:
        return cls(seed)

    def _prepare(self, experience: Demonstrations) -> TrainingData:
        return TrainingData(Transitions.from_demonstrations(experience), penalty=self._penalty)

    def observe(self, student: Any, loss: str | Callable[..., Any]) -> None:
        from cpd.distill.losses import get_loss
        from cpd.distill.student import actor_parameters

        experience = self._pending
        if experience is None:
            raise RuntimeError(f"{self.name}: observe must follow training_data")
        n = experience.n_transitions
        rows = np.sort(self._rng.choice(n, size=min(FISHER_STATES, n), replace=False))
        loss_fn = get_loss(loss) if isinstance(loss, str) else loss
        fisher = diagonal_fisher(student.policy, experience.obs[rows], loss_fn)
        if self._penalty is not None:
            fisher = [
                self.decay * old + new
                for old, new in zip(self._penalty.importance, fisher, strict=True)
            ]
        anchor = [p.detach().clone() for p in actor_parameters(student.policy)]
        self._observed = QuadraticPenalty(tuple(anchor), tuple(fisher), self.strength)

    def _commit(self, experience: Demonstrations) -> None:
        self._penalty, self._observed = self._observed, None
