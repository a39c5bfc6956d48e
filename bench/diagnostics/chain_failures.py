"""Why a chain fails: chained episodes of a learned policy on a task, logged operator by operator
(each run's binding, steps and whether its success test held) with every goal atom it undid, then
the same starts again with one operator at a time given to the scripted operator: the swap that
mends the chain names the operator that breaks it. Each variant also reports how far above its cube's
top the TCP was when a stack or insert handed over to the next operator (``clearance``, cm): fingers
left around a placed cube are what the next reach sweeps it away with; and how far the placed cube
sits off where it goes (``offset``, mm, from ``rest_point``): an off-centre tower is the easier knocked.

    python bench/diagnostics/chain_failures.py checkpoint=bench/policies/stack_rl.pt task=tower3 episodes=10 seed=6000
    python bench/diagnostics/chain_failures.py ... "swaps=[stack,reach]" log=false   # chosen swaps, summary only

``swaps`` (default: every operator the learned chain ran) lists the operators tried scripted one at a
time; ``scripted`` and ``learned`` (every operator) are always run. Last line per variant:
``<variant> chained_success=<x> undone=<goal atoms undone, by the operator running> ended_in=<...>
clearance_cm=<median>/<share with the TCP below the cube's top> offset_mm=<median>``.
"""
from __future__ import annotations

import math
from collections import Counter

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from bench.common import options
from bench.diagnostics.operator_failures import LearnedFor
from envs.grounding import CubeBinding, rest_point
from envs.scripted import ScriptedOperators
from envs.tray import CUBE_HALF
from trainers.trained import Trained


PLACING = ("stack", "insert")


def episode(env, task, policy):
    """One chained episode: (success, [[operator, its objects, steps, success held, where it ended: the
    TCP's distance to its cube in mm and the lesser finger opening], ...], undone
    goal atoms [(step, atom, operator running)], the operator running at the end, and at each handover
    after a stack or insert (the TCP's height over the placed cube's top in cm, the cube's horizontal
    offset from its rest point, on its base or in its slot, in mm)), and where each cube started (x, y in cm)."""
    goal_atoms = task.mask(task.goal[0][0])            # the goal's first conjunction, its positive atoms
    names, objects = task.atom_names(), [*task.objects, ""]      # a binding's last index: unbound
    cube_of = CubeBinding(task, env.base_env.num_cubes)
    runs, undone, last, handovers, placing, target = [], [], None, [], None, None
    td = env.reset()
    start = (100 * td["state", "cube_pos"][0, :, :2]).tolist()
    for t in range(env.base_env.episode_steps):
        td = env.step(policy(td))
        op = int(td["operator"][0])
        if td["sched_steps"][0] == 0 or not runs:
            if runs and runs[-1][0] in PLACING and runs[-1][3]:    # placed; td["state"]: where the next one starts
                s = td["state"]
                cube = s["cube_pos"][0, placing[0]]
                off = (cube - rest_point(s, target)[0])[:2].norm()
                handovers.append((100 * float(s["tcp_pos"][0, 2] - cube[2] - CUBE_HALF), 1000 * float(off)))
            placing, target = cube_of(td["binding"])
            bound = [objects[i] for i in td["binding"][0, 1:].tolist() if objects[i]]
            runs.append([task.operators[op], ">".join(bound), 0, False, None])
        runs[-1][2] += 1
        runs[-1][3] |= bool(td["next", "operator_success"][0, op])
        after = td["next", "state"]
        if placing[0] >= 0:
            to_cube_mm = 1000 * float((after["cube_pos"][0, placing[0]] - after["tcp_pos"][0]).norm())
            runs[-1][4] = (to_cube_mm, float(after["finger_open"][0].min()))
        now = td["next", "predicates"][0] & goal_atoms
        if last is not None:
            undone += [(t, names[i], runs[-1][0]) for i in (last & ~now).nonzero().flatten().tolist()]
        last = now
        if td["next", "done"][0]:
            break
        td = env.step_mdp(td)
    return bool(td["next", "terminated"][0]), runs, undone, runs[-1][0] if runs else "", handovers, start


def describe(runs) -> str:
    """``op[objects]<steps><+ if its success test held>``, and for reach where it ended: ``@<TCP to cube
    mm>/<lesser finger opening>`` (the planner's graspable, which ends a reach, asks 10 mm and 0.4)."""
    end = lambda op, e: f"@{e[0]:.0f}/{e[1]:.2f}" if op == "reach" and e else ""
    return " ".join(f"{op}[{objects}]{n}{'+' if ok else '-'}{end(op, e)}" for op, objects, n, ok, e in runs)


def main():
    args = options(__doc__, {"checkpoint": "???", "task": None, "episodes": 10, "seed": 6000, "swaps": None,
                             "log": True})
    trained = Trained.open(args.checkpoint)
    env, task = trained.env(args.task, seed=args.seed)
    unknown = set(args.swaps or []) - set(task.operators)
    if unknown:
        raise SystemExit(f"swaps: unknown operator(s) {sorted(unknown)}; the task has {', '.join(task.operators)}")
    learned, scripted = trained.policy(), ScriptedOperators(task, env.base_env.num_cubes)
    every = set(range(len(task.operators)))

    def variant(label: str, scripted_ops: set[int]) -> dict:
        return run_variant(env, task, LearnedFor(every - scripted_ops, learned, scripted), args, label)

    with set_exploration_type(ExplorationType.DETERMINISTIC):
        summaries = {"learned": variant("learned", set()),
                     "scripted": variant("scripted", every)}
        for op in args.swaps or summaries["learned"]["ran"]:
            summaries[f"scripted_{op}"] = variant(f"scripted_{op}", {task.operators.index(op)})
    env.close()
    for name, s in summaries.items():
        c, off = torch.tensor(s["handovers"] or [(math.nan, math.nan)]).T
        print(f"{name} chained_success={s['success']:.3f} undone={dict(s['undone'])} ended_in={dict(s['ended'])} "
              f"clearance_cm={c.median():.1f}/{(c < 0).float().mean():.2f} offset_mm={off.median():.1f} "
              f"(n={len(s['handovers'])})")


def run_variant(env, task, policy, args, label: str) -> dict:
    """``args.episodes`` chained episodes from the same starts; prints each where ``args.log``."""
    env.set_seed(args.seed)
    wins, undone, ended, ran, handovers = 0, Counter(), Counter(), [], []
    for ep in range(args.episodes):
        ok, runs, lost, last, handed, start = episode(env, task, policy)
        handovers += handed
        wins += ok
        undone.update(f"{atom} in {op}" for _, atom, op in lost)
        if not ok:
            ended[last] += 1
        ran += [r[0] for r in runs if r[0] not in ran]
        if args.log:
            events = "; ".join(f"t={t} lost {atom} during {op}" for t, atom, op in lost)
            print(f"[{label}] ep {ep} {'OK  ' if ok else 'FAIL'} {describe(runs)}"
                  + (f" | {events}" if events else "")
                  + (f" | clearance/offset {' '.join(f'{c:.1f}/{o:.0f}' for c, o in handed)} cm/mm" if handed else "")
                  + " | start " + " ".join(f"cube{i} ({x:.1f}, {y:.1f})" for i, (x, y) in enumerate(start)) + " cm")
    return {"success": wins / max(args.episodes, 1), "undone": undone, "ended": ended, "ran": ran,
            "handovers": handovers}


if __name__ == "__main__":
    main()
