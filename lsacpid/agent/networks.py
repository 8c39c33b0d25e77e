"""The LSAC networks: a tanh-squashed Gaussian actor, a twin-Q ensemble and a state-value MLP.

All three have ``n_hidden_layers`` ReLU layers of width ``hidden`` (the paper: 2 x 256, "3 fully
connected layers of each network") and PyTorch's default ``nn.Linear`` initialisation
(weights and biases uniform in +-1/sqrt(fan_in)), the same as Stable-Baselines3.

The two critics are one ``QEnsemble``: their weights are stacked along a leading member axis
and evaluated with batched matrix products, so both Q-functions cost one kernel per layer
instead of two. ``QEnsemble.forward(..., detach=True)`` evaluates the critics with their
parameters cut from the graph, which lets the policy loss (Jpi) differentiate through Q with
respect to the action only; that is what allows one backward pass for all losses in ``lsac.py``.
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F

LOG_STD_MIN = -20.0  # bounds of the actor's log standard deviation (as in the original SAC code)
LOG_STD_MAX = 2.0
_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
_LOG_2 = math.log(2.0)


def mlp(in_dim: int, out_dim: int, hidden: int, n_hidden_layers: int) -> nn.Sequential:
    """``n_hidden_layers`` Linear+ReLU layers of width ``hidden``, then a linear output layer."""
    layers: list[nn.Module] = []
    width = in_dim
    for _ in range(n_hidden_layers):
        layers += [nn.Linear(width, hidden), nn.ReLU()]
        width = hidden
    layers.append(nn.Linear(width, out_dim))
    return nn.Sequential(*layers)


def squashed_gaussian_log_prob(u: torch.Tensor, eps: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """log pi(a|s) of a = tanh(u), u = mean + std * eps, summed over the action dimensions.

    Change of variables: log pi(a) = log N(u; mean, std) - sum log(1 - tanh(u)^2), with the
    correction written as 2 (log 2 - u - softplus(-2u)), which is exact and finite for any u
    (the common ``log(1 - a^2 + 1e-6)`` is biased near the bounds). ``(u - mean) / std`` is
    ``eps`` exactly, so the Gaussian term needs no division. Returns shape (..., 1).
    """
    gauss = -0.5 * eps.square() - log_std - _HALF_LOG_2PI
    tanh_correction = 2.0 * (_LOG_2 - u - F.softplus(-2.0 * u))
    return (gauss - tanh_correction).sum(-1, keepdim=True)


class Actor(nn.Module):
    """pi_phi(k|s): a Gaussian over pre-squash actions u whose sample is squashed by tanh."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int, n_hidden_layers: int):
        super().__init__()
        self.act_dim = act_dim
        self.net = mlp(obs_dim, 2 * act_dim, hidden, n_hidden_layers)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean and clamped log standard deviation of u."""
        mean, log_std = self.net(obs).split(self.act_dim, dim=-1)
        return mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)

    def sample(self, obs: torch.Tensor, eps: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Reparameterised sample k = tanh(f_mu(s) + eps * f_sigma(s)) and its log-probability.

        ``eps`` is standard normal noise of shape (batch, act_dim), drawn by the caller from its
        own generator (so that training is reproducible and checkpointable).
        """
        mean, log_std = self(obs)
        u = mean + log_std.exp() * eps
        return torch.tanh(u), squashed_gaussian_log_prob(u, eps, log_std)

    def deterministic(self, obs: torch.Tensor) -> torch.Tensor:
        """The mode of the squashed policy's pre-image: tanh(mean)."""
        return torch.tanh(self(obs)[0])


class QEnsemble(nn.Module):
    """``n`` independent Q(s, k) MLPs evaluated together; output shape (n, batch, 1)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int, n_hidden_layers: int, n: int = 2):
        super().__init__()
        dims = [obs_dim + act_dim] + [hidden] * n_hidden_layers + [1]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in zip(dims[:-1], dims[1:]):
            bound = 1.0 / math.sqrt(fan_in)  # nn.Linear's default initialisation
            self.weights.append(nn.Parameter(torch.empty(n, fan_in, fan_out).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(n, 1, fan_out).uniform_(-bound, bound)))

    def forward(self, obs: torch.Tensor, act: torch.Tensor, detach: bool = False) -> torch.Tensor:
        """Q-values of all members for a batch of (obs, act); ``detach`` cuts the parameters
        from the autograd graph (gradients then flow to ``act`` only)."""
        x = torch.cat([obs, act], dim=-1)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            if detach:
                w, b = w.detach(), b.detach()
            # the first layer broadcasts the one (batch, in) input against every member's weights
            x = torch.baddbmm(b, x, w) if i else torch.matmul(x, w) + b
            if i < last:
                x = torch.relu(x)
        return x
