"""Breadth-first planner over ground operator variants, memoized by symbolic state.

States are Python ints (one bit per atom column), so a batch of envs costs one dictionary lookup
each once their states have been seen; a miss runs one breadth-first search and memoizes every
state on the plan it finds (each suffix of a shortest plan is a shortest plan).
"""
from __future__ import annotations

from collections import deque

import numpy as np
import torch

from rlops.symbolic import PDDLError, SymbolicTask

NO_PLAN = -1


class Planner:
    def __init__(self, task: SymbolicTask, max_states: int = 200_000):
        self.task, self.max_states = task, max_states
        bits = lambda m: int(sum(1 << i for i in m.nonzero().flatten().tolist()))
        self._pre = [(bits(p), bits(n)) for p, n in zip(task.pre_pos, task.pre_neg)]
        self._eff = [(bits(a), bits(d)) for a, d in zip(task.add, task.delete)]
        self._goal = [(bits(task.mask(p)), bits(task.mask(n))) for p, n in task.goal]
        self._memo: dict[int, tuple[int, int]] = {}
        if self.plan(task.init) is None:
            raise PDDLError(f"{task._texts['problem'][0]}: the goal is unreachable from :init with the "
                            f"domain's operators ({', '.join(task.operators)})")

    @property
    def memo_size(self) -> int:
        return len(self._memo)

    @staticmethod
    def keys(states: torch.Tensor) -> list[int]:
        """One int per row of ``[B, P]`` bool states: bit i is atom column i."""
        packed = np.packbits(states.reshape(-1, states.shape[-1]).cpu().numpy(), axis=1, bitorder="little")
        return [int.from_bytes(row.tobytes(), "little") for row in packed]

    def _is_goal(self, s: int) -> bool:
        return any(s & p == p and not s & n for p, n in self._goal)

    def _search(self, start: int) -> tuple[int, int]:
        if self._is_goal(start):
            return NO_PLAN, 0
        parent = {start: None}
        queue = deque([start])
        while queue:
            s = queue.popleft()
            for v, ((pos, neg), (add, delete)) in enumerate(zip(self._pre, self._eff)):
                if s & pos != pos or s & neg:
                    continue
                nxt = (s & ~delete) | add
                if nxt in parent:
                    continue
                parent[nxt] = (s, v)
                if self._is_goal(nxt):
                    return self._memoize(parent, nxt)
                if len(parent) > self.max_states:
                    raise RuntimeError(f"planning visited more than {self.max_states} states; "
                                       "raise max_states or simplify the domain")
                queue.append(nxt)
        return NO_PLAN, NO_PLAN

    def _memoize(self, parent, goal: int) -> tuple[int, int]:
        path, s = [], goal
        while parent[s] is not None:
            s, v = parent[s]
            path.append((s, v))
        for length, (s, v) in enumerate(reversed(path)):
            self._memo[s] = (v, len(path) - length)
        return self._memo[path[-1][0]]

    def lookup(self, key: int) -> tuple[int, int]:
        """(first ground variant, plan length) from a state key; length 0 at the goal, -1 if dead end."""
        hit = self._memo.get(key)
        if hit is None:
            hit = self._memo[key] = self._search(key)
        return hit

    def first_steps(self, states: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``[B, P]`` bool -> (first variant [B], plan length [B]); -1 where no plan exists."""
        out = np.array([self.lookup(k) for k in self.keys(states)], dtype=np.int64).reshape(-1, 2)
        out = torch.from_numpy(out).to(states.device)
        return out[:, 0], out[:, 1]

    def scheduled_operators(self) -> list[int]:
        """The operators some plan begins with from some state reachable from :init (every applicable
        variant applied, breadth first): what the planner scheduler can choose in the task's symbolic
        model, in the domain's order. The others' heads have nothing to learn for this task."""
        start = self.keys(self.task.init[None])[0]
        seen, queue, chosen = {start}, deque([start]), set()
        while queue:
            s = queue.popleft()
            v, length = self.lookup(s)
            if length > 0:
                chosen.add(int(self.task.variant_op[v]))
            for (pos, neg), (add, delete) in zip(self._pre, self._eff):
                nxt = (s & ~delete) | add
                if s & pos == pos and not s & neg and nxt not in seen:
                    seen.add(nxt)
                    queue.append(nxt)
        return sorted(chosen)

    def plan(self, state: torch.Tensor) -> list[int] | None:
        """Whole plan (ground variant indices) from one state, or None when the goal is unreachable."""
        key, steps = self.keys(state[None])[0], []
        while True:
            v, length = self.lookup(key)
            if length == NO_PLAN:
                return None
            if length == 0:
                return steps
            steps.append(v)
            add, delete = self._eff[v]
            key = (key & ~delete) | add
