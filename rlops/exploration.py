"""Exploration held over several steps, for commands that only act when held.

A Gaussian policy explores each step on its own. Some commands take effect only held: the Panda's
gripper command is a finger position target, and a held cube is let go only when the command stays
above about +0.2 for a few steps (the fingers must travel). A stack head whose gripper sits at -0.5
+- 0.2 almost never does that, so its critic never sees a placed cube let go and prices opening as
what it has seen: fingers loosened for one step, then closed again (bench/RESULTS.md, "STACK on
every seed"). ``HeldActionNoise`` sometimes replaces chosen action dimensions by one uniform draw
held for a few steps, only while chosen operators are scheduled, so the replay data holds committed
commands the head's own noise cannot produce. Off-policy SAC learns from them as from any action.

It acts only under TorchRL's random exploration type, so deterministic evaluation is untouched
(as ``torchrl.modules.AdditiveGaussianModule``). Its hold state lives in the module (one row per
env of the batch it acts on); a restarted collector starts with no hold.
"""
from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import NestedKey, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, exploration_type


class HeldActionNoise(TensorDictModuleBase):
    """Each step, with probability ``prob`` per env not already holding, a hold of ``steps`` steps
    begins: action ``dims`` are set to one uniform draw in ``[low, high]`` and kept there. Only while
    the ``operator`` key is one of ``operators`` (``None``: whatever runs); a switch ends the hold."""

    def __init__(self, dims: Sequence[int], prob: float, steps: int, operators: Sequence[int] | None = None,
                 low: float = -1.0, high: float = 1.0, action_key: NestedKey = "action",
                 operator_key: NestedKey = "operator"):
        super().__init__()
        if not 0.0 <= prob <= 1.0:
            raise ValueError(f"prob={prob}: a probability per step, in [0, 1]")
        if steps < 1 or not dims:
            raise ValueError(f"steps={steps}, dims={list(dims)}: a hold needs at least one step and one dimension")
        self.dims, self.prob, self.steps = list(dims), float(prob), int(steps)
        self.operators = None if operators is None else torch.as_tensor(list(operators), dtype=torch.long)
        self.low, self.high = float(low), float(high)
        self.action_key, self.operator_key = action_key, operator_key
        self.in_keys = [action_key] + ([operator_key] if operators is not None else [])
        self.out_keys = [action_key]
        self.left: torch.Tensor | None = None        # [N] steps of the hold still to go
        self.value: torch.Tensor | None = None       # [N, len(dims)] the held command

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        if exploration_type() not in (ExplorationType.RANDOM, None):
            return td
        action = td.get(self.action_key)
        flat = action.reshape(-1, action.shape[-1]).clone()
        n = flat.shape[0]
        if self.left is None or self.left.shape[0] != n:
            self.left = torch.zeros(n, dtype=torch.long)
            self.value = torch.zeros(n, len(self.dims))
        eligible = torch.ones(n, dtype=torch.bool)
        if self.operators is not None:
            eligible = torch.isin(td.get(self.operator_key).reshape(n), self.operators)
        self.left = torch.where(eligible, self.left, 0)
        start = eligible & (self.left == 0) & (torch.rand(n) < self.prob)
        draw = self.low + (self.high - self.low) * torch.rand(n, len(self.dims))
        self.value = torch.where(start.unsqueeze(-1), draw, self.value)
        self.left = torch.where(start, self.steps, self.left)
        held = self.left > 0
        flat[:, self.dims] = torch.where(held.unsqueeze(-1), self.value.to(flat), flat[:, self.dims])
        self.left = (self.left - 1).clamp(min=0)
        td.set(self.action_key, flat.reshape(action.shape))
        return td
