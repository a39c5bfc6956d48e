"""Record finished training runs in ``bench/runs/`` with their last in-training evaluation, for runs
whose own evaluation is the result (a sweep's jobs: ``python -m trainers.train -m ...``), where
``learning_chained.py``'s longer final evaluation is not needed.

    python bench/learning/record_runs.py "runs=runs/scheduler_easy-*"

``runs`` is a glob of run directories; a run short of its ``collector.frames`` is named and skipped.
Each record's ``evaluation.txt`` holds the last ``eval/...`` row of its ``metrics.csv`` (what the run
evaluated, how: ``eval.episodes``, ``eval.operator_trials``, ``eval.seed``) and its training seconds,
summed from each batch's frames/s.
"""
from __future__ import annotations

import glob
from pathlib import Path

from omegaconf import OmegaConf

from bench.common import options, record
from trainers.curves import load_run, wall_seconds


def evaluation_lines(run_dir: Path, cfg) -> list[str] | None:
    """The record's evaluation lines, or None for a run short of its frames."""
    df = load_run(run_dir)
    if df.index.max() < cfg.collector.frames:
        return None
    evals = df[[c for c in df.columns if c.startswith("eval/")]].dropna(how="all")
    frames, last = evals.index[-1], evals.iloc[-1].dropna()
    E = cfg.eval
    return [f"run_dir={run_dir} source=in-training evaluation at frames={frames} eval_seed={E.seed} "
            f"episodes={E.episodes} trials={E.operator_trials}",
            *(f"{k.removeprefix('eval/')}={v:.3f}" for k, v in last.items() if k != "eval/chained_success"),
            f"chained_success={last.get('eval/chained_success', float('nan')):.3f} frames={df.index.max()} "
            f"train_s={wall_seconds(df).iloc[-1]:.0f}"]


def main():
    args = options(__doc__, {"runs": "???"})
    found = sorted(Path(p) for p in glob.glob(args.runs) if (Path(p) / "metrics.csv").exists())
    if not found:
        raise SystemExit(f"no run directory (with a metrics.csv) matches runs={args.runs!r}")
    for run_dir in found:
        lines = evaluation_lines(run_dir, OmegaConf.load(run_dir / "config.yaml"))
        print(f"{run_dir}: not finished, skipped" if lines is None else f"recorded={record(run_dir, lines)}")


if __name__ == "__main__":
    main()
