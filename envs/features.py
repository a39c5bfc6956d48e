"""Target-centric policy input: the robot, the bound cube and where it goes, in a fixed size
whatever the number of cubes (``CubeOperatorObservation``), optionally the scene around them
(the nearest other things, ``scene_objects``), and which of its columns each operator's head
reads (``head_inputs``)."""
from __future__ import annotations

import itertools
import math

import torch
from mani_skill.utils.geometry.rotation_conversions import quaternion_raw_multiply, standardize_quaternion
from tensordict import TensorDictBase

from envs.grounding import CubeBinding, rest_point, thing_pos
from envs.tray import CUBE_HALF, EE_STEP, WORKSPACE_HIGH, WORKSPACE_LOW

OPERATOR_OBS_DIM = 34      # the columns every operator input has; ``scene_objects`` adds SCENE_OBJECT_DIM each
# Bumped whenever a column changes meaning at the same size, so that stored data of the old meaning
# is refused rather than read wrongly. 2: the cube's orientation up to its symmetry.
OPERATOR_OBS_VERSION = 2
GOAL_COLUMNS = slice(OPERATOR_OBS_DIM - 5, OPERATOR_OBS_DIM)    # goal - cube (3), is-slot, has-target
SCENE_OBJECT_DIM = 8       # per scene object: its position from the TCP (3) and from the bound cube (3), is-slot, present
# What reveals the previous actions: the TCP's velocity, the controller target's lead, the last
# gripper command, the cube's velocity (carried, it moves with the TCP).
MOTION_COLUMNS = [*range(3, 9), 14, *range(22, 25)]
# Features are scaled to order one: the networks read 1 cm as 0.1 rather than 0.01, which made the
# learned reach head markedly more precise (bench/RESULTS.md).
POSITION_SCALE = 10.0       # 1 / m: relative positions in decimetres
VELOCITY_SCALE = 5.0        # s / m: the controller's top speed (1 cm per 50 ms step) reads 1
ANGULAR_SCALE = 0.2         # s / rad
LEAD_SCALE = 1.0 / EE_STEP  # the controller target's lead over the TCP, in steps of full action


def _cube_symmetries() -> torch.Tensor:
    """The 24 rotations that map a cube onto itself, as unit quaternions (wxyz): the identity,
    half turns about the 3 face axes, quarter turns about them, half turns about the 6 edge
    diagonals and third turns about the 4 body diagonals."""
    quats = [(1.0, 0.0, 0.0, 0.0)] + [tuple(float(i == j) for j in range(4)) for i in (1, 2, 3)]
    for i, j in itertools.combinations(range(4), 2):
        for sign in (1.0, -1.0):
            q = [0.0] * 4
            q[i], q[j] = 1.0, sign
            quats.append(tuple(v / math.sqrt(2) for v in q))
    quats += [(0.5, 0.5 * a, 0.5 * b, 0.5 * c) for a, b, c in itertools.product((1.0, -1.0), repeat=3)]
    return torch.tensor(quats)


CUBE_SYMMETRIES = _cube_symmetries()     # [24, 4]


def canonical_cube_quat(q: torch.Tensor) -> torch.Tensor:
    """``[..., 4] -> [..., 4]``: the orientation a cube shows whatever face is up. Of the 24
    quaternions ``q * s`` that describe the same cube (``s`` a cube symmetry, applied in the cube's
    frame), the one nearest the identity, with w >= 0. The sim's raw quaternion of a cube that rolled
    90 degrees in the grasp is far from any the heads were trained on, although the cube sits exactly
    as an upright one: the learned insert failed on 8 of 8 such cubes, which the scripted insert
    seated (bench/RESULTS.md)."""
    same = quaternion_raw_multiply(q.unsqueeze(-2), CUBE_SYMMETRIES.to(q))    # [..., 24, 4]
    best = same[..., 0].abs().argmax(-1, keepdim=True)                        # [..., 1]
    return standardize_quaternion(same.gather(-2, best.unsqueeze(-1).expand(*best.shape, 4)).squeeze(-2))


def operator_obs_dim(scene_objects: int = 0) -> int:
    """The width of the operator input with ``scene_objects`` scene objects (``env.scene_objects``)."""
    return OPERATOR_OBS_DIM + scene_objects * SCENE_OBJECT_DIM


class CubeOperatorObservation:
    """``td -> [B, 34 + 8 M]``: TCP position in the workspace (-1..1) and velocity, the controller
    target's lead over the TCP, finger openings, wrist force (tanh), last gripper action; the bound
    cube relative to the TCP, its orientation (``canonical_cube_quat``), velocities and height; its
    goal (on the target cube, or seated in the target slot) relative to the cube, whether the target
    is a slot, whether there is a target.

    The input depends on the binding only, not on the scheduled operator: every head is trained on
    every transition, so each must see the same state whatever operator ran (``head_inputs`` says
    which columns each head reads). The target's lead is shown because the controller's target runs
    9-11 mm ahead of the TCP during scripted reach/lift/stack: the same action moves the TCP
    differently by about 1 cm against a 2-3 mm placement tolerance.

    ``scene_objects`` M > 0 appends the scene (``scene``): the heads otherwise read only the bound
    cube and its target, so a reach cannot see the tower or the seated cube it sweeps on its way
    (bench/RESULTS.md, "One set of operators"). 0 is the input as it was before the option."""

    def __init__(self, task, num_cubes: int, scene_objects: int = 0):
        if scene_objects < 0:
            raise ValueError(f"env.scene_objects={scene_objects}: a number of scene objects, 0 for none")
        self.binding = CubeBinding(task, num_cubes)
        lo, hi = torch.tensor(WORKSPACE_LOW), torch.tensor(WORKSPACE_HIGH)
        self.centre, self.half = (hi + lo) / 2, (hi - lo) / 2
        self.scene_objects = int(scene_objects)
        self.dim = operator_obs_dim(self.scene_objects)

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
        core = torch.cat([
            (s["tcp_pos"] - self.centre.to(dev)) / self.half.to(dev), VELOCITY_SCALE * s["tcp_vel"],
            LEAD_SCALE * (s["target_pos"] - s["tcp_pos"]),
            s["finger_open"], torch.tanh(s["finger_force"] / 10), s["last_gripper_action"],
            POSITION_SCALE * (cube - s["tcp_pos"]), canonical_cube_quat(s["cube_quat"][rows, blk_i]),
            VELOCITY_SCALE * s["cube_linvel"][rows, blk_i], ANGULAR_SCALE * s["cube_angvel"][rows, blk_i],
            POSITION_SCALE * (cube[:, 2:3] - CUBE_HALF),
            POSITION_SCALE * (goal - cube) * has_tgt, (tgt >= N).float().unsqueeze(-1), has_tgt,
        ], -1)
        return torch.cat([core, self.scene(s, blk, tgt, cube)], -1) if self.scene_objects else core

    def scene(self, s, blk: torch.Tensor, tgt: torch.Tensor, cube: torch.Tensor) -> torch.Tensor:
        """``[B, 8 M]``: the M things nearest the TCP other than the bound cube and its target, nearest
        first: every other cube (standing, carried or in a tower) and every slot (where a cube seated in
        it has its centre), each as its position from the TCP and from the bound cube, whether it is a
        slot, and 1 for present; rows beyond the things the world has stay zero. Sorted by distance with a
        mask, an object's columns mean the same in a world of any size: a cube added beyond the M
        nearest changes nothing, one added within them shifts the farther ones down a row."""
        things = thing_pos(s)                                                           # [B, T, 3]
        B, T = things.shape[:2]
        M, N, dev = self.scene_objects, s["cube_pos"].shape[1], things.device
        index = torch.arange(T, device=dev)
        other = (index != blk.unsqueeze(-1)) & (index != tgt.unsqueeze(-1))            # [B, T]
        dist = (things - s["tcp_pos"].unsqueeze(1)).norm(dim=-1).masked_fill(~other, float("inf"))
        if T < M:                                                                       # fewer things than rows
            dist = torch.cat([dist, dist.new_full((B, M - T), float("inf"))], 1)
            things = torch.cat([things, things.new_zeros(B, M - T, 3)], 1)
        order = dist.sort(dim=-1, stable=True).indices[:, :M]                          # [B, M], nearest first
        picked = things.gather(1, order.unsqueeze(-1).expand(-1, -1, 3))
        present = dist.gather(1, order).isfinite().unsqueeze(-1).float()
        rows = torch.cat([POSITION_SCALE * (picked - s["tcp_pos"].unsqueeze(1)),
                          POSITION_SCALE * (picked - cube.unsqueeze(1)),
                          (order >= N).float().unsqueeze(-1), torch.ones_like(present)], -1) * present
        return rows.reshape(B, M * SCENE_OBJECT_DIM)


def head_inputs(task, motion: bool = True, scene_objects: int = 0, scene_readers=None) -> torch.Tensor:
    """bool ``[K, 34 + 8 M]``: the columns operator k's head reads; the scene's M rows are read by the
    operators named in ``scene_readers`` (None: every head). Reading the scene cost the placing heads
    30 k frames on the task mix (bench/RESULTS.md), and the undoing it is for is the reach's.
    The goal is read only by operators whose PDDL action has a target parameter (open, stack, insert).
    The planner also binds a target to reach, lift and move (the scripted operators carry toward it),
    but their rewards ignore it, and as an input it cost the learned reach head precision (see
    docs/architecture.md).

    ``motion=False`` hides ``MOTION_COLUMNS`` from every head: a cloned policy copies the previous
    action they reveal instead of the teacher's rule (the copycat problem; the scripted operators
    read none of them for stack), one reason behaviour cloning of stack failed (bench/RESULTS.md)."""
    mask = torch.ones(len(task.operators), operator_obs_dim(scene_objects), dtype=torch.bool)
    if not motion:
        mask[:, MOTION_COLUMNS] = False
    targeted = torch.zeros(len(task.operators), dtype=torch.bool)
    if task.arity > 2:
        targeted[task.variant_op[task.variant_args[:, 2] >= 0]] = True
    mask[~targeted, GOAL_COLUMNS] = False
    if scene_readers is not None:
        unknown = sorted(set(scene_readers) - set(task.operators))
        if unknown:
            raise ValueError(f"learner.scene_inputs names {unknown}, not operators of domain {str(task.domain.name)!r}: "
                             f"choose among {', '.join(task.operators)}, or null for every head")
        mask[[o not in scene_readers for o in task.operators], OPERATOR_OBS_DIM:] = False
    return mask
