"""Where a learned head leaves its teacher: Algorithm 2 trials of a learned operator (the scripted
operators bring it to the trial's start) with every state it visits labelled by the scripted
operator, compared per phase of the scripted rule (align over the goal, descend to staging, lower,
release) and per action dimension.

    python bench/diagnostics/bc_divergence.py checkpoint=runs/<bc run> operator=stack trials=20 seed=7000
    python bench/diagnostics/bc_divergence.py demos=runs/<run>/demos operator=stack     # the teacher's labels only

Prints per phase: steps, mean |learned - scripted| of the xy and z commands, the mean z command of
each, how often the z command has the scripted sign (where the scripted one is not near zero), how
often the gripper command does; then each trial's end (success, xy error
and height above the goal) and how often the scripted z command flipped sign along the path.
``demos=`` reads a demonstration buffer instead: per segment of the operator, its length, its
"open" labels (and how many are the release decision, on a closed grasp) and the jumps of its z
command while closed (what a smooth network cannot fit).
"""
from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs.utils import ExplorationType, set_exploration_type

from bench.common import options
from bench.diagnostics.operator_failures import LearnedFor
from envs.factory import load_task, task_config
from envs.grounding import CubeBinding, rest_point
from envs.scripted import COARSE_ALIGN, OPEN, PLACE_ALIGN, ScriptedOperators
from rlops.evaluation import single_operator_trial
from trainers.trained import Trained

PHASES = ("align", "staging", "lower", "release")


class Labelled:
    """The learned head acting, the scripted operator's action on the same state kept beside it."""

    def __init__(self, op: int, learned, scripted, binding: CubeBinding):
        self.op, self.learned, self.scripted, self.binding = op, learned, scripted, binding
        self.rows = []

    def __call__(self, td):
        if int(td["operator"][0]) == self.op:
            teacher = self.scripted(td.clone())["action"][0]
            s = td["state"]
            blk, tgt = self.binding(td["binding"])
            cube = s["cube_pos"][0, int(blk[0].clamp(min=0))]
            err = cube - rest_point(s, tgt)[0]
            td = self.learned(td)
            self.rows.append({"action": td["action"][0].clone(), "teacher": teacher,
                              "xy": float(err[:2].norm()), "dz": float(err[2])})
            return td
        return self.learned(td)


def phase(row) -> str:
    if row["teacher"][3] == OPEN:
        return "release"
    return "align" if row["xy"] > COARSE_ALIGN else "staging" if row["xy"] > PLACE_ALIGN else "lower"


def demo_labels(path: str, operator: str):
    """The teacher's labels of ``operator`` in a demonstration buffer, segment by segment."""
    meta = json.loads((Path(path) / "demos.json").read_text())
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(meta["frames"]))
    buffer.loads(path)
    td = buffer[: len(buffer)]
    op = load_task(task_config(meta["task"])).operators.index(operator)
    rows = (td["operator"].reshape(-1) == op).nonzero().flatten()
    segment = torch.cumsum(torch.cat([torch.ones(1, dtype=torch.long), (rows.diff() != 1).long()]), 0)
    a = td["action"][rows]
    same = segment[1:] == segment[:-1]
    closed = (a[1:, 3] < 0) & (a[:-1, 3] < 0)
    jumps = ((a[1:, 2] - a[:-1, 2]).abs() > 0.3) & same & closed
    n = int(segment.max())
    opening = a[:, 3] > 0
    on_a_grasp = opening & (td["state", "finger_open"][rows].mean(-1) < 0.6)   # the release decision itself
    print(f"{operator}: {n} segments, {len(rows) / n:.1f} steps each, {float(opening.sum()) / n:.1f} "
          f"'open' labels each ({int(on_a_grasp.sum())} of {int(opening.sum())} on a closed grasp, of "
          f"{len(rows)} labels), {float(jumps.sum()) / n:.2f} jumps of the z command (> 0.3) while closed each")


def main():
    args = options(__doc__, {"checkpoint": None, "demos": None, "operator": "stack", "trials": 20, "seed": 7000})
    if args.demos:
        return demo_labels(args.demos, args.operator)
    trained = Trained.open(args.checkpoint)
    seed, trials = args.seed, args.trials
    env, task = trained.env(seed=seed)
    op = task.operators.index(args.operator)
    binding = CubeBinding(task, env.base_env.num_cubes)
    scripted = ScriptedOperators(task, env.base_env.num_cubes)
    labelled = Labelled(op, LearnedFor(op, trained.policy(), scripted), scripted, binding)
    stats, ends = defaultdict(list), []
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(trials):
            labelled.rows = []
            ok = single_operator_trial(env, labelled, op)
            rows = labelled.rows
            for r in rows:
                stats[phase(r)].append(r)
            z = torch.stack([r["teacher"][2] for r in rows]) if rows else torch.zeros(0)
            flips = int(((z[1:] * z[:-1]) < 0).sum()) if len(z) > 1 else 0
            ends.append((ok, rows[-1] if rows else None, len(rows), flips))
    env.close()
    print(f"{'phase':8s} {'steps':>6s} {'|dxy|':>6s} {'|dz|':>6s} {'z_teacher':>9s} {'z_learned':>9s} "
          f"{'z_sign_agrees':>14s} {'grip_agrees':>12s}")
    for name in PHASES:
        rows = stats.get(name, [])
        if not rows:
            print(f"{name:8s} {0:6d}")
            continue
        a, t = torch.stack([r["action"] for r in rows]), torch.stack([r["teacher"] for r in rows])
        dxy, dz = (a[:, :2] - t[:, :2]).norm(dim=-1).mean(), (a[:, 2] - t[:, 2]).abs().mean()
        moving = t[:, 2].abs() > 0.05                          # the sign of a near-zero command says nothing
        z_ok = (torch.sign(a[moving, 2]) == torch.sign(t[moving, 2])).float().mean() if moving.any() else float("nan")
        grip_ok = (torch.sign(a[:, 3]) == torch.sign(t[:, 3])).float().mean()
        print(f"{name:8s} {len(rows):6d} {dxy:6.3f} {dz:6.3f} {t[:, 2].mean():9.3f} {a[:, 2].mean():9.3f} "
              f"{z_ok:14.2f} {grip_ok:12.2f}")
    for i, (ok, last, n, flips) in enumerate(ends):
        where = f"xy={last['xy'] * 1000:5.1f}mm dz={last['dz'] * 1000:6.1f}mm" if last else "-"
        print(f"trial {i:2d} success={ok!s:5s} steps={n:3d} end {where} scripted_z_sign_flips={flips}")
    done = [ok for ok, *_ in ends if ok is not None]
    print(f"learned_success={sum(done) / max(len(done), 1):.3f} trials={len(done)}")


if __name__ == "__main__":
    main()
