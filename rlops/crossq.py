"""CrossQ (Bhatt et al., ICLR 2024) on SAC-X's joint loss: more learning per update without a target
network.

``MultiOperatorCrossQLoss`` is ``MultiOperatorSACLoss`` with two changes, as in CrossQ and TorchRL's
``CrossQLoss``: the critic is batch-renormalised (``MultiHeadCritic(batch_renorm=True)``) and has no
target copy; it scores ``(s, a)`` and ``(s', a'_k)`` in one pass over the concatenated batch, so its
normalisation statistics cover both the replayed and the policy's next actions (two passes would
normalise each by its own, the mismatch that breaks batch normalisation in critics), and the
target is that pass's next-state value, detached. The actor's term reads the critic with its
running statistics. Each head keeps its own reward, temperature and target entropy, and the
bootstrap through the task's end (``rlops.objectives``).
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from rlops.modules import MultiHeadActor, MultiHeadCritic
from rlops.objectives import MultiOperatorSACLoss


class MultiOperatorCrossQLoss(MultiOperatorSACLoss):
    adam_betas = (0.5, 0.999)   # CrossQ's (and TorchRL's sota config): a shorter momentum for a target that moves

    def __init__(self, actor: MultiHeadActor, critic: MultiHeadCritic, **kwargs):
        if not critic.batch_renorm:
            raise ValueError("CrossQ needs a batch-renormalised critic: MultiHeadCritic(..., batch_renorm=True)")
        super().__init__(actor, critic, **kwargs)
        del self.target_critic

    def forward(self, td: TensorDictBase, actor: bool = True) -> TensorDictBase:
        obs, next_obs, action, reward, discount, not_done = self._transitions(td)
        K, B = self.critic.num_operators, obs.shape[0]
        alpha = self.log_alpha.detach().exp()                                          # [K]
        with torch.no_grad():
            next_action, next_log_prob = self._policy(next_obs).rsample_and_log_prob()
        q_both = self.critic(torch.cat([obs, next_obs]), torch.cat([action.unsqueeze(1).expand(-1, K, -1), next_action]),
                             batch_stats=True)                                         # [2, 2B, K]
        q, q_next = q_both[:, :B], q_both[:, B:].detach()
        target = reward + discount * not_done * (q_next.min(0).values - alpha * next_log_prob)   # [B, K]
        loss_qvalue = (q - target).pow(2).sum(0).mean(0)                               # [K]
        if not actor:
            return self._losses(loss_qvalue, q)

        new_action, log_prob = self._policy(obs).rsample_and_log_prob()                # [B, K, A], [B, K]
        with torch.no_grad():
            embedded = self.critic.embed(obs)                                          # running statistics
        q_new = self.critic.value(embedded, new_action, detach_weights=True).min(0).values
        return self._losses(loss_qvalue, q, *self._actor_terms(alpha, log_prob, q_new))

    def update_target(self, tau: float):
        """Nothing to update: CrossQ bootstraps from the critic itself."""
