"""The LSAC networks: a tanh-squashed Gaussian actor, a twin-Q ensemble and a state-value net.

Every network is a ``DenseEnsemble``: ``n`` independent MLPs with ``n_hidden_layers`` ReLU
layers of width ``hidden`` (the paper: 2 x 256, "3 fully connected layers of each network"),
their weights stacked along a leading member axis, shape (n, in, out), and evaluated with
batched matrix products. The actor and V are ensembles of one; the twin critics Q_theta1,
Q_theta2 are one ensemble of two, so both cost one kernel per layer. Initialisation is
PyTorch's ``nn.Linear`` default (weights and biases uniform in +-1/sqrt(fan_in)), as in
Stable-Baselines3.

Two ways to evaluate:

* ``forward`` is ordinary autograd code, used for acting and by the tests' reference losses;
* ``forward_cached`` / ``backward_cached`` are the training path: the forward pass writes every
  layer's output into a preallocated ``Workspace`` and the backward pass applies the chain rule
  layer by layer (dW = h^T delta, db = sum delta, delta_prev = delta W^T masked by ReLU') from
  the output gradient the caller wrote into ``Workspace.grad_out``, writing straight into each
  parameter's preallocated ``.grad``. No autograd graph, no allocation of activation-sized
  tensors per step, and every view the passes use is made once per call site. ``tests/test_agent.py`` checks these
  gradients against autograd on the paper's losses. The backward can also carry rows whose
  parameter gradient is not wanted, only their input gradient (the critics' d min Q / dk of
  J_pi): they ride in the same batched products as the rows that train the critics.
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
_relu_backward_ = torch.ops.aten.threshold_backward.grad_input  # grad * (h > 0), in place


def squashed_gaussian_log_prob(u: torch.Tensor, eps: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """log pi(a|s) of a = tanh(u), u = mean + std * eps, summed over the action dimensions.

    Change of variables: log pi(a) = log N(u; mean, std) - sum log(1 - tanh(u)^2), with the
    correction written as 2 (log 2 - u - softplus(-2u)), which is exact and finite for any u
    (the common ``log(1 - a^2 + 1e-6)`` is biased near the bounds). ``(u - mean) / std`` is
    ``eps`` exactly, so the Gaussian term needs no division. Returns shape (..., 1). Written as
    -sum(log_std - 2 (u + softplus(-2u)) + eps^2 / 2) - n (log(2 pi) / 2 + 2 log 2): the same
    terms in fewer tensor operations (the training pass runs it every update).
    """
    per_dim = torch.add(log_std, u + F.softplus(-2.0 * u), alpha=-2.0).addcmul_(eps, eps, value=0.5)
    return per_dim.sum(-1, keepdim=True).neg_().sub_(u.shape[-1] * (_HALF_LOG_2PI + 2.0 * _LOG_2))


class Workspace:
    """Preallocated activations and backward buffers of one ``DenseEnsemble`` call site.

    ``input_grad_rows``: how many (trailing) rows ``backward_cached`` takes to the input only.
    ``grad_out`` (n, batch, out_dim) is where the caller writes d(loss)/d(output) before the
    backward. The workspace also holds, per layer, every view the two passes use (expanded
    input, row slices, transposed weights), built once for the input tensor it is bound to
    (``bind``): at width 64 a view costs about as much as a small product's overhead, and the
    passes would otherwise make ~40 of them per update. Build it after the network's
    parameters are in their final storage (``device.flatten``), since it keeps views of them.
    """

    def __init__(self, net: DenseEnsemble, batch: int, input_grad_rows: int = 0):
        n, dims, dev = net.n, net.dims, net.weights[0].device
        self.net, self.rows = net, batch - input_grad_rows  # rows that train the parameters
        self.out = [torch.empty(n, batch, d, device=dev) for d in dims[1:]]  # layer outputs
        self.grad_out = torch.empty(n, batch, dims[-1], device=dev)
        # delta[l]: gradient w.r.t. the input of hidden-fed layer l >= 1 (none for the net input)
        self.delta = [None] + [torch.empty(n, batch, d, device=dev) for d in dims[1:-1]]
        self.in_grad = torch.empty(n, input_grad_rows, dims[0], device=dev)  # per member
        self.in_grad_sum = torch.empty(input_grad_rows, dims[0], device=dev)
        self.bound: torch.Tensor | None = None

    def bind(self, x: torch.Tensor) -> None:
        """Build the per-layer views for input ``x`` (batch, in_dim); a no-op if already bound."""
        if x is self.bound:
            return
        net, m, last = self.net, self.rows, len(self.net.layers) - 1
        inputs = [x.expand(net.n, *x.shape), *self.out[:-1]]
        grads = [*self.delta[1:], self.grad_out]  # d(loss)/d(output) of each layer
        self.forward_plan = [(b, *_product(h, w, out)[1:], i < last)  # baddbmm: the bias added
                             for i, ((w, b), h, out) in enumerate(zip(net.layers, inputs, self.out))]
        self.backward_plan = [
            (_product(h[:, :m].transpose(1, 2), g[:, :m], w.grad), b.grad, g[:, :m],
             (_product(g, w.transpose(1, 2), self.delta[i]), h) if i else None)
            for i, ((w, b), h, g) in reversed(list(enumerate(zip(net.layers, inputs, grads))))]
        # d(loss)/d(input) of the input-only rows: grads[0] W0^T
        w0 = net.layers[0][0]
        self.input_plan = (_product(grads[0][:, m:], w0.transpose(1, 2), self.in_grad)
                           if self.in_grad_sum.shape[0] else None)
        self.bound = x


def _product(a: torch.Tensor, b: torch.Tensor, out: torch.Tensor) -> tuple:
    """(fn, x, y, out) such that ``fn(x, y, out=out)`` writes the batched product a @ b into
    ``out``, laid out for speed; ``fn`` is ``torch.bmm`` unless said. A batched product with one
    output column (a one-output layer: the critics' and V's last) can take a slow path in
    ``bmm`` (4-13x slower for the twin critics on an AMD EPYC, docs/agent.md), so it is computed
    transposed, out^T = b^T a^T, which has one output row. With a contraction of one (the
    backward through a one-output layer) it is an outer product, one broadcast multiplication
    (the same values bit for bit)."""
    if a.shape[-1] == 1:
        return torch.mul, a, b, out
    if b.shape[-1] == 1:
        return torch.bmm, b.transpose(1, 2), a.transpose(1, 2), out.transpose(1, 2)
    return torch.bmm, a, b, out


class DenseEnsemble(nn.Module):
    """``n`` independent ReLU MLPs ``in_dim -> hidden x n_hidden_layers -> out_dim``."""

    def __init__(self, in_dim: int, out_dim: int, hidden: int, n_hidden_layers: int, n: int = 1):
        super().__init__()
        self.n = n
        self.dims = [in_dim] + [hidden] * n_hidden_layers + [out_dim]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in zip(self.dims[:-1], self.dims[1:]):
            bound = 1.0 / math.sqrt(fan_in)  # nn.Linear's default initialisation
            self.weights.append(nn.Parameter(torch.empty(n, fan_in, fan_out).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(n, 1, fan_out).uniform_(-bound, bound)))
        # (weight, bias) per layer as a plain list: indexing a ParameterList costs ~2 us a time,
        # which the training pass would pay ~50 times per update (the objects are the same)
        self.layers = list(zip(self.weights, self.biases))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Outputs of all members, shape (n, batch, out_dim), for x of shape (batch, in_dim)."""
        last = len(self.layers) - 1
        for i, (w, b) in enumerate(self.layers):
            x = torch.matmul(x, w) + b  # the first layer broadcasts one input to every member
            if i < last:
                x = torch.relu(x)
        return x

    def workspace(self, batch: int, input_grad_rows: int = 0) -> Workspace:
        return Workspace(self, batch, input_grad_rows)

    def forward_cached(self, x: torch.Tensor, ws: Workspace) -> torch.Tensor:
        """``forward`` without autograd, into ``ws``'s buffers, keeping what the backward needs.
        Call under ``torch.no_grad()``. x: (batch, in_dim), any row stride."""
        ws.bind(x)
        for b, h, w, out, relu in ws.forward_plan:
            torch.baddbmm(b, h, w, out=out)
            if relu:
                out.relu_()
        return ws.out[-1]

    def backward_cached(self, ws: Workspace) -> torch.Tensor | None:
        """Back-propagate d(loss)/d(output), which the caller has written into ``ws.grad_out``,
        through the last ``forward_cached`` into ``ws``, overwriting the parameters' ``.grad``
        with d(loss)/dW and d(loss)/db.

        If ``ws`` was made with ``input_grad_rows`` = r > 0, the last r rows are back-propagated
        for their input only: they are left out of the parameter gradients, and their d(loss)/
        d(input) summed over the members, (r, in_dim), is returned (a view of ``ws``)."""
        for (w_op, h_t, g_w, w_grad), b_grad, g, to_input in ws.backward_plan:
            w_op(h_t, g_w, out=w_grad)  # dW = h^T delta
            torch.sum(g, dim=1, keepdim=True, out=b_grad)
            if to_input is not None:  # delta_prev = delta W^T, masked by ReLU'
                (d_op, g_all, w_t, delta), h = to_input
                d_op(g_all, w_t, out=delta)
                _relu_backward_(delta, h, 0.0, grad_input=delta)
        if ws.input_plan is None:
            return None
        op, g_in, w0_t, in_grad = ws.input_plan
        op(g_in, w0_t, out=in_grad)
        return torch.sum(ws.in_grad, dim=0, out=ws.in_grad_sum)


class Actor(DenseEnsemble):
    """pi_phi(k|s): a Gaussian over pre-squash actions u, squashed by tanh into [-1, 1]."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int, n_hidden_layers: int):
        super().__init__(obs_dim, 2 * act_dim, hidden, n_hidden_layers, n=1)
        self.act_dim = act_dim

    def dist(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean and clamped log standard deviation of u, each (batch, act_dim)."""
        mean, log_std = self(obs)[0].split(self.act_dim, dim=-1)
        return mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)

    def sample(self, obs: torch.Tensor, eps: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Reparameterised k = tanh(f_mu(s) + eps * f_sigma(s)) and log pi(k|s), (batch, 1).

        ``eps`` is standard normal noise (batch, act_dim) drawn by the caller from its own
        generator, so that training is reproducible and checkpointable.
        """
        mean, log_std = self.dist(obs)
        u = mean + log_std.exp() * eps
        return torch.tanh(u), squashed_gaussian_log_prob(u, eps, log_std)

    def deterministic(self, obs: torch.Tensor) -> torch.Tensor:
        """tanh(mean): the squashed mean of the Gaussian."""
        return torch.tanh(self.dist(obs)[0])

    def act_workspace(self) -> ActWorkspace:
        return ActWorkspace(self)

    def act_one(self, ws: ActWorkspace, eps: torch.Tensor | None) -> torch.Tensor:
        """The action for the one state in ``ws.obs`` (1, obs_dim): ``sample``'s k (given its
        noise ``eps``, (1, act_dim)) or ``deterministic`` (``eps`` None), with the same
        arithmetic bit for bit, but in ``ws``'s preallocated tensors and without the
        log-probability, which acting does not use. Returns ``ws.act`` (1, act_dim)."""
        for x, w, b, out, relu in ws.plan:
            torch.matmul(x, w, out=out).add_(b)
            if relu:
                out.relu_()
        if eps is None:
            return torch.tanh(ws.mean, out=ws.act)
        u = torch.clamp(ws.log_std, LOG_STD_MIN, LOG_STD_MAX, out=ws.u).exp_().mul_(eps).add_(ws.mean)
        return torch.tanh(u, out=ws.act)


class ActWorkspace:
    """Preallocated tensors of ``Actor.act_one``: the state, each layer's output, the action,
    and the views the pass uses, made once. In the training loop an act follows an environment
    step and an update, which leave the caches cold: there each tensor call costs ~10 us, not
    ~2 us, so the act is as few calls as the arithmetic allows. On the CPU ``obs_np`` and
    ``act_np`` are numpy views of the state and the action (no tensor call to fill or read)."""

    def __init__(self, actor: Actor):
        dev = actor.weights[0].device
        self.obs = torch.empty(1, actor.dims[0], device=dev)
        self.out = [torch.empty(1, 1, d, device=dev) for d in actor.dims[1:]]
        self.u = torch.empty(1, actor.act_dim, device=dev)
        self.act = torch.empty(1, actor.act_dim, device=dev)
        last = len(actor.layers) - 1
        self.plan = [(x, w, b, out, i < last) for i, ((w, b), x, out)
                     in enumerate(zip(actor.layers, [self.obs, *self.out[:-1]], self.out))]
        self.mean, self.log_std = self.out[-1][0].split(actor.act_dim, dim=-1)
        if dev.type == "cpu":
            self.obs_np, self.act_np = self.obs.numpy(), self.act.numpy()


class QEnsemble(DenseEnsemble):
    """The twin critics Q_theta_i(s, k), i = 1, 2; output (2, batch, 1)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int, n_hidden_layers: int, n: int = 2):
        super().__init__(obs_dim + act_dim, 1, hidden, n_hidden_layers, n=n)

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:  # type: ignore[override]
        return super().forward(torch.cat([obs, act], dim=-1))


class ValueNet(DenseEnsemble):
    """The state value V_psi(s) (and its target V_psibar); output (1, batch, 1)."""

    def __init__(self, obs_dim: int, hidden: int, n_hidden_layers: int):
        super().__init__(obs_dim, 1, hidden, n_hidden_layers, n=1)
