"""A trained policy opened from its checkpoint, a run directory or an exported file: the one way from
a checkpoint to the config it trained with, its actor, and an env of its world to run it in.
Evaluation, export and every bench script open checkpoints here.

    trained = Trained.open("bench/policies/stack.pt")
    env, task = trained.env(seed=5000)            # the trained task, its own episode length, the planner
    evaluate_policy(env, task, trained.policy(), episodes=50, operator_trials=20, seed=5000)
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from envs.factory import make_env, planner_config, task_config
from rlops.modules import MultiHeadActor, operator_policy
from trainers import checkpoint as ckpt
from trainers.algorithms import Algorithm, algorithm


@dataclass
class Trained:
    path: Path
    state: dict              # the checkpoint as ``trainers.checkpoint.load`` read it
    config: DictConfig       # the config it trained with

    @classmethod
    def open(cls, path) -> Trained:
        state = ckpt.load(path)
        return cls(Path(path), state, OmegaConf.create(state["config"]))

    @property
    def frames(self) -> int:
        return self.state["frames"]

    @property
    def tasks(self) -> tuple[str, ...]:
        """The tasks its training episodes ran (``task_mix``, or its task alone)."""
        return tuple(self.config.get("task_mix") or (self.config.task.name,))

    @property
    def algorithm(self) -> Algorithm:
        return algorithm(self.config.algo)

    @property
    def trained_heads(self) -> tuple[str, ...] | None:
        """The operators whose heads trained (``learner.heads``); None: every one."""
        heads = self.config.learner.get("heads")
        return None if heads is None else tuple(heads)

    @cached_property
    def actor(self) -> MultiHeadActor:
        actor = MultiHeadActor(**self.state["actor_args"])
        actor.load_state_dict(self.state["models"]["actor"])
        return actor

    def policy(self):
        """The scheduled operator's head acting (stochastic; deterministic under ``set_exploration_type``)."""
        return operator_policy(self.actor)

    def env(self, task=None, scheduler=None, seed: int = 0, render: bool = False):
        """``(env, task model)`` of the trained world: ``task`` a name or a task config (default: the
        trained task as ``conf/task`` defines it, so its own episode length), ``scheduler`` a scheduler
        config (default: the planner). Refuses a task whose domain has other operators than the heads."""
        task = self.config.task.name if task is None else task
        task_cfg = task_config(task) if isinstance(task, str) else task
        env_cfg = OmegaConf.merge(self.config.env, {"num_envs": 1, "render": render})
        env, model = make_env(task_cfg, env_cfg, scheduler or planner_config(), self.config.operators, seed=seed)
        if self.algorithm.per_operator and self.actor.num_operators != len(model.operators):
            env.close()
            raise ckpt.CheckpointError(f"{self.path} has {self.actor.num_operators} operator heads, task "
                                       f"{task_cfg.name}'s domain {len(model.operators)} operators")
        return env, model
