"""Learning from scratch, then reach alone (Algorithm 2): the STACK-from-rewards recipe
(``experiment=stack_rl``, no teacher) trained for ``frames`` (50 k), then the reach operator alone
with deterministic actions over ``trials`` (50) trials from an evaluation seed no training env and
no in-training evaluation used (``eval_seed``, 5000, as ``trainers.evaluate``'s).

    python bench/learning/reach_from_scratch.py [frames=50000] [trials=50] [eval_seed=5000] [<training overrides> ...]

The recipe trains 180-step episodes instead of the task's 360, so twice the episode starts, where
reach has its farthest way to go. Prints the training loop's frames/s against the env's alone and,
last line, ``reach_success=<x>``.
"""
from __future__ import annotations

from pathlib import Path

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from bench.common import Stopwatch, options, train_or_reuse
from rlops.evaluation import single_operator_trial
from trainers.runs import compose_run
from trainers.trained import Trained

RECIPE = ["experiment=stack_rl", "eval.every_frames=1000000", "logging.wandb_mode=offline"]


def main():
    args, overrides = options(__doc__, {"frames": 50000, "trials": 50, "eval_seed": 5000, "run_dir": None,
                                        "skip_train": False},
                              passthrough=True)
    cfg, name = compose_run([*RECIPE, f"collector.frames={args.frames}", *overrides])
    run_dir = Path(args.run_dir or f"runs/{name}")           # where trainers.train puts the same run
    train_s = train_or_reuse(cfg, run_dir, args.skip_train)
    trained = Trained.open(run_dir)
    env, task = trained.env(cfg.task, cfg.scheduler, seed=args.eval_seed)
    td = env.reset()
    with Stopwatch() as alone:
        for _ in range(1000):                                     # the env alone, random actions
            td["action"] = torch.rand(1, 4) * 2 - 1
            td = env.step_mdp(env.step(td))
            if td["done"].any():
                td = env.reset()
    env_fps = 1000 / alone.s
    reach = task.operators.index("reach")
    env.set_seed(args.eval_seed)
    policy = trained.policy()
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        trials = [single_operator_trial(env, policy, reach) for _ in range(args.trials)]
    trials = [t for t in trials if t is not None]
    print(f"run_dir={run_dir} frames={args.frames} train_s={train_s:.0f} "
          f"loop_fps={args.frames / train_s:.0f} env_fps={env_fps:.0f} ratio={args.frames / train_s / env_fps:.2f}")
    print(f"config: learner={dict(cfg.learner)} collector={dict(cfg.collector)}")
    print(f"reach_success={sum(trials) / max(len(trials), 1):.3f}")


if __name__ == "__main__":
    main()
