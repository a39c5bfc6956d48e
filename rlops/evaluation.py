"""Single-operator evaluation (the paper's Algorithm 2) on any env built by ``operator_env``."""
from __future__ import annotations

import torch

from rlops.schedulers import FixedScheduler
from rlops.transforms import rechoose, schedule_of


def _variant_on(task, op: int, binding: torch.Tensor, preds: torch.Tensor) -> int | None:
    """A ground variant of ``op`` on the objects of ``binding`` (positions the variant has), an
    applicable one first; None if ``op`` has none on them."""
    args = task.variant_args
    same = (task.variant_op == op) & ((args == binding) | (args < 0)).all(-1)
    ranked = (same & task.applicable(preds[None])[0]).nonzero().flatten().tolist() + same.nonzero().flatten().tolist()
    return ranked[0] if ranked else None


NEVER = 10**9     # steps: the trial's scheduler neither times out nor moves on by itself


@torch.no_grad()
def single_operator_trial(env, policy, op: int, settle: int = 8) -> bool | None:
    """Run env 0 under its own scheduler until it chooses ``op`` or ``op``'s preconditions have held
    (some ground variant applicable) for ``settle`` steps in a row, then run ``op`` alone; True if
    its success test holds (for its hold time) within its time-out, None if neither happened.
    ``settle`` skips states where the preconditions hold only for an instant (the gripper commanded
    closed, its fingers still open).

    The trial keeps one binding throughout: the scheduler's own when it chose ``op``, else ``op``
    on the objects the scheduler is working on (open after close: the grasped cube, not the other
    one whose "not graspable, on the table" makes open applicable too), else an applicable variant
    chosen afresh (handed the other operator's memory, a scheduler keeps that operator running).
    A scheduler that chose again once ``op``'s symbolic effect held would rebind it to another
    object before its (stricter) success test could hold: lift's effect holds at 1 cm, its success
    asks 4 cm for 6 steps."""
    schedule = schedule_of(env)
    scheduler = schedule.scheduler
    task = scheduler.task
    td = env.reset()
    try:
        of_op, held = task.variant_op == op, 0
        for _ in range(10**6):
            held = held + 1 if (task.applicable(td["predicates"][:1].cpu())[0] & of_op).any() else 0
            chosen = int(td["operator"][0]) == op
            if held >= settle or chosen:
                schedule.scheduler = FixedScheduler(task, dict.fromkeys(task.operators, NEVER),
                                                    task.operators[op], timeout=NEVER)
                if not chosen:
                    td = rechoose(env, td, _variant_on(task, op, td["binding"][0].cpu(), td["predicates"][0].cpu()))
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
