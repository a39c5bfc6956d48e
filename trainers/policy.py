"""The acting policy: the scheduled operator's head of the multi-head actor."""
from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import ProbabilisticActor, TanhNormal

from trainers.networks import MultiHeadActor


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
