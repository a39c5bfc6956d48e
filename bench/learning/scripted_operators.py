"""Scripted operators as the oracle of world, grounding, success tests and scheduler.

    python bench/learning/scripted_operators.py [episodes=100] [tasks=[stack,insert,tower3,insert2]] [skip_chained=true]
    python bench/learning/scripted_operators.py episodes=50 tasks=[insert_stack,stack_on_seated] skip_alone=true

(1) Chained: the planner scheduler chains the scripted operators; task success over
``episodes`` seeded episodes per task. (2) Alone (the paper's Algorithm 2): for each operator,
episodes run chained until that operator's preconditions hold, then the scheduler is frozen to it; a trial succeeds when its success test holds for its hold time
within the operator's time-out (45 steps; insert 90). Prints a table; the last line is the worst ratio to its target.
"""
from __future__ import annotations

from omegaconf import OmegaConf
from tqdm import tqdm

from bench.common import Stopwatch, options
from envs.demo import run_episode
from envs.factory import CONF_DIR, make_env
from envs.scripted import ScriptedOperators
from rlops.evaluation import single_operator_trial

TARGETS = {"stack": 0.95, "insert": 0.90, "tower3": 0.80, "insert2": 0.80,
           "insert_stack": 0.80, "stack_on_seated": 0.80}    # the last two: goals no training task contains
ALONE_TARGET = 0.95


def build(task_name: str, seed: int):
    cfg = lambda p: OmegaConf.load(CONF_DIR / p)
    env, task = make_env(cfg(f"task/{task_name}.yaml"), cfg("env/tray.yaml"), cfg("scheduler/planner.yaml"),
                         cfg("operators/paper.yaml"), seed=seed)
    return env, task, ScriptedOperators(task, env.base_env.num_cubes)


def main():
    args = options(__doc__, {"episodes": 100, "tasks": ["stack", "insert", "tower3", "insert2"], "seed": 0,
                             "skip_chained": False, "skip_alone": False})
    rows, worst = [], float("inf")
    wall = Stopwatch()
    for name in [] if args.skip_chained else args.tasks:
        env, task, policy = build(name, args.seed)
        wins = sum(run_episode(env, policy, task)[0]
                   for _ in tqdm(range(args.episodes), desc=f"{name} chained", leave=False))
        rate = wins / args.episodes
        rows.append((f"{name.upper()} chained", rate, TARGETS[name]))
        worst = min(worst, rate / TARGETS[name])
        env.close()
    for op_task in () if args.skip_alone else ("stack", "insert"):   # each operator in the simplest task that has it
        env, task, policy = build(op_task, args.seed + 1)
        ops = [op for op in task.operators if (op == "insert") == (op_task == "insert")]
        for op in ops:
            k = task.operators.index(op)
            results = [single_operator_trial(env, policy, k)
                       for _ in tqdm(range(args.episodes), desc=f"{op} alone ({op_task})", leave=False)]
            results = [r for r in results if r is not None]
            rate = sum(results) / len(results) if results else float("nan")
            rows.append((f"{op} alone ({op_task}, {len(results)} trials)", rate, ALONE_TARGET))
            worst = min(worst, rate / ALONE_TARGET) if results else worst
        env.close()
    print(f"{'what':<40} {'success':>8} {'target':>7}")
    for what, rate, target in rows:
        print(f"{what:<40} {rate:>8.3f} {target:>7.2f}")
    print(f"wall_s={wall.s:.0f}")
    print(f"worst_ratio_to_target={worst:.3f}")


if __name__ == "__main__":
    main()
