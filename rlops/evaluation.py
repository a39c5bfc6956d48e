"""Single-operator evaluation (the paper's Algorithm 2) on any env built by ``operator_env``."""
from __future__ import annotations

import torch

from rlops.schedulers import FixedScheduler
from rlops.transforms import rechoose, schedule_of


@torch.no_grad()
def single_operator_trial(env, policy, op: int, settle: int = 8) -> bool | None:
    """Run env 0 under its own scheduler until it chooses ``op`` or ``op``'s preconditions have held
    (some ground variant applicable) for ``settle`` steps in a row, then run ``op`` alone, bound to
    an applicable variant; True if its success test holds (for its hold time) within its time-out,
    None if neither happened. ``settle`` skips states where the preconditions hold only for an
    instant (the gripper commanded closed, its fingers still open)."""
    schedule = schedule_of(env)
    scheduler = schedule.scheduler
    task = scheduler.task
    td = env.reset()
    try:
        of_op, held = task.variant_op == op, 0
        for _ in range(10**6):
            held = held + 1 if (task.applicable(td["predicates"][:1].cpu())[0] & of_op).any() else 0
            if held >= settle or int(td["operator"][0]) == op:
                schedule.scheduler = FixedScheduler(task, dict(zip(task.operators, scheduler.hold.tolist())),
                                                    task.operators[op], timeout=10**9)
                td = rechoose(env, td)
                for _ in range(int(scheduler.timeout[op])):
                    td = env.step(policy(td))
                    if td["next", "operator_success"][0, op]:
                        return True
                    if td["next", "done"][0]:
                        return False
                    td = env.step_mdp(td)
                return False
            td = env.step(policy(td))
            if td["next", "done"][0]:
                return None
            td = env.step_mdp(td)
    finally:
        schedule.scheduler = scheduler
