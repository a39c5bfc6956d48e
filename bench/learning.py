"""Learning from scratch on STACK with the planner scheduler, then reach alone (Algorithm 2).

    python bench/learning.py [--frames 50000] [overrides ...]

Trains through ``trainers.train`` with the overrides below (sized for a 2-core CPU; see
bench/RESULTS.md), with 180-step episodes instead of the task's 360: stack is not learned within
50 k frames, so the second half of a 360-step episode is mostly failed stack attempts, while
shorter episodes give twice the episode starts, where reach has its farthest way to go. It then
evaluates the reach operator alone with deterministic actions over 50 trials. Prints the
training loop's frames/s against the env's alone and, last line, ``reach_success=<x>``.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

from envs.factory import CONF_DIR, make_env
from rlops.evaluation import single_operator_trial
from torchrl.envs.utils import ExplorationType, set_exploration_type
from trainers import checkpoint as ckpt
from trainers.train import train
from trainers.trained import Trained

DEFAULTS = ["task=stack", "task.episode_steps=180", "scheduler=planner",
            "learner.hidden=128", "learner.batch_size=256", "learner.lr=1e-3", "learner.utd=1.5",
            "collector.warmup_frames=5000", "collector.frames_per_batch=500",
            "eval.every_frames=1000000", "checkpoint.every_frames=10000", "logging.wandb_mode=offline"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=50000)
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--run-dir", default=f"runs/bench_learning/{time.strftime('%Y-%m-%d_%H-%M-%S')}")
    ap.add_argument("--skip-train", action="store_true", help="evaluate the run already in --run-dir")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=[*DEFAULTS, f"collector.frames={args.frames}", *args.overrides])
    run_dir = Path(args.run_dir)
    if args.skip_train:   # wall time of the earlier training: its first file to its last checkpoint
        train_s = (run_dir / ckpt.CHECKPOINT).stat().st_mtime - (run_dir / "run.txt").stat().st_mtime
    else:
        t0 = time.time()
        train(cfg, run_dir)
        train_s = time.time() - t0
    env, task = make_env(cfg.task, cfg.env, cfg.scheduler, cfg.operators, seed=cfg.eval.seed)
    t0 = time.time()
    td = env.reset()
    for _ in range(1000):                                     # the env alone, random actions
        td["action"] = torch.rand(1, 4) * 2 - 1
        td = env.step_mdp(env.step(td))
        if td["done"].any():
            td = env.reset()
    env_fps = 1000 / (time.time() - t0)
    policy = Trained.open(run_dir).policy()
    reach = task.operators.index("reach")
    env.set_seed(cfg.eval.seed)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        trials = [single_operator_trial(env, policy, reach) for _ in range(args.trials)]
    trials = [t for t in trials if t is not None]
    print(f"run_dir={run_dir} frames={args.frames} train_s={train_s:.0f} "
          f"loop_fps={args.frames / train_s:.0f} env_fps={env_fps:.0f} ratio={args.frames / train_s / env_fps:.2f}")
    print(f"config: learner={dict(cfg.learner)} collector={dict(cfg.collector)}")
    print(f"reach_success={sum(trials) / max(len(trials), 1):.3f}")


if __name__ == "__main__":
    main()
