"""The tray env as a node of TorchRL's config store (``env/rlops_tray``), next to rlops' own
(``rlops.configs``): ``env=rlops_tray env.task=insert`` in a TorchRL trainer config."""
from __future__ import annotations

from dataclasses import dataclass

from hydra.core.config_store import ConfigStore
from torchrl.trainers.algorithms.configs.envs import EnvConfig

import rlops.configs  # noqa: F401  (rlops' nodes with it)


@dataclass
class TrayEnvConfig(EnvConfig):
    task: str = "stack"              # conf/task/<task>.yaml
    scheduler: str = "planner"       # conf/scheduler/<scheduler>.yaml
    num_envs: int = 1
    seed: int = 0
    rewards: str = "rlops"           # rlops | paper
    undo_penalty: float = 0.0        # per other cube an operator moves off a cube or out of a slot
    scene_objects: int = 0           # operator inputs also show this many nearest other cubes and slots
    _target_: str = "envs.factory.tray_env"


ConfigStore.instance().store(group="env", name="rlops_tray", node=TrayEnvConfig)
