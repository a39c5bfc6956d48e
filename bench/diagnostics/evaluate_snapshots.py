"""Evaluate saved checkpoints of one run again (chained with the planner and per operator,
deterministic, the run's evaluation settings) and write them as a run's ``metrics.csv`` into
``out``, so ``trainers.curves`` / ``bench/learning/plot_curves.py`` plot the curve.

    python bench/diagnostics/evaluate_snapshots.py snapshots=runs/<run>/snapshots out=runs/<run>_reeval
    python bench/diagnostics/evaluate_snapshots.py ... episodes=20 trials=20    # more than the run's own

Every ``*.pt`` in ``snapshots`` is one checkpoint of the run. ``episodes`` and ``trials`` default to
the run's ``eval.episodes`` and ``eval.operator_trials``.
"""
from __future__ import annotations

import csv
from pathlib import Path

from bench.common import options
from trainers.evaluate import evaluate_policy
from trainers.trained import Trained


def main():
    args = options(__doc__, {"snapshots": None, "out": None, "episodes": None, "trials": None})
    paths = sorted(Path(args.snapshots).glob("*.pt")) if args.snapshots else []
    if not paths or args.out is None:
        raise SystemExit(f"snapshots=<a directory of checkpoints> (found none in {args.snapshots}) and out=<dir> "
                         "are required")
    snapshots = sorted((Trained.open(p) for p in paths), key=lambda t: t.frames)
    cfg = snapshots[0].config
    env, task = snapshots[0].env(cfg.task, seed=cfg.eval.seed)      # the run's in-training evaluation
    episodes = cfg.eval.episodes if args.episodes is None else args.episodes
    trials = cfg.eval.operator_trials if args.trials is None else args.trials
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "metrics.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frames", "metric", "value"])
        for snapshot in snapshots:
            result = evaluate_policy(env, task, snapshot.policy(), episodes, trials, cfg.eval.seed,
                                     operators=snapshot.trained_heads)
            w.writerows([snapshot.frames, f"eval/{k}", v] for k, v in result.items())
            f.flush()
            print(f"frames={snapshot.frames} " + " ".join(f"{k}={v:.2f}" for k, v in result.items()))
    env.close()


if __name__ == "__main__":
    main()
