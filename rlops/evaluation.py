"""Single-operator evaluation (the paper's Algorithm 2) on any env built by ``operator_env``."""
from __future__ import annotations

from rlops.schedulers import FixedScheduler
from rlops.transforms import Schedule


def _schedule(env) -> Schedule:
    for t in env.transform:
        if isinstance(t, Schedule):
            return t
    raise ValueError("the env has no Schedule transform: build it with rlops.transforms.operator_env")


def single_operator_trial(env, policy, op: int) -> bool | None:
    """Run env 0 under its own scheduler until it first chooses operator ``op`` (so that ``op``'s
    preconditions hold), then run ``op`` alone; True if its success test holds (for its hold time)
    within its time-out, None if the scheduler never chose it before the episode ended."""
    schedule = _schedule(env)
    scheduler = schedule.scheduler
    task = scheduler.task
    td = env.reset()
    try:
        for _ in range(10**6):
            if int(td["operator"][0]) == op:
                schedule.scheduler = FixedScheduler(task, dict(zip(task.operators, scheduler.hold.tolist())),
                                                    task.operators[op], timeout=10**9)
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
