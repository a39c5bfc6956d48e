"""Why an operator fails alone: Algorithm 2 trials of a learned head and of the scripted operator
from the same starts (the scripted operators bring both to the trial's start), with the bound
cube's final offset from its goal, its height, the gripper's distance to it, tilt, finger contact and
the last gripper action.

    python bench/diagnostics/operator_failures.py checkpoint=runs/<run> operator=insert trials=20 seed=4000
    python bench/diagnostics/operator_failures.py ... starts=learned   # the learned heads bring both to the start
"""
from __future__ import annotations

import math

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from bench.common import options
from envs.grounding import CubeBinding, rest_point
from envs.scripted import ScriptedOperators
from rlops.evaluation import single_operator_trial
from trainers.trained import Trained


class Recorder:
    """Wraps a policy and keeps the last tensordict it acted on."""

    def __init__(self, policy):
        self.policy, self.last = policy, None

    def __call__(self, td):
        self.last = self.policy(td)
        return self.last


class LearnedFor:
    """The learned heads for operator ``ops`` (an index, or a set of them), the scripted operators
    for the others."""

    def __init__(self, ops: int | set[int], learned, scripted):
        self.ops = torch.tensor(sorted({ops} if isinstance(ops, int) else ops), dtype=torch.long)
        self.learned, self.scripted = learned, scripted

    def __call__(self, td):
        mine = torch.isin(td["operator"].reshape(-1), self.ops)
        if not mine.any():
            return self.scripted(td)
        action = self.learned(td.clone())["action"]
        td = self.scripted(td)
        td["action"] = torch.where(mine.unsqueeze(-1), action, td["action"])
        return td


def z_axis_tilt(quat) -> float:
    """Degrees between a cube's z axis and the world's, from its quaternion (wxyz)."""
    w, x, y, _ = quat.tolist()
    return math.degrees(math.acos(max(-1.0, min(1.0, 1 - 2 * (x * x + y * y)))))


def describe(td, binding: CubeBinding) -> str:
    s = td["state"]
    blk, tgt = binding(td["binding"])
    b = int(blk[0].clamp(min=0))
    cube, goal = s["cube_pos"][0, b], rest_point(s, tgt)[0]
    tilt = z_axis_tilt(s["cube_quat"][0, b])
    xy, dz = (cube - goal)[:2].norm().item() * 1000, (cube - goal)[2].item() * 1000
    touch = int(s["contact_cube_finger"][0, b].sum())
    tcp = (s["tcp_pos"][0] - cube).norm().item() * 1000       # reach's effect: within GRASP_DISTANCE, fingers apart
    return (f"xy_err={xy:5.1f}mm dz={dz:6.1f}mm tcp_to_cube={tcp:5.1f}mm z_axis_tilt={tilt:4.1f}deg fingers_touching={touch} "
            f"finger_open={s['finger_open'][0].mean():.2f} grip_action={float(td['action'][0, 3]):+.2f}")


def main():
    args = options(__doc__, {"checkpoint": "???", "operator": "???", "trials": 20, "seed": 4000, "starts": "scripted"})
    trained = Trained.open(args.checkpoint)
    seed, trials = args.seed, args.trials
    env, task = trained.env(seed=seed)
    op = task.operators.index(args.operator)
    binding = CubeBinding(task, env.base_env.num_cubes)
    learned = trained.policy()
    scripted = ScriptedOperators(task, env.base_env.num_cubes)
    results = {}
    upstream = learned if args.starts == "learned" else scripted
    for name, policy in (("learned", LearnedFor(op, learned, upstream)), ("scripted", LearnedFor(op, scripted, upstream))):
        env.set_seed(seed)
        rec, rows = Recorder(policy), []
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            for _ in range(trials):
                ok = single_operator_trial(env, rec, op)
                rows.append((ok, describe(rec.last, binding) if rec.last is not None else ""))
        results[name] = rows
    env.close()
    for i, (mine, theirs) in enumerate(zip(results["learned"], results["scripted"])):
        print(f"trial {i:2d} learned={str(mine[0]):5s} {mine[1]}")
        print(f"         scripted={str(theirs[0]):5s} {theirs[1]}")
    for name, rows in results.items():
        done = [ok for ok, _ in rows if ok is not None]
        print(f"{name}_success={sum(done) / max(len(done), 1):.3f} trials={len(done)}")


if __name__ == "__main__":
    main()
