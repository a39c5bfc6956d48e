"""Learned operators chained into the task: train a recipe, then evaluate it with the planner.

    python bench/learning_chained.py task=stack [overrides ...]
    python bench/learning_chained.py task=insert
    python bench/learning_chained.py task=stack demos=none          # plain SAC-X, same budget
    python bench/learning_chained.py task=stack algo=dagger         # DAgger, same budget
    python bench/learning_chained.py --skip-train --run-dir <run>   # evaluate a finished run again

Trains through ``trainers.train`` with the recipe below (demonstration-guided SAC-X, sized for a
2-core CPU: 150 k env frames, demonstrations included; see bench/RESULTS.md), then evaluates the
final policy with deterministic actions on evaluation seeds no training env used: chained with
the planner over ``--episodes`` episodes of the task's own length (``conf/task/<task>.yaml``),
and each operator alone (Algorithm 2) over ``--trials`` trials. Last line:
``chained_success=<x> frames=<n> train_s=<s>``.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from envs.factory import CONF_DIR, make_env, planner_config
from trainers import checkpoint as ckpt
from trainers.evaluate import evaluate_policy, load_actor, task_config
from rlops.modules import operator_policy
from trainers.train import train

RECIPE = ["scheduler=planner", "demos=scripted", "learner.hidden=128", "learner.batch_size=256",
          "learner.lr=1e-3", "learner.utd=1.0", "collector.frames=150000", "collector.warmup_frames=5000",
          "collector.frames_per_batch=500", "eval.every_frames=25000", "eval.episodes=10",
          "eval.operator_trials=5", "checkpoint.every_frames=10000", "logging.wandb_mode=offline"]
EPISODE_STEPS = {"stack": 180, "insert": 270}     # training episodes; evaluation uses the task's own


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--eval-seed", type=int, default=5000, help="first evaluation seed (training uses others)")
    ap.add_argument("--run-dir", default=None)
    ap.add_argument("--skip-train", action="store_true", help="evaluate the run already in --run-dir")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    task = next((o.split("=", 1)[1] for o in args.overrides if o.startswith("task=")), "stack")
    recipe = [*RECIPE, f"task.episode_steps={EPISODE_STEPS.get(task, 360)}"]
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=[*recipe, *args.overrides])
    run_dir = Path(args.run_dir or f"runs/bench_chained/{task}_{cfg.algo}_{time.strftime('%Y-%m-%d_%H-%M-%S')}")
    if args.skip_train:
        cfg = OmegaConf.create(ckpt.load(run_dir)["config"])
        train_s = (run_dir / ckpt.CHECKPOINT).stat().st_mtime - (run_dir / "run.txt").stat().st_mtime
    else:
        t0 = time.time()
        train(cfg, run_dir)
        train_s = time.time() - t0
    state = ckpt.load(run_dir)
    task_cfg = task_config(cfg.task.name)
    env, task_model = make_env(task_cfg, cfg.env, planner_config(), cfg.operators, seed=args.eval_seed)
    t0 = time.time()
    result = evaluate_policy(env, task_model, operator_policy(load_actor(state, cfg)), args.episodes,
                             args.trials, args.eval_seed)
    env.close()
    print(f"run_dir={run_dir} eval_s={time.time() - t0:.0f} eval_seed={args.eval_seed} "
          f"episodes={args.episodes} trials={args.trials}")
    print(f"config: algo={cfg.algo} demos={dict(cfg.demos)} learner={dict(cfg.learner)} collector={dict(cfg.collector)}")
    for k, v in result.items():
        if k != "chained_success":
            print(f"{k}={v:.3f}")
    print(f"chained_success={result['chained_success']:.3f} frames={state['frames']} train_s={train_s:.0f}")


if __name__ == "__main__":
    main()
