"""Multi-operator networks, and the acting policy: every operator's head in one batched pass, no
Python loop over operators.

``MultiHeadActor``: shared trunk obs -> h -> h, then K tanh-Gaussian heads h -> h -> (loc, scale),
as batched matmuls; outputs ``[B, K, A]``. ``MultiHeadCritic``: twin critics, each a trunk obs -> h
-> h and K heads (h + A) -> h -> 1; outputs ``[2, B, K]`` (twin first, as TorchRL's SACLoss stacks
its Q networks). Widths and activation come from config.

``head_inputs`` (bool ``[K, D]``, default all true) says which observation columns head k reads:
the shared trunk runs once per distinct column mask (two in the cube world: with and without the
goal) with the other columns zeroed, and each head reads its mask's trunk output. So every head
sees the input its own operator is defined on, on every transition, whatever operator ran.

``operator_policy``: the acting policy, the scheduled operator's head of a ``MultiHeadActor``.
"""
from __future__ import annotations

import math

import torch
from torch import nn
from tensordict.nn import TensorDictModule
from torchrl.data import Bounded
from torchrl.modules import NormalParamExtractor, ProbabilisticActor, TanhNormal

ACTIVATIONS = {"relu": nn.ReLU, "elu": nn.ELU, "tanh": nn.Tanh, "silu": nn.SiLU}


def activation(name: str) -> nn.Module:
    if name not in ACTIVATIONS:
        raise ValueError(f"unknown activation {name!r}; choose one of {', '.join(ACTIVATIONS)}")
    return ACTIVATIONS[name]()


class BatchedLinear(nn.Module):
    """``groups`` independent linear layers applied at once: x ``[*G, B, n_in]`` -> ``[*G, B, n_out]``
    with weights ``[*G, n_in, n_out]``; initialised like ``nn.Linear`` per group."""

    def __init__(self, groups: tuple[int, ...], n_in: int, n_out: int):
        super().__init__()
        bound = 1 / math.sqrt(n_in)
        self.weight = nn.Parameter(torch.empty(*groups, n_in, n_out).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(*groups, 1, n_out).uniform_(-bound, bound))

    def forward(self, x: torch.Tensor, groups: torch.Tensor | None = None) -> torch.Tensor:
        """``groups``: indices into the last group dimension, only those layers applied."""
        if groups is None:
            return batched_addmm(self.bias, x, self.weight)
        return batched_addmm(self.bias.index_select(-3, groups), x, self.weight.index_select(-3, groups))


def batched_addmm(bias: torch.Tensor, x: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """``bias + x @ weight`` over the groups of ``weight [*G, n_in, n_out]`` (``x`` broadcast over
    them), in one ``baddbmm``: the sum is written by the matmul instead of a pass of its own."""
    groups = weight.shape[:-2]
    x = x.expand(*groups, *x.shape[-2:]).reshape(-1, *x.shape[-2:])
    bias = bias.expand(*groups, *bias.shape[-2:]).reshape(-1, *bias.shape[-2:])
    return torch.baddbmm(bias, x, weight.reshape(-1, *weight.shape[-2:])).unflatten(0, groups)


class BatchedLayerNorm(nn.Module):
    """Layer normalisation of the last dimension with an affine map per group (``weight``,
    ``bias`` ``[*G, 1, n]``), as RLPD's critics use between each linear layer and its activation."""

    def __init__(self, groups: tuple[int, ...], n: int):
        super().__init__()
        self.weight = nn.Parameter(torch.ones(*groups, 1, n))
        self.bias = nn.Parameter(torch.zeros(*groups, 1, n))

    def forward(self, x: torch.Tensor, detach_weights: bool = False) -> torch.Tensor:
        w, b = (self.weight.detach(), self.bias.detach()) if detach_weights else (self.weight, self.bias)
        return nn.functional.layer_norm(x, x.shape[-1:]) * w + b


class BatchedRenorm(nn.Module):
    """Batch renormalisation (Ioffe 2017) of the last dimension over the batch (dimension -2), with
    statistics and an affine map per group (``[*G, 1, n]``), as CrossQ's critics use (``rlops.crossq``).
    Batch statistics only where ``batch_stats=True`` (the critic's own update, which also moves the
    running ones); every other call (the actor's term, diagnostics, evaluation) reads the running
    statistics, so a small or one-sided batch never normalises itself. For ``warmup_steps`` updates
    it is plain batch normalisation (r = 1, d = 0), as TorchRL's ``BatchRenorm1d``."""

    def __init__(self, groups: tuple[int, ...], n: int, momentum: float = 0.01, max_r: float = 3.0,
                 max_d: float = 5.0, warmup_steps: int = 10_000, eps: float = 1e-5):
        super().__init__()
        self.weight = nn.Parameter(torch.ones(*groups, 1, n))
        self.bias = nn.Parameter(torch.zeros(*groups, 1, n))
        self.register_buffer("running_mean", torch.zeros(*groups, 1, n))
        self.register_buffer("running_var", torch.ones(*groups, 1, n))
        self.register_buffer("steps", torch.zeros((), dtype=torch.long))
        self.momentum, self.max_r, self.max_d, self.warmup_steps, self.eps = momentum, max_r, max_d, warmup_steps, eps

    def forward(self, x: torch.Tensor, detach_weights: bool = False, batch_stats: bool = False) -> torch.Tensor:
        w, b = (self.weight.detach(), self.bias.detach()) if detach_weights else (self.weight, self.bias)
        running_std = (self.running_var + self.eps).sqrt()
        if batch_stats:
            renorm = float(self.steps >= self.warmup_steps)
            y, mean, var = _BatchRenorm.apply(x, w, b, self.running_mean, running_std, renorm, self.max_r, self.max_d,
                                              self.eps)
            with torch.no_grad():
                n = x.shape[-2]
                self.running_mean.lerp_(mean, self.momentum)
                self.running_var.lerp_(var * n / max(n - 1, 1), self.momentum)
                self.steps += 1
            return y
        scale = w / running_std
        return torch.addcmul(b - self.running_mean * scale, x, scale)


class _BatchRenorm(torch.autograd.Function):
    """``BatchedRenorm`` by the batch's statistics, its gradient written out (batch normalisation's, r and d
    held constant as the method has them): autograd of the same forward backpropagates the moments' matmuls
    as outer products and each elementwise step as a pass of its own; this backward is two reductions and
    three passes (a CrossQ update 0.89x at one thread, 0.97x at two; bench/RESULTS.md, "The policy delay on
    the centring recipe, and the plan's heads").
    Returns y and the batch's mean and (biased) variance, which move the running statistics."""

    @staticmethod
    def forward(ctx, x, weight, bias, running_mean, running_std, renorm: float, max_r: float, max_d: float,
                eps: float):
        average = x.new_full((1, x.shape[-2]), 1.0 / x.shape[-2])     # the moments as matmuls: 1.7x var_mean on CPU
        mean = average @ x
        var = (average @ (x * x) - mean * mean).clamp_min(0)
        std = (var + eps).sqrt()
        r = 1 + renorm * ((std / running_std).clamp(1 / max_r, max_r) - 1)
        d = renorm * ((mean - running_mean) / running_std).clamp(-max_d, max_d)
        scale = r / std * weight
        y = torch.addcmul((d - mean * r / std) * weight + bias, x, scale)   # ((x - mean) / std * r + d) * w + b
        ctx.save_for_backward(x, weight, mean, std, r, d, average)
        ctx.mark_non_differentiable(mean, var)
        return y, mean, var

    @staticmethod
    def backward(ctx, grad_y, _mean, _var):
        x, weight, mean, std, r, d, average = ctx.saved_tensors
        g_mean = average @ grad_y                                     # per feature: mean of g, mean of g * x_hat
        gx_mean = ((average @ (grad_y * x)) - mean * g_mean) / std
        a = weight * r / std
        grad_x = torch.addcmul(torch.addcmul(-a * g_mean + a * mean * gx_mean / std, x, -a * gx_mean / std),
                               grad_y, a)                             # a * (g - mean(g) - x_hat * mean(g x_hat))
        n = x.shape[-2]
        grad_w = grad_b = None
        if ctx.needs_input_grad[1]:
            grad_w = (n * (r * gx_mean + d * g_mean)).sum_to_size(weight.shape)
        if ctx.needs_input_grad[2]:
            grad_b = (n * g_mean).sum_to_size(weight.shape)
        return grad_x, grad_w, grad_b, None, None, None, None, None, None


class HeadInputs(nn.Module):
    """Masks the observation once per distinct head input mask: ``[B, D]`` -> ``[G, B, D]``; ``gather``
    picks each head's group from a ``[G, ...]`` trunk output."""

    def __init__(self, obs_dim: int, num_operators: int, head_inputs: torch.Tensor | None):
        super().__init__()
        mask = torch.ones(num_operators, obs_dim, dtype=torch.bool) if head_inputs is None else head_inputs.bool()
        if mask.shape != (num_operators, obs_dim):
            raise ValueError(f"head_inputs has shape {tuple(mask.shape)}; expected ({num_operators}, {obs_dim})")
        groups, group_of = torch.unique(mask, dim=0, return_inverse=True)
        self.register_buffer("masks", groups.float())            # [G, D]
        self.register_buffer("group_of", group_of)               # [K]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return obs.unsqueeze(0) * self.masks.unsqueeze(1)

    def gather(self, z: torch.Tensor, dim: int = 0, heads: torch.Tensor | None = None) -> torch.Tensor:
        """``heads``: those heads' groups only (default: every head's)."""
        if len(self.masks) == 1:
            return z
        return z.index_select(dim, self.group_of if heads is None else self.group_of[heads])


class MultiHeadActor(nn.Module):
    """``init_args``: the constructor's arguments (plain values and a bool tensor), which a checkpoint
    keeps so that ``MultiHeadActor(**init_args)`` rebuilds this network before its weights load."""

    def __init__(self, obs_dim: int, action_dim: int, num_operators: int, hidden: int = 256,
                 act: str = "relu", head_inputs: torch.Tensor | None = None):
        super().__init__()
        self.num_operators, self.action_dim = num_operators, action_dim
        self.inputs = HeadInputs(obs_dim, num_operators, head_inputs)
        self.init_args = {"obs_dim": obs_dim, "action_dim": action_dim, "num_operators": num_operators,
                          "hidden": hidden, "act": act,
                          "head_inputs": self.inputs.masks[self.inputs.group_of].bool().clone()}
        self.trunk = nn.Sequential(nn.Linear(obs_dim, hidden), activation(act),
                                   nn.Linear(hidden, hidden), activation(act))
        self.head1 = BatchedLinear((num_operators,), hidden, hidden)
        self.head2 = BatchedLinear((num_operators,), hidden, 2 * action_dim)
        self.act = activation(act)
        self.extract = NormalParamExtractor()

    def forward(self, obs: torch.Tensor, heads: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """obs ``[B, D]`` -> loc, scale ``[B, K, A]``; ``heads`` (indices): only those heads, ``[B, len(heads), A]``."""
        z = self.inputs.gather(self.trunk(self.inputs(obs)), heads=heads)   # [K or 1, B, h]
        out = self.head2(self.act(self.head1(z, heads)), heads)             # [K, B, 2A]
        return self.extract(out.transpose(0, 1))


class MultiHeadCritic(nn.Module):
    """``forward(obs, action) = value(embed(obs), action)``: ``embed`` is everything that reads the
    observation alone (the trunks and the observation's share of each head's first layer), so a loss
    that scores two action sets on one observation (SAC's critic and actor terms) embeds it once.
    ``layer_norm``: each hidden layer normalised before its activation (RLPD's critic);
    ``batch_renorm``: batch-renormalised there instead (CrossQ's, ``rlops.crossq``), per head input
    group in the trunk; ``batch_stats=True`` normalises by the batch's statistics (``BatchedRenorm``)."""

    def __init__(self, obs_dim: int, action_dim: int, num_operators: int, hidden: int = 256,
                 act: str = "relu", num_qvalue_nets: int = 2, head_inputs: torch.Tensor | None = None,
                 layer_norm: bool = False, batch_renorm: bool = False):
        super().__init__()
        if layer_norm and batch_renorm:
            raise ValueError("a critic normalises by layer or by batch, not both: set layer_norm or batch_renorm")
        Q, K = num_qvalue_nets, num_operators
        self.hidden, self.num_operators = hidden, num_operators
        self.inputs = HeadInputs(obs_dim, num_operators, head_inputs)
        self.trunk1 = BatchedLinear((Q,), obs_dim, hidden)
        self.trunk2 = BatchedLinear((Q,), hidden, hidden)
        self.head1 = BatchedLinear((Q, K), hidden + action_dim, hidden)    # reads [trunk output, action]
        self.head2 = BatchedLinear((Q, K), hidden, 1)
        self.act = activation(act)
        G = len(self.inputs.masks)
        self.norms = (nn.ModuleList([BatchedLayerNorm((Q,), hidden), BatchedLayerNorm((Q,), hidden),
                                     BatchedLayerNorm((Q, K), hidden)]) if layer_norm else
                      nn.ModuleList([BatchedRenorm((Q, G), hidden), BatchedRenorm((Q, G), hidden),
                                     BatchedRenorm((Q, K), hidden)]) if batch_renorm else None)
        self.batch_renorm = batch_renorm

    def _norm(self, i: int, x: torch.Tensor, detach_weights: bool = False, batch_stats: bool = False) -> torch.Tensor:
        if self.norms is None:
            return x
        if not self.batch_renorm:
            return self.norms[i](x, detach_weights)
        if i == 2:
            return self.norms[i](x, detach_weights, batch_stats)
        G = len(self.inputs.masks)                # the trunk's rows, [Q, G * B, h], per head input group
        return self.norms[i](x.unflatten(1, (G, -1)), detach_weights, batch_stats).flatten(1, 2)

    def forward(self, obs: torch.Tensor, action: torch.Tensor, batch_stats: bool = False) -> torch.Tensor:
        """obs ``[B, D]``, one action per operator ``[B, K, A]`` -> Q ``[2, B, K]``."""
        return self.value(self.embed(obs, batch_stats), action, batch_stats=batch_stats)

    def embed(self, obs: torch.Tensor, batch_stats: bool = False) -> torch.Tensor:
        """obs ``[B, D]`` -> the observation's share of the heads' first layer ``[2, K, B, h]``."""
        G, B = len(self.inputs.masks), obs.shape[0]
        x = self.inputs(obs).reshape(1, G * B, -1)
        z = self.act(self._norm(0, self.trunk1(x), batch_stats=batch_stats))
        z = self.act(self._norm(1, self.trunk2(z), batch_stats=batch_stats)).unflatten(1, (G, B))   # [Q, G, B, h]
        return batched_addmm(self.head1.bias, self.inputs.gather(z, 1), self.head1.weight[..., :self.hidden, :])

    def value(self, embedded: torch.Tensor, action: torch.Tensor, detach_weights: bool = False,
              batch_stats: bool = False) -> torch.Tensor:
        """Q ``[2, B, K]`` of actions ``[B, K, A]`` on an ``embed``-ed observation; ``detach_weights``
        lets gradients reach the actions only (SAC's actor term)."""
        w_action, w2, b2 = self.head1.weight[..., self.hidden:, :], self.head2.weight, self.head2.bias
        if detach_weights:
            w_action, w2, b2 = w_action.detach(), w2.detach(), b2.detach()
        x = batched_addmm(embedded, action.transpose(0, 1).unsqueeze(0), w_action)         # [Q, K, B, h]
        x = self.act(self._norm(2, x, detach_weights, batch_stats))
        return batched_addmm(b2, x, w2).squeeze(-1).transpose(1, 2)                          # [Q, B, K]


class ScheduledHead(nn.Module):
    """``(operator_obs [B, D], operator [B, 1]) -> loc, scale [B, A]`` of head ``operator``
    (of head 0 whatever the operator for a one-head actor: flat SAC)."""

    def __init__(self, actor: MultiHeadActor):
        super().__init__()
        self.actor = actor

    def forward(self, obs: torch.Tensor, operator: torch.Tensor):
        loc, scale = self.actor(obs)
        operator = operator.clamp(max=loc.shape[1] - 1)
        idx = operator.reshape(-1, 1, 1).expand(-1, 1, loc.shape[-1])
        return loc.gather(1, idx).squeeze(1), scale.gather(1, idx).squeeze(1)


def operator_policy(actor: MultiHeadActor) -> ProbabilisticActor:
    """Stochastic by default; deterministic (tanh of the mean) under
    ``set_exploration_type(ExplorationType.DETERMINISTIC)``."""
    module = TensorDictModule(ScheduledHead(actor), in_keys=["operator_obs", "operator"], out_keys=["loc", "scale"])
    return ProbabilisticActor(module, in_keys=["loc", "scale"], out_keys=["action"], distribution_class=TanhNormal,
                              distribution_kwargs={"low": -1.0, "high": 1.0},
                              spec=Bounded(-1.0, 1.0, (actor.action_dim,)))
