"""Evaluate a checkpoint: chained task success with the planner and per-operator success
(the paper's Algorithm 2), deterministic actions, fixed evaluation seeds.

    python -m trainers.evaluate checkpoint=<run_dir> episodes=20 [task=...] [video=true]
    python -m trainers.evaluate checkpoint=bench/policies/stack.pt episodes=50 seed=7   # an exported policy

Chained episodes have the task's own length (``conf/task/<task>.yaml``), whatever the training used.

Last line: ``chained_success=<x>``.
"""
from __future__ import annotations

import sys
from pathlib import Path

import hydra
import imageio.v2 as imageio
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from torchrl.envs.utils import ExplorationType, set_exploration_type

from envs.factory import CONF_DIR
from rlops.evaluation import single_operator_trial
from rlops.stats import OperatorStats
from trainers.runs import quote_paths
from trainers.trained import Trained


@torch.no_grad()
def evaluate_policy(env, task, policy, episodes: int, operator_trials: int, seed: int,
                    frames: list | None = None, operators=None) -> dict[str, float]:
    """Chained success over ``episodes`` and each operator's success over its trials (``trials/<op>``
    of ``operator_trials`` began: the others never reached the operator's preconditions); also
    how many times per chained episode the planner started each operator (``chained_runs/<op>``):
    a chain retries an operator whose run failed, a trial (Algorithm 2) runs it once. ``operators``:
    the names tried alone (default: all; a run's untrained heads, ``learner.heads``, are not)."""
    env.set_seed(seed)
    wins, stats = 0, OperatorStats(task.operators)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for ep in range(episodes):
            td = env.reset()
            for _ in range(env.base_env.episode_steps):
                if frames is not None and ep == 0:
                    frames.append(env.base_env.render().numpy())
                td = env.step(policy(td))
                stats.update(td["operator"][:1], td["sched_steps"][:1] == 0, td["next", "operator_success"][:1])
                if td["next", "done"][0]:
                    break
                td = env.step_mdp(td)
            stats.close()
            wins += bool(td["next", "terminated"][0])
        out = {"chained_success": wins / max(episodes, 1)}
        out.update({f"chained_runs/{name}": s["runs"] / episodes for name, s in stats.summary().items() if s["runs"]})
        for k, name in enumerate(task.operators):
            if operators is not None and name not in operators:
                continue
            trials = [single_operator_trial(env, policy, k) for _ in range(operator_trials)]
            trials = [t for t in trials if t is not None]
            if trials:           # a trial whose operator never became applicable does not count
                out[f"success/{name}"], out[f"trials/{name}"] = sum(trials) / len(trials), len(trials)
    return out


@hydra.main(config_path=str(CONF_DIR), config_name="evaluate", version_base="1.3")
def main(cfg: DictConfig) -> float:
    if cfg.checkpoint is None:
        raise ValueError("checkpoint=<run_dir or checkpoint.pt> is required")
    trained = Trained.open(cfg.checkpoint)
    env, task = trained.env(cfg.task if cfg.get("task") else None, seed=cfg.seed, render=bool(cfg.video))
    frames = [] if cfg.video else None
    trials = cfg.operator_trials if trained.algorithm.per_operator else 0     # flat SAC: no operators alone
    result = evaluate_policy(env, task, trained.policy(), cfg.episodes, trials, cfg.seed, frames,
                             trained.trained_heads)
    for k, v in result.items():
        if k != "chained_success":        # the last line
            print(f"{k}={v:.3f}")
    if frames:
        path = Path(HydraConfig.get().runtime.output_dir) / f"{env.base_env.task}_eval_episode0.mp4"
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
    sys.argv = quote_paths(sys.argv)
    main()
