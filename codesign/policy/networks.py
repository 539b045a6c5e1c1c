"""Actor and critic networks over the whole observation (state, design, task).

The actor is a Gaussian policy with a state-independent log standard deviation (as SB3
and CleanRL use for continuous control); actions are clipped to ``[-1, 1]`` by the
environment. The critic is a separate MLP, so the value loss cannot reach the actor's
parameters and the policy loss cannot reach the critic's.

For collection, :class:`SamplingHead` draws the action inside one module call: TorchRL's
``ProbabilisticActor`` costs 0.4–1 ms a call here, mostly for the log-probability, which
the trainer instead computes for the whole batch in one vectorised pass after collection
(the policy does not change during collection, so the value is identical).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import IndependentNormal, ProbabilisticActor, ValueOperator

__all__ = [
    "GaussianHead",
    "SamplingHead",
    "make_actor",
    "make_critic",
    "mlp",
]


def mlp(
    n_in: int, n_out: int, hidden: Sequence[int], out_gain: float = 1.0
) -> nn.Sequential:
    """A tanh MLP with orthogonal initialisation (the PPO convention)."""
    layers: list[nn.Module] = []
    width = n_in
    for h in hidden:
        lin = nn.Linear(width, h)
        nn.init.orthogonal_(lin.weight, gain=2**0.5)
        nn.init.zeros_(lin.bias)
        layers += [lin, nn.Tanh()]
        width = h
    out = nn.Linear(width, n_out)
    nn.init.orthogonal_(out.weight, gain=out_gain)
    nn.init.zeros_(out.bias)
    layers.append(out)
    return nn.Sequential(*layers)


class GaussianHead(nn.Module):
    """``obs -> (loc, scale)`` with a state-independent ``log_std`` parameter.

    Args:
        obs_dim: Observation length.
        action_dim: Action length.
        hidden: Hidden widths.
        init_log_std: Initial log standard deviation.
    """

    def __init__(
        self, obs_dim: int, action_dim: int, hidden: Sequence[int], init_log_std: float
    ) -> None:
        super().__init__()
        self.net = mlp(obs_dim, action_dim, hidden, out_gain=0.01)
        self.log_std = nn.Parameter(torch.full((action_dim,), float(init_log_std)))

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc = self.net(obs)
        return loc, self.log_std.exp().expand_as(loc)


class SamplingHead(nn.Module):
    """Collection-time wrapper: ``obs -> (action, loc, scale)`` in one call.

    Draws ``action = loc + scale * N(0, I)`` from torch's global generator (seeded by
    the trainer), the same distribution the :class:`ProbabilisticActor` defines.
    """

    def __init__(self, head: GaussianHead) -> None:
        super().__init__()
        self.head = head

    def forward(
        self, obs: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        loc, scale = self.head(obs)
        return loc + scale * torch.randn_like(loc), loc, scale


def make_actor(head: GaussianHead, action_dim: int) -> ProbabilisticActor:
    """TorchRL actor over ``head`` (used by the loss; reads ``observation``)."""
    module = TensorDictModule(head, in_keys=["observation"], out_keys=["loc", "scale"])
    return ProbabilisticActor(
        module,
        in_keys=["loc", "scale"],
        spec=Bounded(-1.0, 1.0, (action_dim,)),
        distribution_class=IndependentNormal,
        return_log_prob=True,
    )


def make_critic(obs_dim: int, hidden: Sequence[int]) -> ValueOperator:
    """TorchRL value operator ``observation -> state_value``."""
    return ValueOperator(mlp(obs_dim, 1, hidden, out_gain=1.0), in_keys=["observation"])
