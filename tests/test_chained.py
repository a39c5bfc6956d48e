"""Scripted operators chained by the planner on the real simulator: the oracle that world,
grounding, success tests and scheduler agree (full figures: bench/learning/scripted_operators.py)."""
import subprocess
import sys

import pytest

from envs.demo import run_episode
from envs.scripted import ScriptedOperators
from rlops.evaluation import single_operator_trial
from rlops.stats import OperatorStats


@pytest.mark.parametrize("task_name, episodes, need", [
    ("stack", 10, 9), ("insert", 10, 9), ("tower3", 5, 4), ("insert2", 5, 4), ("stack_raised", 3, 3),
    ("stack_insert", 3, 2), ("insert_stack", 3, 2), ("stack_on_seated", 3, 2)])
def test_chained_scripted_operators_reach_the_goal(make_operator_env, task_name, episodes, need):
    env, task = make_operator_env(task_name, seed=11)
    policy = ScriptedOperators(task, env.base_env.num_cubes)
    stats = OperatorStats(task.operators)
    wins = sum(run_episode(env, policy, task, stats)[0] for _ in range(episodes))
    assert wins >= need, f"{task_name}: {wins}/{episodes}"
    summary = stats.summary()
    assert summary["reach"]["runs"] >= episodes and summary["reach"]["success_rate"] > 0.8


@pytest.mark.parametrize("op_name", ["open", "close", "reach", "lift", "move", "stack"])
def test_each_operator_alone_from_states_where_its_preconditions_hold(make_operator_env, op_name):
    env, task = make_operator_env("stack", seed=21)
    policy = ScriptedOperators(task, env.base_env.num_cubes)
    trials = [single_operator_trial(env, policy, task.operators.index(op_name)) for _ in range(8)]
    trials = [t for t in trials if t is not None]
    assert len(trials) >= 6 and sum(trials) >= len(trials) - 1, (op_name, trials)


def test_insert_alone_seats_the_cube(make_operator_env):
    env, task = make_operator_env("insert", seed=22)
    policy = ScriptedOperators(task, env.base_env.num_cubes)
    trials = [single_operator_trial(env, policy, task.operators.index("insert")) for _ in range(8)]
    assert sum(t is True for t in trials) >= 7, trials


def test_planner_recovers_when_the_cube_is_dropped_mid_carry(make_operator_env):
    env, task = make_operator_env("stack", seed=5)
    policy = ScriptedOperators(task, env.base_env.num_cubes)
    td = env.reset()
    ops, disturbed, dropped, drop_steps = [], [], False, 0
    for _ in range(env.base_env.episode_steps):
        td = policy(td)
        name = task.operators[int(td["operator"])]
        ops.append(name)
        disturbed.append(int(td["sched_disturbed"]))
        height = float(td["state", "cube_pos"][0, 0, 2])
        if not dropped and name in ("move", "stack") and height > 0.06:
            drop_steps = 6                                     # the gripper opens mid-carry
            dropped = True
        if drop_steps:
            td["action"][:, 3] = 1.0
            drop_steps -= 1
        td = env.step(td)
        if td["next", "done"][0]:
            break
        td = env.step_mdp(td)
    assert dropped
    carry = next(i for i, o in enumerate(ops) if o in ("move", "stack"))
    assert "reach" in ops[carry:], "the planner did not go back to reach the dropped cube"
    back = carry + ops[carry:].index("reach")
    assert disturbed[back - 1] == 19, "reach was chosen again by a time-out, not by the disturbance"
    assert bool(td["next", "terminated"][0]), "the task was not finished after the drop"


def run_demo(*overrides):
    return subprocess.run([sys.executable, "-m", "envs.demo", *overrides], capture_output=True, text=True,
                          timeout=600)


def test_demo_main_job_prints_the_success_rate(tmp_path):
    out = run_demo("task=stack", "episodes=2", "seed=0", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.strip().splitlines()
    assert lines[-1].startswith("success_rate=") and lines[-1].endswith("episodes=2")
    assert any(line.startswith("episode 0:") and "reach(cube0" in line for line in lines)
    lift = next(line for line in lines if line.startswith("operator lift:"))
    assert "superseded=" in lift and "success_rate=0.000" not in lift    # the planner moves on at 1 cm


def test_demo_refuses_a_hydra_typo_clearly():
    out = run_demo("task=stak", "episodes=1")
    assert out.returncode != 0
    assert "stak" in out.stderr and "Available options" in out.stderr


def test_an_operator_alone_keeps_its_binding_until_its_success_test(make_operator_env):
    """Lift's effect (lifted) holds at 1 cm, its success test asks 4 cm for 6 steps: a trial whose
    scheduler chose again at the effect rebound lift to the other cube and failed."""
    env, task = make_operator_env("stack", seed=4000)
    scripted = ScriptedOperators(task, env.base_env.num_cubes)
    lift, seen = task.operators.index("lift"), []

    def policy(td):
        if int(td["operator"]) == lift:
            seen.append(tuple(td["binding"][0, :2].tolist()))
        return scripted(td)

    assert single_operator_trial(env, policy, lift) is True
    assert len(seen) > 6 and len(set(seen)) == 1


def test_evaluation_tries_alone_only_the_operators_asked_for(make_operator_env):
    from trainers.evaluate import evaluate_policy
    env, task = make_operator_env("stack", seed=21)
    result = evaluate_policy(env, task, ScriptedOperators(task, env.base_env.num_cubes), 0, 1, 21,
                             operators=("close", "lift"))
    assert {k.split("/")[1] for k in result if k.startswith("trials/")} == {"close", "lift"}
