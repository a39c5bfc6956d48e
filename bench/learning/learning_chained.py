"""Learned operators chained into the task: train a recipe (``conf/experiment/<name>.yaml``), then
evaluate it with the planner on evaluation seeds no training env used, and record it.

    python bench/learning/learning_chained.py experiment=stack_rl seed=1      # STACK from operator rewards alone
    python bench/learning/learning_chained.py experiment=stack_demos          # demonstration-guided STACK
    python bench/learning/learning_chained.py experiment=insert_demos
    python bench/learning/learning_chained.py experiment=stack_demos algo=dagger demos=none   # any override on top
    python bench/learning/learning_chained.py skip_train=true run_dir=<run>   # evaluate a finished run again

Its own keys: ``episodes`` (50), ``trials`` (20), ``eval_seed`` (5000), ``run_dir``, ``skip_train``,
``record`` (true); every other ``key=value`` overrides the training config.

Without ``experiment=`` it runs ``<task>_demos`` (``task=stack`` by default). The run lives where
``python -m trainers.train`` with the same overrides puts it, ``runs/<name>``, so either command continues
the other's run with ``resume=auto`` (``run_dir=`` to choose; an existing run is refused unless
``resume=auto``, which continues it, also to more ``collector.frames``). The final policy is evaluated with deterministic actions: chained with the
planner over ``episodes`` episodes of the task's own length (``conf/task/<task>.yaml``), and
each operator alone (Algorithm 2) over ``trials`` trials. A finished run's small files
(``config.yaml``, ``run.txt``, ``metrics.csv``) and its final evaluation (``evaluation.txt``) are
copied to ``bench/runs/<run dir name>/`` (``record=false`` to skip), so curves and tables redraw
after ``runs/`` is gone; so is a run stopped early and evaluated with ``skip_train=true``, its
evaluation saying where it stopped. Last line: ``chained_success=<x> frames=<n> train_s=<s>``.
"""
from __future__ import annotations

from pathlib import Path

from bench.common import Stopwatch, options, record, train_or_reuse
from trainers.evaluate import evaluate_policy
from trainers.runs import compose_run
from trainers.trained import Trained

def experiment_overrides(overrides: list[str]) -> list[str]:
    """The overrides with an ``experiment=`` first: the one given, else ``<task>_demos``."""
    if any(o.startswith("experiment=") for o in overrides):
        return overrides
    task = next((o.split("=", 1)[1] for o in overrides if o.startswith("task=")), "stack")
    return [f"experiment={task}_demos", *overrides]


def main():
    # eval_seed: the first evaluation seed (training uses others)
    args, overrides = options(__doc__, {"episodes": 50, "trials": 20, "eval_seed": 5000, "run_dir": None,
                                        "skip_train": False, "record": True}, passthrough=True)
    cfg, name = compose_run(experiment_overrides(overrides))
    run_dir = Path(args.run_dir or f"runs/{name}")
    train_s = train_or_reuse(cfg, run_dir, args.skip_train)
    trained = Trained.open(run_dir)
    cfg, state = trained.config, trained.state
    env, task_model = trained.env(seed=args.eval_seed)
    with Stopwatch() as evaluation:
        result = evaluate_policy(env, task_model, trained.policy(), args.episodes, args.trials, args.eval_seed,
                                 operators=trained.trained_heads)
    env.close()
    lines = [f"run_dir={run_dir} eval_s={evaluation.s:.0f} eval_seed={args.eval_seed} "
             f"episodes={args.episodes} trials={args.trials}",
             f"config: algo={cfg.algo} demos={dict(cfg.demos)} learner={dict(cfg.learner)} collector={dict(cfg.collector)}",
             *(f"{k}={v:.3f}" for k, v in result.items() if k != "chained_success"),
             f"chained_success={result['chained_success']:.3f} frames={state['frames']} train_s={train_s:.0f}"]
    if state["frames"] < cfg.collector.frames:
        lines.insert(-1, f"stopped at frames={state['frames']} of collector.frames={cfg.collector.frames}")
    if args.record and (state["frames"] >= cfg.collector.frames or args.skip_train):
        lines.insert(-1, f"recorded={record(run_dir, lines)}")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
