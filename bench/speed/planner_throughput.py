"""Planner cost per env when a batch of 256 envs replans, after warm-up (memo filled) and cold.

    python bench/speed/planner_throughput.py [envs=256] [problem=tower3] [repeats=50]

States are reachable ones: random walks over the ground operators from the problem's :init, plus
random noise on the "physical" atoms (moving, above) that operators do not set. Last line:
us_per_env_replan=<x> (warm), the figure the design asks to keep well under 1000.
"""
from __future__ import annotations

import torch

from bench.common import Stopwatch, options
from envs.factory import CONF_DIR
from rlops.planner import Planner
from rlops.symbolic import SymbolicTask


def reachable_states(task: SymbolicTask, n: int, gen: torch.Generator) -> torch.Tensor:
    states = task.init.expand(n, -1).clone()
    for _ in range(int(torch.randint(3, 12, (1,), generator=gen))):
        app = task.applicable(states)
        pick = torch.multinomial(app.float() + 1e-9, 1, generator=gen).squeeze(-1)
        ok = app[torch.arange(n), pick]
        nxt = (states & ~task.delete[pick]) | task.add[pick]
        states = torch.where(ok.unsqueeze(-1), nxt, states)
    noisy = torch.tensor([p in ("moving", "above") for p, _ in task.atoms])
    flips = (torch.rand(states.shape, generator=gen) < 0.1) & noisy
    return states ^ flips


def main():
    args = options(__doc__, {"envs": 256, "problem": "tower3", "repeats": 50})
    task = SymbolicTask.load(CONF_DIR / "pddl/cubes_domain.pddl", CONF_DIR / f"pddl/{args.problem}.pddl")
    planner = Planner(task)
    gen = torch.Generator().manual_seed(0)
    states = reachable_states(task, args.envs, gen)
    with Stopwatch() as t:
        planner.first_steps(states)
    cold = t.s / args.envs * 1e6
    with Stopwatch() as t:
        for _ in range(args.repeats):
            planner.first_steps(states)
    warm = t.s / (args.repeats * args.envs) * 1e6
    print(f"problem={args.problem} atoms={len(task.atoms)} ground_variants={len(task.ground)} "
          f"envs={args.envs} distinct_states={len(set(planner.keys(states)))} memo={planner.memo_size}")
    print(f"cold_us_per_env={cold:.1f}")
    print(f"us_per_env_replan={warm:.2f}")


if __name__ == "__main__":
    main()
