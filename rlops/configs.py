"""rlops' pieces as nodes of TorchRL's Hydra config store (``torchrl.trainers.algorithms.configs``).

Importing this module registers, next to TorchRL's own nodes:

- ``transform/rlops_operators``: the operator transforms (predicates, per-operator rewards, the
  scheduler, the binding-relative input) built from a PDDL domain and problem and the dotted
  paths of the env's grounding, reward and observation callables; put it under TorchRL's
  ``env/transformed_env`` over any base env;
- ``rlops_scheduler/<planner|uniform|weighted|fixed|learned>``: the scheduler those transforms run
  (no TorchRL group fits: a scheduler needs the task the transform loads);
- ``network/rlops_multi_head_actor`` and ``network/rlops_multi_head_critic``;
- ``loss/rlops_multi_operator_sac`` and ``loss/rlops_operator_bc``;
- ``env/rlops_lamp_world``: the example env, a base env to try the others on.

A callable path names a function ``td -> ...`` or a class, which is built as ``cls(task, **kwargs)``
with the loaded ``SymbolicTask`` (the cube world's ``envs.grounding.CubeGrounding`` is one).
Needs Hydra: ``pip install 'rlops[configs]'``.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING
from torchrl.envs import Compose
from torchrl.trainers.algorithms.configs.envs import EnvConfig
from torchrl.trainers.algorithms.configs.objectives import LossConfig
from torchrl.trainers.algorithms.configs.transforms import TransformConfig

from rlops.schedulers import SCHEDULERS, make_scheduler
from rlops.symbolic import SymbolicTask
from rlops.transforms import operator_transforms


def resolve(path: str, task: SymbolicTask, kwargs: dict | None = None):
    """``"package.module.name"`` -> the object; a class is built as ``cls(task, **kwargs)``."""
    module, _, name = str(path).rpartition(".")
    try:
        obj = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ValueError(f"cannot import {path!r} ({exc}); give a dotted path 'package.module.name'") from exc
    return obj(task, **(kwargs or {})) if isinstance(obj, type) else obj


def make_operator_transforms(domain: str, problem: str, grounding: str, rewards: str, hold_steps: dict,
                             scheduler: dict, observation: str | None = None, observation_dim: int | None = None,
                             callable_kwargs: dict | None = None) -> Compose:
    """``transform/rlops_operators``: load the task, resolve its callables, build its scheduler."""
    task = SymbolicTask.load(domain, problem)
    kwargs = dict(callable_kwargs or {})
    sched = dict(scheduler)
    name = sched.pop("name")
    return operator_transforms(
        task, resolve(grounding, task, kwargs), resolve(rewards, task, kwargs), dict(hold_steps),
        make_scheduler(name, task, dict(hold_steps), **sched),
        resolve(observation, task, kwargs) if observation else None, observation_dim)


@dataclass
class OperatorTransformsConfig(TransformConfig):
    domain: str = MISSING
    problem: str = MISSING
    grounding: str = MISSING                 # dotted path: td -> predicates [B, atoms]
    rewards: str = MISSING                   # dotted path: (td, next_td) -> (rewards [B, K], success [B, K])
    hold_steps: dict = MISSING               # operator -> steps its effect must hold
    scheduler: Any = MISSING                 # an rlops_scheduler node
    observation: str | None = None           # dotted path: td -> binding-relative input [B, D]
    observation_dim: int | None = None
    callable_kwargs: dict = field(default_factory=dict)   # for callables given as classes
    _target_: str = "rlops.configs.make_operator_transforms"


@dataclass
class SchedulerConfig:
    name: str = "planner"
    timeout: Any = 45                        # steps, or {default: n, <operator>: n}
    seed: int = 0


@dataclass
class WeightedSchedulerConfig(SchedulerConfig):
    name: str = "weighted"
    main: str = MISSING                      # the operator chosen most often
    main_prob: float = 0.5


@dataclass
class FixedSchedulerConfig(SchedulerConfig):
    name: str = "fixed"
    operator: str = MISSING


@dataclass
class MultiHeadActorConfig:
    obs_dim: int = MISSING
    action_dim: int = MISSING
    num_operators: int = MISSING
    hidden: int = 256
    act: str = "relu"
    _target_: str = "rlops.modules.MultiHeadActor"


@dataclass
class MultiHeadCriticConfig(MultiHeadActorConfig):
    layer_norm: bool = False
    _target_: str = "rlops.modules.MultiHeadCritic"


@dataclass
class MultiOperatorSACLossConfig(LossConfig):
    actor: Any = MISSING
    critic: Any = MISSING
    gamma: float = 0.99
    alpha_init: float = 0.2
    target_entropy: Any = None            # one value, or one per head
    bootstrap_through_task_end: bool = True
    _target_: str = "rlops.objectives.MultiOperatorSACLoss"


@dataclass
class OperatorBCLossConfig(LossConfig):
    actor: Any = MISSING
    margin: float = 1e-3
    _target_: str = "rlops.objectives.OperatorBCLoss"


@dataclass
class LampWorldConfig(EnvConfig):
    num_envs: int = 2
    max_steps: int = 50
    seed: int = 0
    _target_: str = "rlops.examples.lamp_world.LampWorld"


def register_configs(cs: ConfigStore | None = None):
    cs = cs or ConfigStore.instance()
    cs.store(group="transform", name="rlops_operators", node=OperatorTransformsConfig)
    for name in SCHEDULERS:
        node = {"weighted": WeightedSchedulerConfig, "fixed": FixedSchedulerConfig}.get(name, SchedulerConfig)
        cs.store(group="rlops_scheduler", name=name, node=node(name=name))
    cs.store(group="network", name="rlops_multi_head_actor", node=MultiHeadActorConfig)
    cs.store(group="network", name="rlops_multi_head_critic", node=MultiHeadCriticConfig)
    cs.store(group="loss", name="rlops_multi_operator_sac", node=MultiOperatorSACLossConfig)
    cs.store(group="loss", name="rlops_operator_bc", node=OperatorBCLossConfig)
    cs.store(group="env", name="rlops_lamp_world", node=LampWorldConfig)


register_configs()
