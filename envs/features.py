"""Target-centric policy input for the scheduled operator: the robot, the bound cube and where it
goes, in a fixed size whatever the number of cubes (``operator_observation``)."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from envs.grounding import CubeBinding, rest_point
from envs.tray import CUBE_HALF, WORKSPACE_HIGH, WORKSPACE_LOW

OPERATOR_OBS_DIM = 31
# Features are scaled to order one: the networks read 1 cm as 0.1 rather than 0.01, which made the
# learned reach head markedly more precise (bench/RESULTS.md).
POSITION_SCALE = 10.0       # 1 / m: relative positions in decimetres
VELOCITY_SCALE = 5.0        # s / m: the controller's top speed (1 cm per 50 ms step) reads 1
ANGULAR_SCALE = 0.2         # s / rad


class CubeOperatorObservation:
    """``td -> [B, 31]``: TCP position in the workspace (-1..1) and velocity, finger openings,
    wrist force (tanh), last gripper action; the bound cube relative to the TCP, its orientation,
    velocities and height; its goal (on the target cube, or seated in the target slot) relative
    to the cube, whether the target is a slot, whether there is a target.

    The goal is shown only to operators whose PDDL action has a target parameter (open, stack,
    insert). The planner also binds a target to reach, lift and move (the scripted operators carry
    toward it), but their rewards ignore it, and as an input it cost the learned reach head
    precision (see docs/architecture.md)."""

    def __init__(self, task, num_cubes: int):
        self.binding = CubeBinding(task, num_cubes)
        lo, hi = torch.tensor(WORKSPACE_LOW), torch.tensor(WORKSPACE_HIGH)
        self.centre, self.half = (hi + lo) / 2, (hi - lo) / 2
        self.targeted = torch.zeros(len(task.operators), dtype=torch.bool)
        if task.arity > 2:
            self.targeted[task.variant_op[task.variant_args[:, 2] >= 0]] = True

    def __call__(self, td: TensorDictBase) -> torch.Tensor:
        s = td["state"]
        blk, tgt = self.binding(td["binding"])
        tgt = torch.where(self.targeted.to(tgt.device)[td["operator"].reshape(-1)], tgt, -1)
        B, N = s["cube_pos"].shape[:2]
        dev = blk.device
        rows = torch.arange(B, device=dev)
        blk_i = blk.clamp(min=0)
        cube = s["cube_pos"][rows, blk_i]
        goal = rest_point(s, tgt)
        has_tgt = (tgt >= 0).float().unsqueeze(-1)
        return torch.cat([
            (s["tcp_pos"] - self.centre.to(dev)) / self.half.to(dev), VELOCITY_SCALE * s["tcp_vel"],
            s["finger_open"], torch.tanh(s["finger_force"] / 10), s["last_gripper_action"],
            POSITION_SCALE * (cube - s["tcp_pos"]), s["cube_quat"][rows, blk_i],
            VELOCITY_SCALE * s["cube_linvel"][rows, blk_i], ANGULAR_SCALE * s["cube_angvel"][rows, blk_i],
            POSITION_SCALE * (cube[:, 2:3] - CUBE_HALF),
            POSITION_SCALE * (goal - cube) * has_tgt, (tgt >= N).float().unsqueeze(-1), has_tgt,
        ], -1)
