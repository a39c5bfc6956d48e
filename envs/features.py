"""Target-centric policy input for the scheduled operator: the robot, the bound cube and where it
goes, in a fixed size whatever the number of cubes (``operator_observation``)."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from envs.grounding import CubeBinding, rest_point
from envs.tray import CUBE_HALF

OPERATOR_OBS_DIM = 31


class CubeOperatorObservation:
    """``td -> [B, 31]``: TCP position and velocity, finger openings, wrist force (tanh), last
    gripper action; the bound cube relative to the TCP, its orientation, velocities and height;
    its goal (on the target cube, or seated in the target slot) relative to the cube, whether the
    target is a slot, whether there is a target."""

    def __init__(self, task, num_cubes: int):
        self.binding = CubeBinding(task, num_cubes)

    def __call__(self, td: TensorDictBase) -> torch.Tensor:
        s = td["state"]
        blk, tgt = self.binding(td["binding"])
        B, N = s["cube_pos"].shape[:2]
        rows = torch.arange(B, device=blk.device)
        blk_i = blk.clamp(min=0)
        cube = s["cube_pos"][rows, blk_i]
        goal = rest_point(s, tgt)
        has_tgt = (tgt >= 0).float().unsqueeze(-1)
        return torch.cat([
            s["tcp_pos"], s["tcp_vel"], s["finger_open"], torch.tanh(s["finger_force"] / 10),
            s["last_gripper_action"],
            cube - s["tcp_pos"], s["cube_quat"][rows, blk_i], s["cube_linvel"][rows, blk_i],
            s["cube_angvel"][rows, blk_i], (cube[:, 2:3] - CUBE_HALF),
            (goal - cube) * has_tgt, (tgt >= N).float().unsqueeze(-1), has_tgt,
        ], -1)
