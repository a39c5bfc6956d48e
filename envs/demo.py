"""Main job until training exists: scripted operators chained by the scheduler.

    python -m envs.demo task=stack episodes=20 seed=0 [video=true] [scheduler=uniform]

Prints each episode's operator sequence and outcome, each operator's success over its runs (each
run starts where the scheduler found its preconditions true; runs the planner superseded before
their success test held are counted apart, see ``rlops.stats``) and, as its last line,
``success_rate=<x> episodes=<n>``. ``video=true`` writes an mp4 of the first episode.
"""
from __future__ import annotations

import sys
from pathlib import Path

import hydra
import imageio.v2 as imageio
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from envs.factory import CONF_DIR, make_env
from envs.scripted import ScriptedOperators
from rlops.stats import OperatorStats
from rlops.transforms import schedule_of


def run_episode(env, policy, task, stats: OperatorStats | None = None, frames: list | None = None):
    """One episode of env 0; returns (success, steps, operator sequence as text)."""
    td = env.reset()
    sequence, last = [], None
    for step in range(env.base_env.episode_steps):
        op, binding = int(td["operator"][0]), tuple(td["binding"][0].tolist())
        if (op, binding) != last:
            args = ",".join(task.objects[i] for i in binding[1:] if i >= 0)
            sequence.append(f"{task.operators[op]}({args})")
            last = (op, binding)
        if frames is not None:
            frames.append(env.base_env.render().numpy())
        td = env.step(policy(td))
        if stats is not None:
            stats.update(td["operator"], td["sched_steps"] == 0, td["next", "operator_success"])
        if td["next", "done"][0]:
            break
        td = env.step_mdp(td)
    if stats is not None:
        stats.close()
    return bool(td["next", "terminated"][0]), step + 1, " ".join(sequence)


@hydra.main(config_path=str(CONF_DIR), config_name="demo", version_base="1.3")
def main(cfg: DictConfig) -> float:
    if cfg.episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {cfg.episodes}")
    torch.manual_seed(cfg.seed)
    env_cfg = OmegaConf.merge(cfg.env, {"num_envs": 1, "render": bool(cfg.video)})
    env, task = make_env(cfg.task, env_cfg, cfg.scheduler, cfg.operators, seed=cfg.seed)
    policy = ScriptedOperators(task, env.base_env.num_cubes)
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    timeouts = schedule_of(env).scheduler.timeout
    wins, stats = 0, OperatorStats(task.operators, timeouts)
    bar = tqdm(range(cfg.episodes), desc=f"{cfg.task.name}", file=sys.stderr)
    for ep in bar:
        frames = [] if (cfg.video and ep == 0) else None
        success, steps, sequence = run_episode(env, policy, task, stats, frames)
        wins += success
        bar.set_postfix(success=f"{wins}/{ep + 1}")
        tqdm.write(f"episode {ep}: {'success' if success else 'failure'} in {steps} steps: {sequence}")
        if frames:
            path = out_dir / f"{cfg.task.name}_episode0.mp4"
            imageio.mimsave(path, frames, fps=cfg.video_fps)
            tqdm.write(f"video={path}")
    env.close()
    for name, row in stats.summary().items():
        if row["runs"]:
            rate = "superseded" if row["superseded"] == row["runs"] else f"{row['success_rate']:.3f}"
            print(f"operator {name}: runs={row['runs']:.0f} success_rate={rate} "
                  f"superseded={row['superseded']:.0f} mean_steps={row['mean_steps']:.1f}")
    rate = wins / cfg.episodes
    print(f"success_rate={rate:.3f} episodes={cfg.episodes}")
    return rate


if __name__ == "__main__":
    main()
