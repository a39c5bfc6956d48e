"""Evaluate one policy on every task of its world: chained success with the planner, deterministic
actions, each task's own episode length, one line per task, then a summary.

    python -m trainers.evaluate_tasks checkpoint=bench/policies/stack.pt episodes=20 seed=5000
    python -m trainers.evaluate_tasks checkpoint=<run_dir> tasks=[tower3,insert2]

The world's tasks are the ``conf/task/*.yaml`` whose PDDL domain is the one the policy trained on
(``tasks=[...]`` picks some). Lines: ``task=<name> chained_success=<x> episodes=<n> trained=<yes|no>``
(whether the task was in the policy's training); last line ``mean_chained_success=<x> tasks=<n>
unseen_mean=<x>`` (the mean over the tasks it never trained on; nan when there are none).
"""
from __future__ import annotations

import math
import sys

import hydra
from omegaconf import DictConfig

from envs.factory import CONF_DIR, task_config
from trainers.evaluate import evaluate_policy
from trainers.runs import quote_paths
from trainers.trained import Trained


def world_tasks(trained: Trained) -> list[str]:
    """The tasks of ``conf/task`` over the domain the policy trained on."""
    domain = trained.config.task.domain
    return sorted(p.stem for p in (CONF_DIR / "task").glob("*.yaml") if task_config(p.stem).domain == domain)


def evaluate_tasks(trained: Trained, tasks: list[str], episodes: int, seed: int) -> list[tuple[str, float, bool]]:
    rows = []
    for name in tasks:
        env, task = trained.env(name, seed=seed)
        result = evaluate_policy(env, task, trained.policy(), episodes, 0, seed)
        env.close()
        rows.append((name, result["chained_success"], name in trained.tasks))
    return rows


@hydra.main(config_path=str(CONF_DIR), config_name="evaluate_tasks", version_base="1.3")
def main(cfg: DictConfig) -> None:
    if cfg.checkpoint is None:
        raise ValueError("checkpoint=<run_dir or exported policy .pt> is required")
    trained = Trained.open(cfg.checkpoint)
    known = world_tasks(trained)
    tasks = list(cfg.tasks) if cfg.tasks else known
    if unknown := sorted(set(tasks) - set(known)):
        raise ValueError(f"task(s) {', '.join(unknown)} are not of this policy's world; choose from {', '.join(known)}")
    rows = evaluate_tasks(trained, tasks, cfg.episodes, cfg.seed)
    for name, success, trained_on in rows:
        print(f"task={name} chained_success={success:.3f} episodes={cfg.episodes} trained={'yes' if trained_on else 'no'}")
    unseen = [s for _, s, t in rows if not t]
    print(f"mean_chained_success={sum(s for _, s, _ in rows) / len(rows):.3f} tasks={len(rows)} "
          f"unseen_mean={sum(unseen) / len(unseen) if unseen else math.nan:.3f}")


if __name__ == "__main__":
    sys.argv = quote_paths(sys.argv)
    main()
