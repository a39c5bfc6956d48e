"""Per-operator rewards (paper Table III, elements 1-10) and success tests, relative to the binding.

``CubeRewards(task, num_cubes)`` is the scoring callable for ``rlops.transforms.OperatorRewards``: given
the step's input tensordict (``action``, ``binding``) and its ``next`` tensordict (``state``) it
returns every operator's reward and instantaneous success, ``[B, K]`` each, in ``operators``
order. The binding names ``(gripper, block, thing)`` (``envs.grounding.CubeBinding``).
Numbered helpers are the table's elements; shaping details follow the authors' code.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from envs import constants as C
from envs.grounding import CubeBinding, height, thing_pos
from envs.tray import CUBE_HALF, WORKSPACE_HIGH, WORKSPACE_LOW

SPARSE = 1.5            # value of a sparse element inside its threshold (authors' code)
NEAR_BLOCK = 0.02       # e3: EE-block distance of the sparse term
MOVE_NEAR = 0.04        # e8: block velocity only counts with the EE this close to the block
LIMIT_MARGIN = 0.005    # workspace penalty: within 5 mm of a face
BASE_REST_TOL = 0.005   # base block knocked off its rest height by more than this


class CubeRewards:
    OPERATORS = ("open", "close", "reach", "lift", "move", "stack", "insert")

    def __init__(self, task, num_cubes: int):
        unknown = [o for o in task.operators if o not in self.OPERATORS]
        if unknown:
            raise ValueError(f"no cube-world reward for operator(s) {unknown}; "
                             f"rewards exist for {', '.join(self.OPERATORS)}")
        self.operators = tuple(task.operators)
        self.binding = CubeBinding(task, num_cubes)
        self.lo, self.hi = torch.tensor(WORKSPACE_LOW), torch.tensor(WORKSPACE_HIGH)

    def __call__(self, td: TensorDictBase, next_td: TensorDictBase):
        s, a = next_td["state"], td["action"]
        bound, tgt = self.binding(td["binding"])
        B, N = s["cube_pos"].shape[:2]
        rows = torch.arange(B, device=a.device)
        blk = bound.clamp(min=0)
        has_tgt = tgt >= 0
        cube = s["cube_pos"][rows, blk]
        h = height(s)[rows, blk]
        tcp = s["tcp_pos"]
        d_ee = (cube - tcp).norm(dim=-1)
        speed = s["cube_linvel"][rows, blk].norm(dim=-1)
        acc = s["cube_acc"][rows, blk].norm(dim=-1)
        # where the block should end: on top of a target cube, or seated in a target slot
        goal = thing_pos(s)[rows, tgt.clamp(min=0)]
        goal = goal + (tgt < N).unsqueeze(-1) * torch.tensor([0.0, 0.0, 2 * CUBE_HALF], device=a.device)
        d_goal = (cube - goal).norm(dim=-1)
        grip, a_xyz = a[:, 3], a[:, :3]
        opens, closes = (grip > 0).float(), (grip < 0).float()

        e2 = -0.1 * a_xyz.norm(dim=-1)
        e3 = SPARSE * (d_ee < NEAR_BLOCK).float()
        e4 = 1 - torch.tanh(10 * d_ee)
        e5 = ((s["finger_open"] > C.GRIP_OK[0]) & (s["finger_open"] < C.GRIP_OK[1])).all(-1).float()
        e6 = (h / 0.08).clamp(max=SPARSE)
        e7 = SPARSE * (h > C.LIFTED_HEIGHT).float()
        e8 = 5 * speed * (d_ee < MOVE_NEAR).float()
        e9 = -0.1 * acc.clamp(max=SPARSE)
        e10 = (1 - torch.tanh(10 * d_goal)) * has_tgt.float()

        on_target = s["contact_cube_cube"][rows, blk, tgt.clamp(min=0, max=N - 1)] & (tgt < N) & has_tgt
        dz = cube[:, 2] - goal[:, 2] + 2 * CUBE_HALF
        placed = on_target & (dz > C.ON_TOP_DZ) & ~s["contact_cube_tray"][rows, blk]

        # shared penalties: pushing into a workspace face; knocking the base cube off its rest height
        lo, hi = self.lo.to(a.device), self.hi.to(a.device)
        at_lo, at_hi = s["tcp_pos"] < lo + LIMIT_MARGIN, s["tcp_pos"] > hi - LIMIT_MARGIN
        limit = -0.1 * ((a_xyz.clamp(max=0).abs() * at_lo) + (a_xyz.clamp(min=0) * at_hi)).sum(-1)
        base = s["cube_pos"][rows, tgt.clamp(min=0, max=N - 1), 2]
        knocked = ((tgt < N) & has_tgt & ((base - CUBE_HALF).abs() > BASE_REST_TOL)
                   & ~s["contact_cube_cube"][rows, tgt.clamp(min=0, max=N - 1)].any(-1)).float()

        near = (d_ee < 0.1) & (s["tcp_vel"].norm(dim=-1) < 0.08)
        reward = {
            "open": opens + e2 + e3,
            "close": closes + e2 + e3,
            "reach": e4,
            "lift": closes + e4 + e5 + e6,
            "move": e3 + e4 + e5 + e7 + e8 + e9,
            "stack": (opens == placed.float()).float() + e2 + e3 + e4 + e5 + e7 + e8 + e10 - 0.2 * knocked,
            "insert": e3 + e4 + e10,
        }
        success = {
            "open": (grip > 0) & near,
            "close": (grip < 0) & near,
            "reach": d_ee < C.REACH_DISTANCE,
            "lift": h > C.LIFT_HEIGHT,
            "move": (speed > C.MOVING_SPEED) & (acc < C.MOVING_MAX_ACCEL) & (h > C.LIFTED_HEIGHT),
            "stack": placed,
            "insert": (d_goal < C.SLOT_XY) & (tgt >= N),
        }
        r = torch.stack([reward[o] + limit - 0.1 * knocked for o in self.operators], -1)
        ok = torch.stack([success[o] & (bound >= 0) for o in self.operators], -1)
        return r, ok
