"""Evaluate a checkpoint: chained task success with the planner and per-operator success
(the paper's Algorithm 2), deterministic actions, fixed evaluation seeds.

    python -m trainers.evaluate checkpoint=<run_dir> episodes=20 [task=...] [video=true]
    python -m trainers.evaluate checkpoint=bench/policies/stack.pt episodes=50 seed=7   # an exported policy

Chained episodes have the task's own length (``conf/task/<task>.yaml``), whatever the training used.

Last line: ``chained_success=<x>``.
"""
from __future__ import annotations

from pathlib import Path

import hydra
import imageio.v2 as imageio
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from torchrl.envs.utils import ExplorationType, set_exploration_type

from envs.factory import CONF_DIR, make_env, planner_config
from rlops.evaluation import single_operator_trial
from trainers import checkpoint as ckpt
from rlops.modules import MultiHeadActor
from rlops.modules import operator_policy


@torch.no_grad()
def evaluate_policy(env, task, policy, episodes: int, operator_trials: int, seed: int,
                    frames: list | None = None) -> dict[str, float]:
    """Chained success over ``episodes`` and each operator's success over ``operator_trials``."""
    env.set_seed(seed)
    wins = 0
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for ep in range(episodes):
            td = env.reset()
            for _ in range(env.base_env.episode_steps):
                if frames is not None and ep == 0:
                    frames.append(env.base_env.render().numpy())
                td = env.step(policy(td))
                if td["next", "done"][0]:
                    break
                td = env.step_mdp(td)
            wins += bool(td["next", "terminated"][0])
        out = {"chained_success": wins / max(episodes, 1)}
        for k, name in enumerate(task.operators):
            trials = [single_operator_trial(env, policy, k) for _ in range(operator_trials)]
            trials = [t for t in trials if t is not None]
            if trials:
                out[f"success/{name}"] = sum(trials) / len(trials)
    return out


def task_config(name: str):
    """The task as ``conf/task/<name>.yaml`` defines it: chained evaluation runs the task's own
    episode length, however long the training episodes were."""
    path = CONF_DIR / "task" / f"{name}.yaml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in path.parent.glob("*.yaml")))
        raise ValueError(f"unknown task {name!r}; choose one of {known}")
    return OmegaConf.load(path)


def load_actor(state: dict, cfg) -> MultiHeadActor:
    m = state["models"]["actor"]
    obs_dim = m["inputs.masks"].shape[1]
    K, _, two_a = m["head2.weight"].shape
    inputs = m["inputs.masks"][m["inputs.group_of"]].bool()
    actor = MultiHeadActor(obs_dim, two_a // 2, K, cfg.learner.hidden, cfg.learner.activation, head_inputs=inputs)
    actor.load_state_dict(m)
    return actor


@hydra.main(config_path=str(CONF_DIR), config_name="evaluate", version_base="1.3")
def main(cfg: DictConfig) -> float:
    if cfg.checkpoint is None:
        raise ValueError("checkpoint=<run_dir or checkpoint.pt> is required")
    state = ckpt.load(cfg.checkpoint)
    train_cfg = OmegaConf.create(state["config"])
    task_cfg = cfg.task if cfg.get("task") else task_config(train_cfg.task.name)
    env_cfg = OmegaConf.merge(train_cfg.env, {"num_envs": 1, "render": bool(cfg.video)})
    env, task = make_env(task_cfg, env_cfg, planner_config(), train_cfg.operators, seed=cfg.seed)
    actor = load_actor(state, train_cfg)
    flat = train_cfg.algo == "sac"                  # one head, no operators to evaluate alone
    if not flat and actor.num_operators != len(task.operators):
        raise ckpt.CheckpointError(f"the checkpoint has {actor.num_operators} operator heads, the task's "
                                   f"domain {len(task.operators)}")
    frames = [] if cfg.video else None
    trials = 0 if flat else cfg.operator_trials
    result = evaluate_policy(env, task, operator_policy(actor), cfg.episodes, trials, cfg.seed, frames)
    for k, v in result.items():
        if k != "chained_success":        # the last line
            print(f"{k}={v:.3f}")
    if frames:
        path = Path(HydraConfig.get().runtime.output_dir) / f"{task_cfg.name}_eval_episode0.mp4"
        imageio.mimsave(path, frames, fps=20)
        print(f"video={path}")
        if cfg.wandb_mode != "disabled":
            import wandb
            run = wandb.init(project="rlops", mode=cfg.wandb_mode, dir=str(path.parent), job_type="evaluate")
            run.log({"eval/video": wandb.Video(str(path), format="mp4")})
            run.finish()
    print(f"chained_success={result['chained_success']:.3f}")
    return result["chained_success"]


if __name__ == "__main__":
    main()
