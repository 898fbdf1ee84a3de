"""Distillation losses against torch.distributions and hand-computed values."""

import math

import pytest
import torch
from torch.distributions import Normal, kl_divergence

from cpd.distill.losses import (
    DETERMINISTIC_EXPERT_STD,
    LOSSES,
    ExpertTargets,
    get_loss,
    kl,
    kl_exact,
    mse,
    nll,
)

BATCH, ACT_DIM = 7, 3


@pytest.fixture
def gaussians() -> tuple[torch.Tensor, torch.Tensor, ExpertTargets]:
    """A student Gaussian and expert targets, float64 so comparisons are tight."""
    generator = torch.Generator().manual_seed(0)

    def draw(scale: float = 1.0) -> torch.Tensor:
        return scale * torch.randn(BATCH, ACT_DIM, generator=generator, dtype=torch.float64)

    mean, log_std = draw(), draw(0.5)
    target = ExpertTargets(actions=draw(), action_mean=draw(), action_log_std=draw(0.5))
    return mean, log_std, target


def test_mse_is_squared_distance_of_the_mean_summed_over_actions(gaussians):
    mean, log_std, target = gaussians
    expected = sum(
        sum((mean[b, a].item() - target.actions[b, a].item()) ** 2 for a in range(ACT_DIM))
        for b in range(BATCH)
    )
    assert mse(mean, log_std, target).item() == pytest.approx(expected / BATCH, rel=1e-12)


def test_mse_ignores_the_student_std(gaussians):
    mean, log_std, target = gaussians
    assert mse(mean, log_std, target) == mse(mean, log_std + 3.0, target)


def test_nll_matches_normal_log_prob(gaussians):
    mean, log_std, target = gaussians
    expected = -Normal(mean, log_std.exp()).log_prob(target.actions).sum(-1).mean()
    torch.testing.assert_close(nll(mean, log_std, target), expected, rtol=1e-12, atol=1e-12)


def test_kl_matches_kl_divergence_to_a_narrow_gaussian_on_the_expert_action(gaussians):
    mean, log_std, target = gaussians
    expert = Normal(target.actions, torch.full_like(mean, DETERMINISTIC_EXPERT_STD))
    expected = kl_divergence(Normal(mean, log_std.exp()), expert).sum(-1).mean()
    torch.testing.assert_close(kl(mean, log_std, target), expected, rtol=1e-10, atol=0.0)


def test_kl_is_the_papers_formula(gaussians):
    mean, log_std, target = gaussians
    sigma_star, sigma = DETERMINISTIC_EXPERT_STD, log_std.exp()
    per_dim = (
        torch.log(sigma_star / sigma)
        + (sigma**2 + (mean - target.actions) ** 2) / (2 * sigma_star**2)
        - 0.5
    )
    torch.testing.assert_close(
        kl(mean, log_std, target), per_dim.sum(-1).mean(), rtol=1e-10, atol=0
    )


def test_kl_exact_matches_kl_divergence_to_the_expert_gaussian(gaussians):
    mean, log_std, target = gaussians
    expert = Normal(target.action_mean, target.action_log_std.exp())
    expected = kl_divergence(Normal(mean, log_std.exp()), expert).sum(-1).mean()
    torch.testing.assert_close(kl_exact(mean, log_std, target), expected, rtol=1e-12, atol=1e-12)


def test_kl_exact_is_zero_when_student_equals_expert(gaussians):
    _, _, target = gaussians
    value = kl_exact(target.action_mean, target.action_log_std, target)
    assert value.item() == pytest.approx(0.0, abs=1e-12)


def test_losses_are_float32_friendly_and_differentiable(gaussians):
    mean, log_std, target = gaussians
    mean = mean.float().requires_grad_()
    log_std = log_std.float().requires_grad_()
    target = ExpertTargets(
        target.actions.float(), target.action_mean.float(), target.action_log_std.float()
    )
    for name, loss in LOSSES.items():
        value = loss(mean, log_std, target)
        (grad_mean,) = torch.autograd.grad(value, mean)
        assert math.isfinite(value.item()), name
        assert torch.isfinite(grad_mean).all() and grad_mean.abs().sum() > 0, name


def test_registry_names_and_unknown_loss():
    assert set(LOSSES) == {"mse", "nll", "kl", "kl_exact"}
    assert get_loss("nll") is nll
    with pytest.raises(ValueError, match="mse, nll, kl, kl_exact"):
        get_loss("l1")
