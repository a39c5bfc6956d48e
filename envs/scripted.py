"""Hand-written controller for every cube-world operator, as one TensorDict policy.

``ScriptedOperators(task, num_cubes)`` reads ``state``, ``operator`` and ``binding`` and writes
``action``. Each operator is a closed-loop rule on the current state (no memory), so it resumes
correctly after a disturbance or a re-plan. Chained by the planner scheduler they are the oracle
that shows world, grounding, success tests and scheduler agree; later they supply demonstrations.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from envs import constants as C
from envs.grounding import CubeBinding, thing_pos
from envs.tray import CUBE_HALF, EE_STEP

OPEN, CLOSE = 1.0, -1.0          # ManiSkill's gripper convention
HOVER = 0.05                      # m above the grasp point while aligning over a cube
ALIGN = 0.006                     # xy error under which the gripper descends onto a cube
LIFT_TCP = 0.12                   # TCP height a lift aims for
CARRY_CLEARANCE = 0.07            # carried cube's centre this far above where it will rest
PLACE_ALIGN = 0.003               # xy error under which a carried cube is lowered
INSERT_ALIGN = 0.0015
RELEASE_GAP = 0.004               # stack: release once the cube is this close above its rest
SLIPPED = 0.003                   # the held cube rode up the fingers by this much: it is blocked


class ScriptedOperators(TensorDictModuleBase):
    def __init__(self, task, num_cubes: int, gain: float = 1.0):
        super().__init__()
        self.in_keys, self.out_keys = ["state", "operator", "binding"], ["action"]
        self.operators, self.gain = tuple(task.operators), gain
        self.binding = CubeBinding(task, num_cubes)

    def _toward(self, goal, tcp, gain=None):
        return ((goal - tcp) / EE_STEP * (gain or self.gain)).clamp(-1, 1)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        s = td["state"]
        blk, tgt = self.binding(td["binding"])
        op = td["operator"].reshape(-1)
        B, N = s["cube_pos"].shape[:2]
        rows = torch.arange(B, device=op.device)
        tcp, cube = s["tcp_pos"], s["cube_pos"][rows, blk.clamp(min=0)]
        things = thing_pos(s)
        target = things[rows, tgt.clamp(min=0)]
        onto_cube = (tgt < N).unsqueeze(-1)
        rest = target + onto_cube * torch.tensor([0.0, 0.0, 2 * CUBE_HALF], device=op.device)  # cube centre when placed
        offset = tcp - cube                                   # keep the grasp offset while carrying
        fingers_opening = s["finger_open"].mean(-1) > 0.6
        xyz = torch.zeros(B, 3, device=op.device)
        grip = torch.full((B,), OPEN, device=op.device)

        def hold(mask):
            xyz[mask] = 0.0

        for k, name in enumerate(self.operators):
            m = op == k
            if not m.any():
                continue
            if name in ("open", "close"):
                hold(m)
                grip[m] = OPEN if name == "open" else CLOSE
            elif name == "reach":
                xy_err = (cube - tcp)[:, :2].norm(dim=-1)
                goal = cube.clone()
                goal[:, 2] = torch.where(xy_err > ALIGN, torch.maximum(cube[:, 2] + HOVER, tcp[:, 2]), cube[:, 2])
                xyz[m] = self._toward(goal, tcp)[m]
                grip[m] = OPEN
            elif name == "lift":
                goal = tcp.clone()
                goal[:, 2] = LIFT_TCP
                xyz[m] = self._toward(goal, tcp)[m]
                grip[m] = CLOSE
            elif name == "move":
                goal = rest + offset
                goal[:, 2] += CARRY_CLEARANCE
                xyz[m] = self._toward(goal, tcp)[m]
                grip[m] = CLOSE
            elif name in ("stack", "insert"):
                place_xyz, place_grip = self._place(name, tcp, cube, rest, offset, fingers_opening)
                xyz[m], grip[m] = place_xyz[m], place_grip[m]
        xyz = torch.where((op < 0).unsqueeze(-1), torch.zeros_like(xyz), xyz)
        td.set("action", torch.cat([xyz, grip.unsqueeze(-1)], -1))
        return td

    def _place(self, name, tcp, cube, rest, offset, released):
        """Carry the cube over its rest point, lower it and let go (stack on a cube, insert in a slot)."""
        align = PLACE_ALIGN if name == "stack" else INSERT_ALIGN
        xy_err = (rest - cube)[:, :2].norm(dim=-1)
        high = rest[:, 2] + CUBE_HALF + 0.01                    # just above the base or the slot mouth
        cube_goal = rest.clone()
        cube_goal[:, 2] = torch.where(xy_err > align, torch.maximum(cube[:, 2], high), rest[:, 2] - 0.002)
        gain = torch.where(xy_err > align, 1.0, 0.5).unsqueeze(-1)
        xyz = self._toward(cube_goal + offset, tcp, gain=gain)
        if name == "stack":
            let_go = (xy_err < align + 0.001) & (cube[:, 2] - rest[:, 2] < RELEASE_GAP)
        else:
            seated = cube[:, 2] - rest[:, 2] < 0.0005
            blocked = (cube[:, 2] - tcp[:, 2] > SLIPPED) & (cube[:, 2] < rest[:, 2] + CUBE_HALF)
            let_go = (xy_err < align + 0.001) & (seated | blocked)
        let_go = let_go | released
        up = torch.tensor([0.0, 0.0, 0.5], device=tcp.device).expand_as(xyz)
        xyz = torch.where(let_go.unsqueeze(-1), torch.where(released.unsqueeze(-1), up, torch.zeros_like(xyz)), xyz)
        grip = torch.where(let_go, OPEN, CLOSE)
        return xyz, grip
