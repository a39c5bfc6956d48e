"""Cube-world state variables (paper Table I) grounded from the env's ``state`` sub-tensordict.

``CubeGrounding(task)`` is the grounding callable for ``rlops.transforms.GroundPredicates``: it
computes every state variable for all blocks and things at once and gathers them into the
symbolic task's atom columns. Objects map to env indices by name: ``cube<i>`` is cube i,
``slot<k>`` slot k; "things" are the cubes followed by the slots.
"""
from __future__ import annotations

import re

import torch
from tensordict import TensorDictBase

from envs import constants as C
from envs.tray import CUBE_HALF
from rlops.symbolic import SymbolicTask


def height(state) -> torch.Tensor:
    """Bottom height of each cube above the tray floor (upright cube), [B, N]."""
    return state["cube_pos"][..., 2] - CUBE_HALF


def thing_pos(state) -> torch.Tensor:
    """Reference point of every thing, [B, N + S, 3]: a cube's centre, or where a cube seated in
    the slot has its centre."""
    slots = state["slot_pos"] + torch.tensor([0.0, 0.0, CUBE_HALF], device=state["slot_pos"].device)
    return torch.cat([state["cube_pos"], slots], dim=1)


def rest_point(state, thing: torch.Tensor) -> torch.Tensor:
    """Where a cube bound to ``thing`` (env thing index per env, [B]; -1 unbound) comes to rest,
    [B, 3]: on top of a target cube, or seated in a target slot."""
    N = state["cube_pos"].shape[1]
    rows = torch.arange(thing.shape[0], device=thing.device)
    rest = thing_pos(state)[rows, thing.clamp(min=0)]
    rest[:, 2] += 2 * CUBE_HALF * (thing < N)
    return rest


def graspable(state) -> torch.Tensor:
    """Each cube graspable, [B, N]: the TCP within ``GRASP_DISTANCE`` of its centre and both fingers open past
    ``GRASP_MIN_OPENING`` (the predicate, and reach's e16 reward, read this one test)."""
    tcp_dist = (state["cube_pos"] - state["tcp_pos"][:, None]).norm(dim=-1)
    fingers_apart = (state["finger_open"] > C.GRASP_MIN_OPENING).all(-1, keepdim=True)
    return (tcp_dist < C.GRASP_DISTANCE) & fingers_apart


def state_variables(state: TensorDictBase) -> dict[str, torch.Tensor]:
    """All state variables, indexed [B, *args] with gripper, block and thing axes."""
    cube = state["cube_pos"]
    h = height(state)
    speed = state["cube_linvel"].norm(dim=-1)
    acc = state["cube_acc"].norm(dim=-1)
    rel = cube[:, :, None] - thing_pos(state)[:, None]                          # [B, N, T, 3]
    slotted = state["cube_seated"]                                             # [B, N, S]
    N = cube.shape[1]
    dz = cube[:, :, None, 2] - cube[:, None, :, 2]
    xy = (cube[:, :, None, :2] - cube[:, None, :, :2]).norm(dim=-1)
    return {
        "openGripper": state["last_gripper_action"] > C.GRIPPER_OPEN_ACTION,          # [B, 1]
        "graspable": graspable(state)[:, None],                                        # [B, 1, N]
        "onTable": (state["contact_cube_tray"] | (h < C.ON_TABLE_HEIGHT)) & ~slotted.any(-1),
        "lifted": h > C.LIFTED_HEIGHT,
        "moving": (speed > C.MOVING_SPEED) & (acc < C.MOVING_MAX_ACCEL),
        "above": (rel[..., :2].norm(dim=-1) < C.ABOVE_XY) & (rel[..., 2] > C.ABOVE_DZ),  # [B, N, T]
        "onTop": state["contact_cube_cube"] & (dz > C.ON_TOP_DZ) & (xy < C.ON_TOP_XY)
                 & ~torch.eye(N, dtype=torch.bool, device=cube.device),                # [B, N, N]
        "inSlot": slotted,                                                              # [B, N, S]
    }


def object_indices(task: SymbolicTask, num_cubes: int) -> dict[str, int]:
    """Env index of each block (``cube<i>`` -> i) and slot (``slot<k>`` -> k) of the problem."""
    index = {}
    for names, pattern in ((task.objects_of("block"), r"cube(\d+)$"), (task.objects_of("slot"), r"slot(\d+)$")):
        for name in names:
            m = re.match(pattern, name)
            if m is None:
                raise ValueError(f"object {name!r} of the problem does not name a cube ('cube<i>') or "
                                 f"a slot ('slot<k>') of the tray")
            index[name] = int(m.group(1))
    for name in task.objects_of("block"):
        if index[name] >= num_cubes:
            raise ValueError(f"the problem names {name!r} but the env has {num_cubes} cubes; "
                             f"set env.num_cubes to at least {index[name] + 1}")
    return index


class CubeBinding:
    """Scheduler binding (object indices of ``(gripper, block, thing)``) -> env indices
    ``(block [B], thing [B])``; a thing is a cube index, or N + k for slot k; -1 where unbound."""

    def __init__(self, task: SymbolicTask, num_cubes: int):
        index = object_indices(task, num_cubes)
        table = [index[o] + (num_cubes if o.startswith("slot") else 0) if o in index else -1 for o in task.objects]
        self.table = torch.tensor(table + [-1], dtype=torch.long)   # last entry: unbound (-1)

    def __call__(self, binding: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        table = self.table.to(binding.device)
        pick = lambda col: table[binding[:, col]] if binding.shape[1] > col else torch.full_like(binding[:, 0], -1)
        return pick(1), pick(2)


class CubeGrounding:
    """Grounding callable: env tensordict -> ``predicates`` bool [B, P] in the task's atom order."""

    def __init__(self, task: SymbolicTask, num_cubes: int):
        self.index = object_indices(task, num_cubes)
        self.num_cubes = num_cubes
        self._types = {str(p.name): [str(next(iter(t.type_tags))) for t in p.terms] for p in task.domain.predicates}
        self.atoms = task.atoms
        self._columns = None

    def _position(self, obj: str, type_name: str) -> int:
        if type_name == "gripper":
            return 0
        i = self.index[obj]
        return i + (self.num_cubes if type_name == "thing" and obj.startswith("slot") else 0)

    def _gather_index(self, v: dict[str, torch.Tensor]) -> torch.Tensor:
        """Column of each atom in the concatenation of the flattened state variables."""
        offsets, start = {}, 0
        for name, t in v.items():
            offsets[name] = start
            start += t[0].numel()
        cols = []
        for pred, args in self.atoms:
            shape = v[pred].shape[1:]
            idx = [self._position(o, ty) for o, ty in zip(args, self._types[pred])] or [0]
            flat = 0
            for i, n in zip(idx, shape):
                flat = flat * n + i
            cols.append(offsets[pred] + flat)
        return torch.tensor(cols, dtype=torch.long)

    def __call__(self, td: TensorDictBase) -> torch.Tensor:
        v = state_variables(td["state"])
        if self._columns is None:
            self._columns = self._gather_index(v)
        flat = torch.cat([t.flatten(1) for t in v.values()], dim=1)
        return flat[:, self._columns.to(flat.device)]
