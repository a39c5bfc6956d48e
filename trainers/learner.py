"""The learner: an algorithm's actor, loss and optimisers on one device, updated one guarded step
at a time.

The networks, the loss, the optimisers and every sampled batch live on ``learner.device``
(``auto``: CUDA where there is one); the envs and the acting policy stay on the CPU, where the
collector steps one env at a time (``acting``: the actor itself on a CPU learner, else a CPU copy
refreshed by ``sync_acting``). An update whose loss or gradient is not finite changes nothing and
is counted; ``learner.max_nonfinite`` of them in a row stop the run (its last checkpoint is kept).
``learner.policy_delay`` d: the actor and the temperatures take a step on every d-th update only, the
critic on every one (CrossQ's and TD3's delay; the actor's terms are not computed in between).
"""
from __future__ import annotations

import copy

import torch

from rlops.crossq import MultiOperatorCrossQLoss
from rlops.objectives import MultiOperatorSACLoss, OperatorBCLoss
from rlops.modules import MultiHeadActor, MultiHeadCritic

DEVICES = ("auto", "cpu", "cuda")


class NonFiniteError(RuntimeError):
    """Training diverged: updates kept producing non-finite losses or gradients."""


def resolve_device(name: str) -> torch.device:
    kind = str(name).split(":")[0]
    if kind not in DEVICES:
        raise ValueError(f"learner.device={name!r} is unknown; choose one of {', '.join(DEVICES)} (or cuda:<index>)")
    if kind == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if kind == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"learner.device={name} but this machine has no CUDA device torch can use "
                         "(torch.cuda.is_available() is False); use learner.device=cpu or learner.device=auto")
    device = torch.device(name)
    if device.type == "cuda" and device.index is not None and device.index >= torch.cuda.device_count():
        raise ValueError(f"learner.device={name} but only {torch.cuda.device_count()} CUDA device(s) are visible")
    return device


def adam(params, lr: float, betas: tuple[float, float] = (0.9, 0.999)) -> torch.optim.Adam:
    """Adam in one fused kernel per step (CPU and CUDA): a SAC-X update 0.89x on the 2-core CPU
    (bench/speed/update_throughput.py), where torch's default, one small kernel per tensor, spent 12 %
    of the training loop in Adam."""
    return torch.optim.Adam(params, lr=lr, betas=betas, fused=True)


def target_entropies(setting, heads: tuple[str, ...], act_dim: int, per_operator: bool = True) -> list[float]:
    """``learner.target_entropy`` per head: null, SAC's ``-act_dim`` for every head; a number, that for
    every head; a mapping ``{operator: value}``, those heads' own (the others ``-act_dim``). Flat SAC's
    one head (``task``) reads only its own key, so a recipe's operator values leave its baseline as SAC."""
    if setting is None or isinstance(setting, (int, float)):
        return [-float(act_dim) if setting is None else float(setting)] * len(heads)
    if not per_operator:
        setting = {k: v for k, v in setting.items() if k in heads}
    unknown = sorted(set(setting) - set(heads))
    if unknown:
        raise ValueError(f"learner.target_entropy names {unknown}, which this run does not train; "
                         f"it trains {', '.join(heads)} (learner.heads)")
    return [float(setting.get(h, -act_dim)) for h in heads]


class Learner:
    """The heads of ``algo`` (a ``trainers.algorithms.Algorithm``) named ``heads``, head k reading the
    observation columns ``head_inputs[k]`` (bool ``[K, D]``; None: every column). Which columns an
    operator reads is the world's business (``envs.features.head_inputs``), not the learner's."""

    def __init__(self, L, algo, obs_dim: int, act_dim: int, heads: tuple[str, ...],
                 head_inputs: torch.Tensor | None = None, trained: tuple[int, ...] | None = None):
        self.cfg = L
        self.device = resolve_device(L.device)
        self.actor = MultiHeadActor(obs_dim, act_dim, len(heads), L.hidden, L.activation, head_inputs=head_inputs)
        # trained: the heads the loss trains (None: all), the others kept at their initial weights
        self.trained_heads = heads if trained is None else tuple(heads[k] for k in trained)
        if algo.loss == "bc":
            self.loss = OperatorBCLoss(self.actor)
            self.optim = {"actor": adam(self.actor.parameters(), L.lr)}
        else:
            inputs = head_inputs if head_inputs is None or trained is None else head_inputs[list(trained)]
            critic = MultiHeadCritic(obs_dim, act_dim, len(self.trained_heads), L.hidden, L.activation,
                                     head_inputs=inputs, layer_norm=L.critic_layer_norm, batch_renorm=L.crossq)
            loss = MultiOperatorCrossQLoss if L.crossq else MultiOperatorSACLoss
            self.loss = loss(self.actor, critic, gamma=L.gamma, alpha_init=L.alpha_init,
                             target_entropy=target_entropies(L.target_entropy, self.trained_heads, act_dim,
                                                             algo.per_operator),
                             bootstrap_through_task_end=algo.per_operator, heads=trained)
            if not algo.per_operator:
                self.loss.set_keys(reward="task_reward")
            betas = self.loss.adam_betas
            self.optim = {"actor": adam(self.actor.parameters(), L.lr, betas),
                          "critic": adam(critic.parameters(), L.lr, betas), "alpha": adam([self.loss.log_alpha], L.lr)}
        self.loss.to(self.device)           # before any optimiser step: Adam's state follows the parameters
        self.params = [p for o in self.optim.values() for g in o.param_groups for p in g["params"]]
        self.acting = self.actor if self.device.type == "cpu" else copy.deepcopy(self.actor).cpu()
        if int(L.policy_delay) < 1:
            raise ValueError(f"learner.policy_delay={L.policy_delay}: the actor steps on every d-th update, d >= 1 "
                             "(1: every update)")
        self.nonfinite, self._in_a_row, self.updates = 0, 0, 0     # updates: tried, finite or not

    def update(self, batch) -> dict | None:
        """One gradient step on ``batch``; None (and nothing changed) when it was not finite. A
        policy-delayed update's out holds the critic's terms only."""
        self.updates += 1
        if isinstance(self.loss, MultiOperatorSACLoss):
            out = self.loss(batch.to(self.device), actor=(self.updates - 1) % int(self.cfg.policy_delay) == 0)
        else:
            out = self.loss(batch.to(self.device))
        for opt in self.optim.values():
            opt.zero_grad()
        total = sum(v for k, v in out.items() if k.startswith("loss_"))
        total.backward()
        grad_norm = torch.nn.utils.clip_grad_norm_(self.params, self.cfg.grad_clip)
        if not (torch.isfinite(total) and torch.isfinite(grad_norm)):
            self.nonfinite, self._in_a_row = self.nonfinite + 1, self._in_a_row + 1
            if self._in_a_row >= self.cfg.max_nonfinite:
                raise NonFiniteError(f"{self._in_a_row} updates in a row had a non-finite loss or gradient "
                                     "(training diverged); the run's last checkpoint is kept. Try a lower "
                                     "learner.lr or learner.grad_clip, and resume from it or start anew")
            return None
        self._in_a_row = 0
        for opt in self.optim.values():
            opt.step()
        if hasattr(self.loss, "update_target"):
            self.loss.update_target(self.cfg.tau)
        return out

    def sync_acting(self):
        """Copy the learner's actor into the CPU actor the collector runs (a no-op on a CPU learner)."""
        if self.acting is not self.actor:
            self.acting.load_state_dict(self.actor.state_dict())

    def state_dict(self) -> dict:
        return {"models": {"loss": self.loss.state_dict(), "actor": self.actor.state_dict()},
                "actor_args": self.actor.init_args, "optim": {k: o.state_dict() for k, o in self.optim.items()},
                "updates": self.updates}

    def load_state_dict(self, state: dict):
        self.loss.load_state_dict(state["models"]["loss"])
        for name, opt in self.optim.items():
            opt.load_state_dict(state["optim"][name])
        self.updates = state["updates"]             # also the policy delay's phase
        self.sync_acting()
