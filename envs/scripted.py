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

from envs.controller import ClampedEEPosControllerConfig
from envs.grounding import CubeBinding, rest_point
from envs.tray import CHAMFER, CUBE_HALF, EE_STEP, SLOT_DEPTH, WORKSPACE_LOW

OPEN, CLOSE = 1.0, -1.0          # ManiSkill's gripper convention
HOVER = 0.05                      # m above the grasp point while aligning over a cube
ALIGN = 0.006                     # xy error under which the gripper descends onto a cube
LIFT_TCP = 0.12                   # TCP height a lift aims for
CARRY_CLEARANCE = 0.07            # carried cube's centre this far above where it will rest
PLACE_ALIGN = 0.003               # xy error under which a carried cube is lowered
INSERT_ALIGN = 0.0015
COARSE_ALIGN = 0.005              # xy error under which a carried cube descends to the staging height
STAGING_HEIGHT = 0.025            # carried cube's centre this far above its rest point while aligning
RELEASE_GAP = 0.004               # stack: release once the cube is this close above its rest
STALLED = 0.01                    # m/s: a lowered cube this slow at the slot mouth is stopped there,
SLIPPED = 0.003                   # as is one pushed this far up the fingers
PRESS_DEPTH = 0.006               # closed fingertips aim this far below a caught cube's top
FINGERTIP_CLEARANCE = 0.008       # TCP this far above a cube's top: the fingers close above it


class ScriptedOperators(TensorDictModuleBase):
    def __init__(self, task, num_cubes: int, gain: float = 1.0):
        super().__init__()
        self.in_keys, self.out_keys = ["state", "operator", "binding"], ["action"]
        self.operators, self.gain = tuple(task.operators), gain
        self.binding = CubeBinding(task, num_cubes)
        self.tcp_floor = WORKSPACE_LOW[2] + ClampedEEPosControllerConfig.overshoot_margin

    def _toward(self, goal, tcp, gain=None):
        return ((goal - tcp) / EE_STEP * (self.gain if gain is None else gain)).clamp(-1, 1)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        s = td["state"]
        blk, tgt = self.binding(td["binding"])
        op = td["operator"].reshape(-1)
        B = s["cube_pos"].shape[0]
        rows = torch.arange(B, device=op.device)
        tcp, cube = s["tcp_pos"], s["cube_pos"][rows, blk.clamp(min=0)]
        rest = rest_point(s, tgt)                              # cube centre once placed
        offset = tcp - cube                                   # keep the grasp offset while carrying
        fingers_opening = s["finger_open"].mean(-1) > 0.6
        xyz = torch.zeros(B, 3, device=op.device)
        grip = torch.full((B,), OPEN, device=op.device)

        for k, name in enumerate(self.operators):
            m = op == k
            if not m.any():
                continue
            if name in ("open", "close"):                     # hold still (xyz stays 0)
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
                held = s["contact_cube_finger"][rows, blk.clamp(min=0)].all(-1)
                vz = s["cube_linvel"][rows, blk.clamp(min=0), 2]
                place_xyz, place_grip = self._place(name, tcp, cube, rest, offset, fingers_opening, vz)
                if name == "insert":
                    place_xyz, place_grip = self._press(tcp, cube, rest, s["finger_open"], held,
                                                        place_xyz, place_grip)
                xyz[m], grip[m] = place_xyz[m], place_grip[m]
        td.set("action", torch.cat([xyz, grip.unsqueeze(-1)], -1))
        return td

    def _place(self, name, tcp, cube, rest, offset, released, vz):
        """Carry the cube over its rest point, lower it and let go (stack on a cube, insert in a slot)."""
        align = PLACE_ALIGN if name == "stack" else INSERT_ALIGN
        xy_err = (rest - cube)[:, :2].norm(dim=-1)
        staging = rest[:, 2] + STAGING_HEIGHT                   # just above the base or the slot mouth
        cube_goal = rest.clone()
        cube_goal[:, 2] = torch.where(xy_err > COARSE_ALIGN, torch.maximum(cube[:, 2], staging),
                                      torch.where(xy_err > align, staging, rest[:, 2] - 0.002))
        near = cube[:, 2] < rest[:, 2] + STAGING_HEIGHT + 0.005
        gain = torch.where(near, 0.5, 0.8).unsqueeze(-1)
        xyz = self._toward(cube_goal + offset, tcp, gain=gain)
        if name == "stack":
            let_go = (xy_err < align + 0.001) & (cube[:, 2] - rest[:, 2] < RELEASE_GAP)
        else:
            # push it down while held; let go once in the throat, where the lead-in stops it (the
            # free cube turns and slides down by itself), or where the arm can push no lower
            in_throat = cube[:, 2] - rest[:, 2] < SLOT_DEPTH - CHAMFER
            slipped = cube[:, 2] - tcp[:, 2] > SLIPPED                   # pushed up the fingers
            stopped = (cube[:, 2] - rest[:, 2] < SLOT_DEPTH + 0.002) & ((vz.abs() < STALLED) | slipped)
            at_floor = tcp[:, 2] < self.tcp_floor + 0.001
            let_go = (xy_err < align + 0.001) & (in_throat | stopped | at_floor)
        let_go = let_go | released
        up = torch.tensor([0.0, 0.0, 0.5], device=tcp.device).expand_as(xyz)
        xyz = torch.where(let_go.unsqueeze(-1), torch.where(released.unsqueeze(-1), up, torch.zeros_like(xyz)), xyz)
        grip = torch.where(let_go, OPEN, CLOSE)
        return xyz, grip

    def _press(self, tcp, cube, rest, finger_open, held, xyz, grip):
        """A released cube caught on the slot's lead-in (the throat leaves 1.4 degrees of yaw): rise
        clear of it, close the fingers and press its top until it seats; once seated, open and rise."""
        seated = cube[:, 2] - rest[:, 2] < 0.0005
        fingers = finger_open.mean(-1)
        caught = ~seated & ~held & (cube[:, 2] < rest[:, 2] + CUBE_HALF / 2)
        up = torch.tensor([0.0, 0.0, 1.0], device=tcp.device).expand_as(xyz)
        press_goal = cube.clone()
        press_goal[:, 2] = cube[:, 2] + CUBE_HALF - PRESS_DEPTH
        clear = tcp[:, 2] > cube[:, 2] + CUBE_HALF + FINGERTIP_CLEARANCE
        closed = fingers < 0.15
        caught_xyz = torch.where(closed.unsqueeze(-1), self._toward(press_goal, tcp),
                                 torch.where(clear.unsqueeze(-1), torch.zeros_like(xyz), up))
        caught_grip = torch.where(closed | clear, CLOSE, OPEN)
        xyz = torch.where(caught.unsqueeze(-1), caught_xyz, xyz)
        grip = torch.where(caught, caught_grip, grip)
        done = seated & ~held
        return torch.where(done.unsqueeze(-1), up, xyz), torch.where(done, OPEN, grip)
