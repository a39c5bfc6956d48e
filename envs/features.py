"""Target-centric policy input: the robot, the bound cube and where it goes, in a fixed size
whatever the number of cubes (``CubeOperatorObservation``), and which of its columns each
operator's head reads (``head_inputs``)."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from envs.grounding import CubeBinding, rest_point
from envs.tray import CUBE_HALF, EE_STEP, WORKSPACE_HIGH, WORKSPACE_LOW

OPERATOR_OBS_DIM = 34
GOAL_COLUMNS = slice(OPERATOR_OBS_DIM - 5, OPERATOR_OBS_DIM)    # goal - cube (3), is-slot, has-target
# Features are scaled to order one: the networks read 1 cm as 0.1 rather than 0.01, which made the
# learned reach head markedly more precise (bench/RESULTS.md).
POSITION_SCALE = 10.0       # 1 / m: relative positions in decimetres
VELOCITY_SCALE = 5.0        # s / m: the controller's top speed (1 cm per 50 ms step) reads 1
ANGULAR_SCALE = 0.2         # s / rad
LEAD_SCALE = 1.0 / EE_STEP  # the controller target's lead over the TCP, in steps of full action


class CubeOperatorObservation:
    """``td -> [B, 34]``: TCP position in the workspace (-1..1) and velocity, the controller
    target's lead over the TCP, finger openings, wrist force (tanh), last gripper action; the bound
    cube relative to the TCP, its orientation, velocities and height; its goal (on the target cube,
    or seated in the target slot) relative to the cube, whether the target is a slot, whether there
    is a target.

    The input depends on the binding only, not on the scheduled operator: every head is trained on
    every transition, so each must see the same state whatever operator ran (``head_inputs`` says
    which columns each head reads). The target's lead is shown because the controller's target runs
    9-11 mm ahead of the TCP during scripted reach/lift/stack: the same action moves the TCP
    differently by about 1 cm against a 2-3 mm placement tolerance."""

    def __init__(self, task, num_cubes: int):
        self.binding = CubeBinding(task, num_cubes)
        lo, hi = torch.tensor(WORKSPACE_LOW), torch.tensor(WORKSPACE_HIGH)
        self.centre, self.half = (hi + lo) / 2, (hi - lo) / 2

    def __call__(self, td: TensorDictBase) -> torch.Tensor:
        s = td["state"]
        blk, tgt = self.binding(td["binding"])
        B, N = s["cube_pos"].shape[:2]
        dev = blk.device
        rows = torch.arange(B, device=dev)
        blk_i = blk.clamp(min=0)
        cube = s["cube_pos"][rows, blk_i]
        goal = rest_point(s, tgt)
        has_tgt = (tgt >= 0).float().unsqueeze(-1)
        return torch.cat([
            (s["tcp_pos"] - self.centre.to(dev)) / self.half.to(dev), VELOCITY_SCALE * s["tcp_vel"],
            LEAD_SCALE * (s["target_pos"] - s["tcp_pos"]),
            s["finger_open"], torch.tanh(s["finger_force"] / 10), s["last_gripper_action"],
            POSITION_SCALE * (cube - s["tcp_pos"]), s["cube_quat"][rows, blk_i],
            VELOCITY_SCALE * s["cube_linvel"][rows, blk_i], ANGULAR_SCALE * s["cube_angvel"][rows, blk_i],
            POSITION_SCALE * (cube[:, 2:3] - CUBE_HALF),
            POSITION_SCALE * (goal - cube) * has_tgt, (tgt >= N).float().unsqueeze(-1), has_tgt,
        ], -1)


def head_inputs(task) -> torch.Tensor:
    """bool ``[K, 34]``: the columns operator k's head reads. The goal is read only by operators
    whose PDDL action has a target parameter (open, stack, insert). The planner also binds a target
    to reach, lift and move (the scripted operators carry toward it), but their rewards ignore it,
    and as an input it cost the learned reach head precision (see docs/architecture.md)."""
    mask = torch.ones(len(task.operators), OPERATOR_OBS_DIM, dtype=torch.bool)
    targeted = torch.zeros(len(task.operators), dtype=torch.bool)
    if task.arity > 2:
        targeted[task.variant_op[task.variant_args[:, 2] >= 0]] = True
    mask[~targeted, GOAL_COLUMNS] = False
    return mask
