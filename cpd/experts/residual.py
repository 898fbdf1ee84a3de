"""A gait primitive plus a learned residual, as one Gaussian PPO policy.

The expert of ``expert_method: gait_residual`` acts with a diagonal Gaussian
whose mean is ``gait(t) + residual_scale * f(obs)`` (``f`` the usual MLP head)
and whose std is a free parameter initialised at ``residual_scale *
exp(ppo.log_std_init)``. The gait's phase is read from the observation's gait
clock (sin, cos of ``2 pi t / T``), so the gait is a fixed function of the
observation and the whole expert is an ordinary SB3 ``ActorCriticPolicy``:
PPO trains it, ``PPO.load`` reads it back, and ``get_distribution`` gives the
executed Gaussian. Demonstrations therefore record exactly what the expert does
(``action_mean`` = gait + scaled residual mean, ``action_log_std`` its log-std),
and MSE, NLL and KL distillation stay as exact as for a plain PPO expert (the
env clips actions to [-1, 1] in both cases). A zero residual is the gait itself,
so training starts from the gait's score.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import MlpExtractor
from torch import nn

from cpd.experts.gait import ACTION_DIM, Gait


class GaitFromClock(nn.Module):
    """The gait's torques from the clock entries of the observation (sin, then cos)."""

    def __init__(self, params: torch.Tensor, sin_index: int) -> None:
        super().__init__()
        self.register_buffer("params", params)
        self.sin_index = sin_index

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        phase = torch.atan2(features[:, self.sin_index], features[:, self.sin_index + 1])
        harmonics = torch.arange(1, (self.params.shape[1] - 1) // 2 + 1, dtype=phase.dtype)
        angles = phase[:, None] * harmonics[None, :]
        pairs = torch.stack([torch.cos(angles), torch.sin(angles)], dim=-1).flatten(1)
        basis = torch.cat([torch.ones_like(phase)[:, None], pairs], dim=1)
        return torch.tanh(basis @ self.params.T)


class GaitLatent(nn.Module):
    """SB3's MLP extractor with the gait appended to the policy's latent."""

    def __init__(self, inner: MlpExtractor, gait: GaitFromClock) -> None:
        super().__init__()
        self.inner, self.gait = inner, gait
        self.latent_dim_pi = inner.latent_dim_pi + ACTION_DIM
        self.latent_dim_vf = inner.latent_dim_vf

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.inner.forward_actor(features), self.gait(features)], dim=1)

    def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
        return self.inner.forward_critic(features)


class ResidualHead(nn.Module):
    """Action mean: the gait (the latent's last 8 entries) plus a scaled linear residual."""

    def __init__(self, latent_dim: int, scale: float) -> None:
        super().__init__()
        self.linear = nn.Linear(latent_dim, ACTION_DIM)
        self.scale = scale

    def forward(self, latent: torch.Tensor) -> torch.Tensor:
        features, gait = latent[:, :-ACTION_DIM], latent[:, -ACTION_DIM:]
        return gait + self.scale * self.linear(features)


class ResidualGaitPolicy(ActorCriticPolicy):
    """SB3's ``MlpPolicy`` whose action mean is a gait plus a bounded-scale residual."""

    def __init__(
        self,
        *args: Any,
        gait_period: int,
        gait_params: list[list[float]],
        clock_sin_index: int,
        residual_scale: float,
        **kwargs: Any,
    ) -> None:
        self.gait_period = gait_period
        self.gait_params = gait_params
        self.clock_sin_index = clock_sin_index
        self.residual_scale = residual_scale
        super().__init__(*args, **kwargs)

    def _build_mlp_extractor(self) -> None:
        inner = MlpExtractor(
            self.features_dim,
            net_arch=self.net_arch,
            activation_fn=self.activation_fn,
            device=self.device,
        )
        params = torch.as_tensor(self.gait_params, dtype=torch.float32)
        self.mlp_extractor = GaitLatent(inner, GaitFromClock(params, self.clock_sin_index))

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        self.action_net = ResidualHead(self.mlp_extractor.inner.latent_dim_pi, self.residual_scale)
        if self.ortho_init:
            self.action_net.apply(lambda module: self.init_weights(module, gain=0.01))
        self.optimizer = self.optimizer_class(
            self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            gait_period=self.gait_period,
            gait_params=self.gait_params,
            clock_sin_index=self.clock_sin_index,
            residual_scale=self.residual_scale,
        )
        return data


def residual_policy_kwargs(
    gait: Gait,
    gait_clock: tuple[int, ...],
    obs_dim: int,
    residual_scale: float,
    log_std_init: float,
) -> dict[str, Any]:
    """``policy_kwargs`` of a PPO ``ResidualGaitPolicy`` on an env with ``gait_clock``.

    The clock is the observation's tail, a (sin, cos) pair per period in
    ``gait_clock`` order (``cpd.sim.env``). The executed std starts at
    ``residual_scale * exp(log_std_init)``.
    """
    if gait.period not in gait_clock:
        raise ValueError(f"the observation has no clock of the gait's period {gait.period}")
    clock_start = obs_dim - 2 * len(gait_clock)
    return {
        "gait_period": gait.period,
        "gait_params": gait.params.tolist(),
        "clock_sin_index": clock_start + 2 * gait_clock.index(gait.period),
        "residual_scale": residual_scale,
        "log_std_init": log_std_init + math.log(residual_scale),
    }
