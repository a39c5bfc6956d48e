"""Multi-operator SAC (SAC-X's joint loss): K operators, one learned temperature each, every head
trained on every transition with its own reward, in one batched pass.

Per operator k it is TorchRL's ``SACLoss`` (v2, clipped double Q, ``loss_function="l2"``):
``loss_qvalue_k = mean_b sum_twin (Q_k(s, a) - y_k)^2`` with
``y_k = r_k + gamma (1 - terminated) (min_twin Q'_k(s', a'_k) - alpha_k log pi_k(a'_k | s'))``
(``gamma ** steps_to_next_obs`` for n-step transitions, ``trainers.nstep``),
``loss_actor_k = mean_b (alpha_k log pi_k(a_k | s) - min_twin Q_k(s, a_k))`` (critic weights
detached), ``loss_alpha_k = mean_b (-log alpha_k (log pi_k + target_entropy))``; the losses are
summed over operators. A test checks it equals K separate ``SACLoss`` instances on one batch.

Two things differ from one ``SACLoss`` per operator, both because an operator is not the task:
- ``s'`` is read from ``bootstrap_key`` (``rlops.transforms.OperatorObservation`` writes the next
  state under the binding the transition was taken with) when the batch has it: at a scheduler
  switch ``next.operator_obs`` already describes the next operator's binding.
- ``bootstrap_through_task_end=True`` (operator heads) ignores ``terminated``: the task's success
  ends the episode, which for an operator with dense positive rewards is a time limit, not a
  terminal state (a terminal target of r alone would teach the stack head that holding beats
  releasing). Flat SAC on the task reward keeps ``terminated``.

Both losses here return the scalar terms to minimise as ``loss_*`` (their sum is the update, as in
TorchRL) and ``per_operator``: diagnostics ``[K]`` in the domain's operator order.
"""
from __future__ import annotations

import copy

import torch
from tensordict import TensorDict, TensorDictBase
from torch.func import functional_call
from torchrl.modules import TanhNormal
from torchrl.objectives import LossModule

from trainers.networks import MultiHeadActor, MultiHeadCritic
from trainers.nstep import STEPS_KEY


class MultiOperatorSACLoss(LossModule):
    def __init__(self, actor: MultiHeadActor, critic: MultiHeadCritic, *, gamma: float = 0.99,
                 alpha_init: float = 0.2, target_entropy: float | None = None,
                 observation_key: str = "operator_obs", reward_key: str = "reward",
                 bootstrap_key: str = "operator_obs_bootstrap", bootstrap_through_task_end: bool = True):
        super().__init__()
        self.actor, self.critic = actor, critic
        self.target_critic = copy.deepcopy(critic).requires_grad_(False)
        K, A = actor.num_operators, actor.action_dim
        self.log_alpha = torch.nn.Parameter(torch.full((K,), float(alpha_init)).log())
        self.target_entropy = -float(A) if target_entropy is None else float(target_entropy)
        self.gamma, self.observation_key, self.reward_key = float(gamma), observation_key, reward_key
        self.bootstrap_key, self.bootstrap_through_task_end = bootstrap_key, bool(bootstrap_through_task_end)

    def _policy(self, obs: torch.Tensor) -> TanhNormal:
        loc, scale = self.actor(obs)
        return TanhNormal(loc, scale, low=-1.0, high=1.0)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        obs = td[self.observation_key]
        next_obs = td["next"].get(self.bootstrap_key, None)
        next_obs = td["next", self.observation_key] if next_obs is None else next_obs
        K = self.actor.num_operators
        alpha = self.log_alpha.detach().exp()                                          # [K]
        reward = td["next", self.reward_key]                                           # [B, K]
        terminated = td["next", "terminated"].float()                                  # [B, 1]
        not_done = torch.ones_like(terminated) if self.bootstrap_through_task_end else 1.0 - terminated
        steps = td.get(STEPS_KEY, None)                                                # n-step returns
        discount = self.gamma if steps is None else self.gamma ** steps.float()
        with torch.no_grad():
            next_action, next_log_prob = self._policy(next_obs).rsample_and_log_prob()
            next_value = self.target_critic(next_obs, next_action).min(0).values - alpha * next_log_prob
            target = reward + discount * not_done * next_value                        # [B, K]
        action = td["action"].unsqueeze(1).expand(-1, K, -1)
        q = self.critic(obs, action)                                                   # [2, B, K]
        loss_qvalue = (q - target).pow(2).sum(0).mean(0)                               # [K]

        new_action, log_prob = self._policy(obs).rsample_and_log_prob()                # [B, K, A], [B, K]
        detached = {k: v.detach() for k, v in self.critic.named_parameters()}
        q_new = functional_call(self.critic, detached, (obs, new_action)).min(0).values
        loss_actor = (alpha * log_prob - q_new).mean(0)                                 # [K]
        loss_alpha = (-self.log_alpha * (log_prob.detach() + self.target_entropy)).mean(0)
        per_operator = {"loss_actor": loss_actor.detach(), "loss_qvalue": loss_qvalue.detach(),
                        "loss_alpha": loss_alpha.detach(), "alpha": alpha,
                        "entropy": -log_prob.detach().mean(0), "q": q.detach().mean((0, 1))}
        return TensorDict({"loss_actor": loss_actor.sum(), "loss_qvalue": loss_qvalue.sum(),
                           "loss_alpha": loss_alpha.sum(), "per_operator": per_operator}, batch_size=[])

    @torch.no_grad()
    def update_target(self, tau: float):
        """Soft update of the target critic: theta' <- (1 - tau) theta' + tau theta."""
        for p_t, p in zip(self.target_critic.parameters(), self.critic.parameters()):
            p_t.lerp_(p, tau)


class OperatorBCLoss(LossModule):
    """Behaviour cloning per operator: each head maximises the likelihood of the demonstrated
    actions of the transitions its operator was scheduled for (one batched pass over all heads,
    then the scheduled head's log-likelihood gathered per transition). Demonstrated actions are
    pulled inside (-1, 1) by ``margin`` so the tanh-Gaussian log-likelihood stays finite at the
    gripper's +-1 commands."""

    def __init__(self, actor: MultiHeadActor, *, observation_key: str = "operator_obs", margin: float = 1e-3):
        super().__init__()
        self.actor, self.observation_key, self.margin = actor, observation_key, float(margin)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        loc, scale = self.actor(td[self.observation_key])                              # [B, K, A]
        K = self.actor.num_operators
        op = td["operator"].reshape(-1).clamp(max=K - 1)
        rows = torch.arange(op.shape[0], device=op.device)
        target = td["action"].clamp(-1 + self.margin, 1 - self.margin)
        log_prob = TanhNormal(loc[rows, op], scale[rows, op], low=-1.0, high=1.0).log_prob(target)   # [B]
        counts = torch.bincount(op, minlength=K).float()
        per_operator = torch.zeros(K, device=op.device).index_add(0, op, -log_prob.detach()) / counts.clamp(min=1)
        return TensorDict({"loss_actor": -log_prob.mean(),
                           "per_operator": {"loss_actor": per_operator, "samples": counts}}, batch_size=[])
