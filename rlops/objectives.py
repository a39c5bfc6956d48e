"""Multi-operator SAC (SAC-X's joint loss): K operators, one learned temperature each, every head
trained on every transition with its own reward, in one batched pass.

Per operator k it is TorchRL's ``SACLoss`` (v2, clipped double Q, ``loss_function="l2"``):
``loss_qvalue_k = mean_b sum_twin (Q_k(s, a) - y_k)^2`` with
``y_k = r_k + gamma (1 - terminated) (min_twin Q'_k(s', a'_k) - alpha_k log pi_k(a'_k | s'))``
(``gamma ** steps_to_next_obs`` for n-step transitions, ``rlops.nstep``),
``loss_actor_k = mean_b (alpha_k log pi_k(a_k | s) - min_twin Q_k(s, a_k))`` (critic weights
detached), ``loss_alpha_k = mean_b (-log alpha_k (log pi_k + target_entropy_k))``; the losses are
summed over operators; ``target_entropy`` is one value for every head (default ``-A``) or one per
head. A test checks it equals K separate ``SACLoss`` instances on one batch.
``heads`` (indices) trains only those of the actor's heads, the critic having one head for each:
the heads of operators a task's plans never schedule cost the update without learning anything.

Two things differ from one ``SACLoss`` per operator, both because an operator is not the task:
- ``s'`` is read from the ``bootstrap`` key (``rlops.transforms.OperatorObservation`` writes the next
  state under the binding the transition was taken with) when the batch has it: at a scheduler
  switch ``next.operator_obs`` already describes the next operator's binding.
- ``bootstrap_through_task_end=True`` (operator heads) ignores ``terminated``: the task's success
  ends the episode, which for an operator with dense positive rewards is a time limit, not a
  terminal state (a terminal target of r alone would teach the stack head that holding beats
  releasing). Flat SAC on the task reward keeps ``terminated``.

Keys follow TorchRL's ``LossModule`` conventions: ``loss.set_keys(reward="task_reward")`` (flat
SAC on the task's reward), ``set_keys(observation=...)`` for another env's input. Both losses here
return the scalar terms to minimise as ``loss_*`` (their sum is the update, as in
TorchRL) and ``per_operator``: diagnostics ``[K]`` in the domain's operator order.
"""
from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from tensordict import NestedKey, TensorDict, TensorDictBase
from torchrl.modules import TanhNormal
from torchrl.objectives import LossModule

from rlops.modules import MultiHeadActor, MultiHeadCritic
from rlops.nstep import STEPS_KEY


class MultiOperatorSACLoss(LossModule):
    @dataclass
    class _AcceptedKeys:
        """The tensordict keys the loss reads (TorchRL's ``set_keys``)."""
        observation: NestedKey = "operator_obs"
        bootstrap: NestedKey = "operator_obs_bootstrap"      # under ``next``; falls back to observation
        action: NestedKey = "action"
        reward: NestedKey = "reward"                         # under ``next``: ``[B, K]``
        terminated: NestedKey = "terminated"                 # under ``next``
        steps_to_next_obs: NestedKey = STEPS_KEY

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    adam_betas = (0.9, 0.999)       # the optimiser's for actor and critic (Adam's defaults; CrossQ's differ)

    def __init__(self, actor: MultiHeadActor, critic: MultiHeadCritic, *, gamma: float = 0.99,
                 alpha_init: float = 0.2, target_entropy: float | Sequence[float] | None = None,
                 bootstrap_through_task_end: bool = True, heads: Sequence[int] | None = None):
        super().__init__()
        self.actor, self.critic = actor, critic
        self.target_critic = copy.deepcopy(critic).requires_grad_(False)
        K, A = (actor.num_operators if heads is None else len(heads)), actor.action_dim
        if critic.num_operators != K:
            raise ValueError(f"the critic has {critic.num_operators} heads for the {K} actor heads this loss trains")
        # heads: the actor's heads this loss trains (indices; None: all), each on its own reward column
        self.register_buffer("heads", None if heads is None else torch.as_tensor(heads, dtype=torch.long),
                             persistent=False)
        self.log_alpha = torch.nn.Parameter(torch.full((K,), float(alpha_init)).log())
        target = torch.as_tensor(-float(A) if target_entropy is None else target_entropy, dtype=torch.float32)
        if target.shape not in ((), (K,)):
            raise ValueError(f"target_entropy has shape {tuple(target.shape)}; expected one value or one per head ({K})")
        self.register_buffer("target_entropy", target.expand(K).clone(), persistent=False)   # [K]
        self.gamma, self.bootstrap_through_task_end = float(gamma), bool(bootstrap_through_task_end)

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        """No value estimator: the targets are computed in ``forward``."""

    @property
    def in_keys(self) -> list[NestedKey]:
        """What ``forward`` reads (the bootstrap and n-step keys only where present): all a replay
        buffer needs to keep of a transition."""
        k = self.tensor_keys
        return [k.observation, k.action, k.steps_to_next_obs,
                *(("next", key) for key in (k.bootstrap, k.observation, k.reward, k.terminated))]

    def _policy(self, obs: torch.Tensor) -> TanhNormal:
        loc, scale = self.actor(obs, self.heads)
        return TanhNormal(loc, scale, low=-1.0, high=1.0)

    def _transitions(self, td: TensorDictBase):
        """``obs, next_obs, action [B, A], reward [B, K], discount, not_done [B, 1]`` of a batch."""
        keys = self.tensor_keys
        next_obs = td["next"].get(keys.bootstrap, None)
        next_obs = td["next", keys.observation] if next_obs is None else next_obs
        terminated = td["next", keys.terminated].float()
        not_done = torch.ones_like(terminated) if self.bootstrap_through_task_end else 1.0 - terminated
        steps = td.get(keys.steps_to_next_obs, None)                                   # n-step returns
        discount = self.gamma if steps is None else self.gamma ** steps.float()
        reward = td["next", keys.reward]
        reward = reward if self.heads is None else reward.index_select(-1, self.heads)
        return td[keys.observation], next_obs, td[keys.action], reward, discount, not_done

    def forward(self, td: TensorDictBase, actor: bool = True) -> TensorDictBase:
        """The critic's term, and the actor's and temperatures' unless ``actor=False`` (a policy-delayed
        update, ``learner.policy_delay``: those terms are neither computed nor returned)."""
        obs, next_obs, action, reward, discount, not_done = self._transitions(td)
        K = self.critic.num_operators
        alpha = self.log_alpha.detach().exp()                                          # [K]
        with torch.no_grad():
            next_action, next_log_prob = self._policy(next_obs).rsample_and_log_prob()
            next_value = self.target_critic(next_obs, next_action).min(0).values - alpha * next_log_prob
            target = reward + discount * not_done * next_value                        # [B, K]
        embedded = self.critic.embed(obs)                 # once for both terms: the observation is the same
        q = self.critic.value(embedded, action.unsqueeze(1).expand(-1, K, -1))          # [2, B, K]
        loss_qvalue = (q - target).pow(2).sum(0).mean(0)                               # [K]
        if not actor:
            return self._losses(loss_qvalue, q)

        new_action, log_prob = self._policy(obs).rsample_and_log_prob()                # [B, K, A], [B, K]
        q_new = self.critic.value(embedded.detach(), new_action, detach_weights=True).min(0).values
        return self._losses(loss_qvalue, q, *self._actor_terms(alpha, log_prob, q_new))

    def _actor_terms(self, alpha, log_prob, q_new):
        """``loss_actor, loss_alpha [K]`` and what they read, from the new actions' log-probabilities and values."""
        loss_actor = (alpha * log_prob - q_new).mean(0)                                 # [K]
        loss_alpha = (-self.log_alpha * (log_prob.detach() + self.target_entropy)).mean(0)
        return loss_actor, loss_alpha, alpha, log_prob

    @staticmethod
    def _losses(loss_qvalue, q, loss_actor=None, loss_alpha=None, alpha=None, log_prob=None) -> TensorDictBase:
        """The terms to minimise, summed over operators, and each operator's diagnostics (the critic's
        alone on a policy-delayed update)."""
        per_operator = {"loss_qvalue": loss_qvalue.detach(), "q": q.detach().mean((0, 1))}
        losses = {"loss_qvalue": loss_qvalue.sum()}
        if loss_actor is not None:
            per_operator.update({"loss_actor": loss_actor.detach(), "loss_alpha": loss_alpha.detach(),
                                 "alpha": alpha, "entropy": -log_prob.detach().mean(0)})
            losses.update({"loss_actor": loss_actor.sum(), "loss_alpha": loss_alpha.sum()})
        return TensorDict({**losses, "per_operator": per_operator}, batch_size=[])

    @torch.no_grad()
    def update_target(self, tau: float):
        """Soft update of the target critic: theta' <- (1 - tau) theta' + tau theta."""
        for p_t, p in zip(self.target_critic.parameters(), self.critic.parameters()):
            p_t.lerp_(p, tau)


class OperatorBCLoss(LossModule):
    """Behaviour cloning per operator, on the transitions each operator was scheduled for (one
    batched pass over all heads, then the scheduled head gathered per transition): the head's
    deterministic action (tanh of its mean) is regressed onto the demonstrated action, and its scale
    maximises the tanh-Gaussian likelihood around that mean held fixed. Likelihood alone let a DAgger
    stack head settle on a wide scale and a mean near 0 where 79 % of its labels were full speed down
    (bench/RESULTS.md, finding 8). Demonstrated actions are pulled inside (-1, 1) by ``margin`` so the
    likelihood stays finite at the gripper's +-1 commands."""

    @dataclass
    class _AcceptedKeys:
        """The tensordict keys the loss reads (TorchRL's ``set_keys``)."""
        observation: NestedKey = "operator_obs"
        action: NestedKey = "action"
        operator: NestedKey = "operator"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys

    def __init__(self, actor: MultiHeadActor, *, margin: float = 1e-3):
        super().__init__()
        self.actor, self.margin = actor, float(margin)

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        """No value estimator."""

    @property
    def in_keys(self) -> list[NestedKey]:
        """What ``forward`` reads."""
        return [self.tensor_keys.observation, self.tensor_keys.action, self.tensor_keys.operator]

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        keys = self.tensor_keys
        loc, scale = self.actor(td[keys.observation])                                  # [B, K, A]
        K = self.actor.num_operators
        op = td[keys.operator].reshape(-1).clamp(max=K - 1)
        rows = torch.arange(op.shape[0], device=op.device)
        loc, scale, target = loc[rows, op], scale[rows, op], td[keys.action]
        regression = (torch.tanh(loc) - target).pow(2).sum(-1)                                      # [B]
        spread = -TanhNormal(loc.detach(), scale, low=-1.0, high=1.0).log_prob(
            target.clamp(-1 + self.margin, 1 - self.margin))                                         # [B]
        counts = torch.bincount(op, minlength=K).float()
        per_op = lambda x: torch.zeros(K, device=op.device).index_add(0, op, x.detach()) / counts.clamp(min=1)
        return TensorDict({"loss_actor": regression.mean(), "loss_scale": spread.mean(),
                           "per_operator": {"loss_actor": per_op(regression), "loss_scale": per_op(spread),
                                            "samples": counts}}, batch_size=[])
