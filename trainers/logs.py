"""A run's metrics: wandb (offline unless asked) and ``metrics.csv`` in long form
(frames, metric, value), whose columns stay fixed however many metrics a row has.

A resumed run first drops the CSV rows logged after its checkpoint (the killed process logged
them for frames the resumed run collects again), and sends wandb only frames beyond the last one
the killed process logged, since a wandb run's steps only go forward: neither sink gets a
frame twice. wandb names the run by its directory and groups it by its recipe, the directory's
name without the seed (``stack_rl-planner-sacx``, ``stack_rl-planner-sacx_learner.utd=0.5``), so a
group's runs differ only by seed and the grouping shows their mean and spread; tags carry the
experiment, task, scheduler and algorithm, and the command's other overrides.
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


def wandb_group(cfg, run_dir: Path) -> str:
    """The run's recipe: its directory's name without ``-s<seed>``."""
    return Path(run_dir).name.replace(f"-s{cfg.seed}", "", 1)


def wandb_tags(cfg, overrides: list[str] = ()) -> list[str]:
    """``experiment=<name>`` (an experiment names its runs ``<experiment>-...``), the task, scheduler and
    algorithm, then the command's other overrides; each cut to wandb's 64 characters."""
    first = cfg.run_name.split("-", 1)[0]
    named = [f"experiment={first}"] if first != cfg.task.name else []
    named += [f"task={cfg.task.name}", f"scheduler={cfg.scheduler.name}", f"algo={cfg.algo}"]
    return [t[:64] for t in (*named, *overrides)]


class RunLogger:
    def __init__(self, run_dir: Path, cfg, resumed: dict | None, tags: list[str] = ()):
        import wandb
        self.path = run_dir / "metrics.csv"
        if resumed is None:
            self.path.unlink(missing_ok=True)        # left by a run killed before its first checkpoint
        self.wandb_after = truncate_metrics(self.path, resumed["frames"]) if resumed else -1
        self.run = wandb.init(project=cfg.logging.project, dir=str(run_dir), mode=cfg.logging.wandb_mode,
                              config=ckpt.comparable(cfg), id=resumed["wandb_id"] if resumed else None,
                              resume="allow", name=run_dir.name, group=wandb_group(cfg, run_dir),
                              tags=wandb_tags(cfg, tags))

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
