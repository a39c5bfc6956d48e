"""Why a chain fails: chained episodes of a learned policy on a task, logged operator by operator
(each run's binding, steps and whether its success test held) with every goal atom it undid, then
the same starts again with one operator at a time given to the scripted operator: the swap that
mends the chain names the operator that breaks it.

    python bench/diagnostics/chain_failures.py checkpoint=bench/policies/stack_rl.pt task=tower3 episodes=10 seed=6000
    python bench/diagnostics/chain_failures.py ... "swaps=[stack,reach]" log=false   # chosen swaps, summary only

``swaps`` (default: every operator the learned chain ran) lists the operators tried scripted one at a
time; ``scripted`` and ``learned`` (every operator) are always run. Last line per variant:
``<variant> chained_success=<x> undone=<goal atoms undone, by the operator running> ended_in=<...>``.
"""
from __future__ import annotations

from collections import Counter

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from bench.common import options
from envs.grounding import CubeBinding
from envs.scripted import ScriptedOperators
from trainers.trained import Trained


class Swapped:
    """The scripted operator for the operators in ``scripted_ops``, the learned heads for the rest."""

    def __init__(self, scripted_ops: set[int], learned, scripted):
        self.ops, self.learned, self.scripted = torch.tensor(sorted(scripted_ops), dtype=torch.long), learned, scripted

    def __call__(self, td):
        theirs = torch.isin(td["operator"].reshape(-1), self.ops)
        if theirs.all():
            return self.scripted(td)
        action = self.scripted(td.clone())["action"]
        td = self.learned(td)
        td["action"] = torch.where(theirs.unsqueeze(-1), action, td["action"])
        return td


def episode(env, task, policy, binding: CubeBinding, names: list[str]):
    """One chained episode: (success, [(operator, block, target, steps, success held)], undone, ended)."""
    goal_atoms = task.mask(task.goal[0][0])            # the goal's first conjunction, its positive atoms
    runs, undone, last = [], [], None
    td = env.reset()
    for t in range(env.base_env.episode_steps):
        td = env.step(policy(td))
        op = int(td["operator"][0])
        blk, tgt = (int(x[0]) for x in binding(td["binding"][:1]))
        if td["sched_steps"][0] == 0 or not runs:
            runs.append([task.operators[op], blk, tgt, 0, False])
        runs[-1][3] += 1
        runs[-1][4] |= bool(td["next", "operator_success"][0, op])
        now = td["next", "predicates"][0] & goal_atoms
        if last is not None:
            undone += [(t, names[i], runs[-1][0]) for i in (last & ~now).nonzero().flatten().tolist()]
        last = now
        if td["next", "done"][0]:
            break
        td = env.step_mdp(td)
    return bool(td["next", "terminated"][0]), runs, undone, runs[-1][0] if runs else ""


def describe(runs, num_cubes: int) -> str:
    def thing(i):
        return "" if i < 0 else f"cube{i}" if i < num_cubes else f"slot{i - num_cubes}"
    return " ".join(f"{op}[{thing(b)}{'>' + thing(g) if g >= 0 and op in ('stack', 'insert', 'open') else ''}]"
                    f"{n}{'+' if ok else '-'}" for op, b, g, n, ok in runs)


def main():
    args = options(__doc__, {"checkpoint": "???", "task": None, "episodes": 10, "seed": 6000, "swaps": None,
                             "log": True})
    trained = Trained.open(args.checkpoint)
    env, task = trained.env(args.task, seed=args.seed)
    unknown = set(args.swaps or []) - set(task.operators)
    if unknown:
        raise SystemExit(f"swaps: unknown operator(s) {sorted(unknown)}; the task has {', '.join(task.operators)}")
    N = env.base_env.num_cubes
    binding, names = CubeBinding(task, N), task.atom_names()
    learned, scripted = trained.policy(), ScriptedOperators(task, N)

    def variant(label: str, scripted_ops: set[int]) -> dict:
        return run_variant(env, task, Swapped(scripted_ops, learned, scripted), binding, names, args, label, N)

    with set_exploration_type(ExplorationType.DETERMINISTIC):
        summaries = {"learned": variant("learned", set()),
                     "scripted": variant("scripted", set(range(len(task.operators))))}
        for op in args.swaps or summaries["learned"]["ran"]:
            summaries[f"scripted_{op}"] = variant(f"scripted_{op}", {task.operators.index(op)})
    env.close()
    for name, s in summaries.items():
        print(f"{name} chained_success={s['success']:.3f} undone={dict(s['undone'])} ended_in={dict(s['ended'])}")


def run_variant(env, task, policy, binding, names, args, label: str, num_cubes: int) -> dict:
    """``args.episodes`` chained episodes from the same starts; prints each where ``args.log``."""
    env.set_seed(args.seed)
    wins, undone, ended, ran = 0, Counter(), Counter(), []
    for ep in range(args.episodes):
        ok, runs, lost, last = episode(env, task, policy, binding, names)
        wins += ok
        undone.update(f"{atom} in {op}" for _, atom, op in lost)
        if not ok:
            ended[last] += 1
        ran += [r[0] for r in runs if r[0] not in ran]
        if args.log:
            events = "; ".join(f"t={t} lost {atom} during {op}" for t, atom, op in lost)
            print(f"[{label}] ep {ep} {'OK  ' if ok else 'FAIL'} {describe(runs, num_cubes)}"
                  + (f" | {events}" if events else ""))
    return {"success": wins / max(args.episodes, 1), "undone": undone, "ended": ended, "ran": ran}


if __name__ == "__main__":
    main()
