"""Evaluate saved checkpoints of one run again (chained with the planner and per operator,
deterministic, the run's evaluation settings) and write them as a run's ``metrics.csv`` into
``--out``, so ``trainers.curves`` / ``bench/plot_curves.py`` plot the curve.

    python bench/evaluate_snapshots.py --out runs/<run>_reeval runs/<run>/snapshots/*.pt
"""
from __future__ import annotations

import argparse
import csv
from pathlib import Path

from trainers.evaluate import evaluate_policy
from trainers.trained import Trained


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("checkpoints", nargs="+")
    args = ap.parse_args()
    snapshots = sorted((Trained.open(p) for p in args.checkpoints), key=lambda t: t.frames)
    cfg = snapshots[0].config
    env, task = snapshots[0].env(cfg.task, seed=cfg.eval.seed)      # the run's in-training evaluation
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "metrics.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frames", "metric", "value"])
        for snapshot in snapshots:
            result = evaluate_policy(env, task, snapshot.policy(), cfg.eval.episodes, cfg.eval.operator_trials,
                                     cfg.eval.seed)
            w.writerows([snapshot.frames, f"eval/{k}", v] for k, v in result.items())
            f.flush()
            print(f"frames={snapshot.frames} " + " ".join(f"{k}={v:.2f}" for k, v in result.items()))
    env.close()


if __name__ == "__main__":
    main()
