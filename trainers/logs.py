"""A run's metrics: wandb (offline unless asked) and ``metrics.csv`` in long form
(frames, metric, value), whose columns stay fixed however many metrics a row has.

A resumed run first drops the CSV rows logged after its checkpoint (the killed process logged
them for frames the resumed run collects again), and sends wandb only frames beyond the last one
the killed process logged, since a wandb run's steps only go forward: neither sink gets a
frame twice. wandb names the run by its directory and groups it by task/scheduler/algo, with
the command's overrides as tags, so the grouping shows mean and spread over seeds.
"""
from __future__ import annotations

import csv
from pathlib import Path

from trainers import checkpoint as ckpt

FIELDS = ["frames", "metric", "value"]


def _rows(path: Path) -> list[list[str]]:
    with path.open(newline="") as f:
        return [r for r in csv.reader(f) if len(r) == 3][1:]


def truncate_metrics(path: Path, frames: int) -> int:
    """Keep the rows up to ``frames`` (atomically); the last frame count the file held before."""
    if not path.exists():
        return -1
    rows = _rows(path)
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as f:
        csv.writer(f).writerows([FIELDS, *(r for r in rows if int(r[0]) <= frames)])
    tmp.replace(path)
    return max((int(r[0]) for r in rows), default=-1)


class RunLogger:
    def __init__(self, run_dir: Path, cfg, resumed: dict | None, tags: list[str] = ()):
        import wandb
        self.path = run_dir / "metrics.csv"
        if resumed is None:
            self.path.unlink(missing_ok=True)        # left by a run killed before its first checkpoint
        self.wandb_after = truncate_metrics(self.path, resumed["frames"]) if resumed else -1
        self.run = wandb.init(project=cfg.logging.project, dir=str(run_dir), mode=cfg.logging.wandb_mode,
                              config=ckpt.comparable(cfg), id=resumed["wandb_id"] if resumed else None,
                              resume="allow", name=run_dir.name,
                              group=f"{cfg.task.name}/{cfg.scheduler.name}/{cfg.algo}",
                              tags=[t[:64] for t in tags])      # wandb's limit on a tag

    @property
    def id(self) -> str:
        return self.run.id

    def log(self, frames: int, row: dict):
        row = {k: float(v) for k, v in row.items()}
        if frames > self.wandb_after:
            self.run.log(row, step=frames)
        new = not self.path.exists()
        with self.path.open("a", newline="") as f:
            w = csv.writer(f)
            if new:
                w.writerow(FIELDS)
            w.writerows([frames, k, v] for k, v in row.items())

    def close(self):
        self.run.finish()
