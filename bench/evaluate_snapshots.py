"""Evaluate saved checkpoints of one run again (chained with the planner and per operator,
deterministic, the run's evaluation settings) and write them as a run's ``metrics.csv`` into
``--out``, so ``trainers.curves`` / ``bench/plot_curves.py`` plot the curve.

    python bench/evaluate_snapshots.py --out runs/<run>_reeval runs/<run>/snapshots/*.pt
"""
from __future__ import annotations

import argparse
import csv
from pathlib import Path

from omegaconf import OmegaConf

from envs.factory import make_env, planner_config
from trainers import checkpoint as ckpt
from trainers.evaluate import evaluate_policy, load_actor
from rlops.modules import operator_policy


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("checkpoints", nargs="+")
    args = ap.parse_args()
    states = sorted((ckpt.load(p) for p in args.checkpoints), key=lambda s: s["frames"])
    cfg = OmegaConf.create(states[0]["config"])
    env, task = make_env(cfg.task, cfg.env, planner_config(), cfg.operators, seed=cfg.eval.seed)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "metrics.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frames", "metric", "value"])
        for state in states:
            result = evaluate_policy(env, task, operator_policy(load_actor(state, cfg)), cfg.eval.episodes,
                                     cfg.eval.operator_trials, cfg.eval.seed)
            w.writerows([state["frames"], f"eval/{k}", v] for k, v in result.items())
            f.flush()
            print(f"frames={state['frames']} " + " ".join(f"{k}={v:.2f}" for k, v in result.items()))
    env.close()


if __name__ == "__main__":
    main()
