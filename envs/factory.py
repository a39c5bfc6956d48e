"""Builds the operator-conditioned tray env from Hydra config groups (task, env, scheduler, operators)."""
from __future__ import annotations

from pathlib import Path

from envs.features import CubeOperatorObservation
from envs.grounding import CubeGrounding
from envs.maniskill_env import ManiSkillEnv
from envs.rewards import CubeRewards
from rlops.schedulers import make_scheduler
from rlops.symbolic import SymbolicTask
from rlops.transforms import operator_env

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def conf_path(path: str) -> Path:
    """Paths in configs are relative to ``conf/`` unless absolute."""
    p = Path(path)
    return p if p.is_absolute() else CONF_DIR / p


def planner_config():
    """The paper's scheduler config: chained evaluation always runs with it."""
    from omegaconf import OmegaConf
    return OmegaConf.load(CONF_DIR / "scheduler" / "planner.yaml")


def task_config(name: str):
    """The task as ``conf/task/<name>.yaml`` defines it: chained evaluation runs the task's own
    episode length, however long the training episodes were."""
    from omegaconf import OmegaConf
    path = CONF_DIR / "task" / f"{name}.yaml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in path.parent.glob("*.yaml")))
        raise ValueError(f"unknown task {name!r}; choose one of {known}")
    return OmegaConf.load(path)


def load_task(task_cfg) -> SymbolicTask:
    return SymbolicTask.load(conf_path(task_cfg.domain), conf_path(task_cfg.problem))


def make_env(task_cfg, env_cfg, scheduler_cfg, operators_cfg, seed: int = 0):
    """ManiSkill tray env + predicates + per-operator rewards + scheduler; returns (env, task)."""
    task = load_task(task_cfg)
    base = ManiSkillEnv(task=task_cfg.name, num_envs=env_cfg.num_envs, backend=env_cfg.backend,
                        num_cubes=task_cfg.num_cubes, episode_steps=task_cfg.episode_steps,
                        yaw_range_deg=env_cfg.yaw_range_deg, render=env_cfg.render, seed=seed)
    options = {k: v for k, v in dict(scheduler_cfg).items() if k != "name"}
    scheduler = make_scheduler(scheduler_cfg.name, task, operators_cfg.hold_steps,
                               timeout=operators_cfg.timeout, seed=seed, **options)
    rewards = CubeRewards(task, base.num_cubes, env_cfg.rewards, env_cfg.undo_penalty)
    features = CubeOperatorObservation(task, base.num_cubes, env_cfg.scene_objects)
    env = operator_env(base, task, CubeGrounding(task, base.num_cubes), rewards,
                       dict(operators_cfg.hold_steps), scheduler, features, features.dim)
    return env, task


def tray_env(task: str = "stack", scheduler: str = "planner", num_envs: int = 1, seed: int = 0, rewards: str = "rlops",
             undo_penalty: float = 0.0, scene_objects: int = 0):
    """The tray task's operator env with the defaults of ``conf/`` (``env/rlops_tray`` in TorchRL's
    config store, ``envs.configs``)."""
    from omegaconf import OmegaConf
    conf = lambda group, name: OmegaConf.load(CONF_DIR / group / f"{name}.yaml")
    env_cfg = OmegaConf.merge(conf("env", "tray"), {"num_envs": num_envs, "rewards": rewards, "undo_penalty": undo_penalty,
                                                    "scene_objects": scene_objects})
    return make_env(conf("task", task), env_cfg, conf("scheduler", scheduler), conf("operators", "paper"), seed=seed)[0]
