"""DAgger (``algo=dagger``): the learned heads act, the scripted operators label every state they
visit with the action the scheduled operator's script would take there, and the heads are
behaviour-cloned on those labels (``rlops.objectives.OperatorBCLoss``)."""
from __future__ import annotations

from tensordict import TensorDictBase

from envs.scripted import ScriptedOperators


class ScriptedLabels:
    """``batch`` (any shape) -> the same batch with ``action`` replaced by the scripted label."""

    def __init__(self, task, num_cubes: int):
        self.expert = ScriptedOperators(task, num_cubes)

    def __call__(self, batch: TensorDictBase) -> TensorDictBase:
        flat = batch.reshape(-1).select(*self.expert.in_keys).clone()
        batch.set("action", self.expert(flat)["action"].reshape(batch["action"].shape))
        return batch
