"""PDDL parsing and checking, grounding into masks, and the planner, on the cube-world files."""
import time

import pytest
import torch

from envs.factory import CONF_DIR
from rlops.planner import Planner
from rlops.symbolic import PDDLError, SymbolicTask

PDDL = CONF_DIR / "pddl"
DOMAIN = PDDL / "cubes_domain.pddl"


def load(problem: str) -> SymbolicTask:
    return SymbolicTask.load(DOMAIN, PDDL / f"{problem}.pddl")


def names(task, plan):
    return [f"{task.ground[v].name}({','.join(task.ground[v].args[1:])})" for v in plan]


def test_domain_has_the_papers_operators_and_state_variables():
    task = load("stack")
    assert task.operators == ("open", "close", "reach", "lift", "move", "stack", "insert")
    preds = {p for p, _ in task.atoms}
    assert preds == {"openGripper", "graspable", "onTable", "lifted", "moving", "above", "onTop", "inSlot"}
    assert task.objects == ("cube0", "cube1", "gripper", "slot0", "slot1")
    assert task.objects_of("thing") == ("cube0", "cube1", "slot0", "slot1")


def test_or_preconditions_become_separate_ground_variants():
    task = load("stack")
    stack01 = [g for g in task.ground if g.name == "stack" and g.args == ("gripper", "cube0", "cube1")]
    assert len(stack01) == 2                                  # (held, lifted, moving) or above
    assert {("above", ("cube0", "cube1")) in g.pre[0] for g in stack01} == {True, False}


def test_applicability_is_a_batched_mask():
    task = load("stack")
    states = torch.stack([task.init, task.init.clone()])
    states[1, task.atom_index[("openGripper", ("gripper",))]] = False
    app = task.applicable(states)
    for cube in ("cube0", "cube1"):     # some disjunct of reach(cube) holds at init, none when closed
        reach = [v for v, g in enumerate(task.ground) if g.name == "reach" and g.args[1] == cube]
        assert app[0, reach].any() and not app[1, reach].any()
    assert not app[0, [v for v, g in enumerate(task.ground) if g.name == "lift"]].any()


@pytest.mark.parametrize("problem, plan", [
    ("stack", ["reach(cube0)", "close(cube0)", "lift(cube0)", "move(cube0)", "stack(cube0,cube1)"]),
    ("insert", ["reach(cube0)", "close(cube0)", "lift(cube0)", "insert(cube0,slot0)"]),
    ("tower3", ["reach(cube1)", "close(cube1)", "lift(cube1)", "move(cube1)", "stack(cube1,cube2)",
                "reach(cube0)", "close(cube0)", "lift(cube0)", "move(cube0)", "stack(cube0,cube1)"]),
    ("insert2", ["reach(cube0)", "close(cube0)", "lift(cube0)", "insert(cube0,slot0)",
                 "reach(cube1)", "close(cube1)", "lift(cube1)", "insert(cube1,slot1)"]),
])
def test_planner_solves_every_problem(problem, plan):
    task = load(problem)
    found = Planner(task).plan(task.init)
    assert names(task, found) == plan
    state = task.init
    for v in found:                       # the plan is executable and ends at the goal
        assert task.applicable(state[None])[0, v]
        state = (state & ~task.delete[v]) | task.add[v]
    assert task.goal_reached(state[None])[0]


def test_planner_batch_is_memoized_and_fast():
    task = load("tower3")
    planner = Planner(task)
    gen = torch.Generator().manual_seed(0)
    states = torch.rand(256, len(task.atoms), generator=gen) < 0.3
    planner.first_steps(states)                              # warm-up fills the memo
    t0 = time.perf_counter()
    variant, length = planner.first_steps(states)
    per_env = (time.perf_counter() - t0) / 256
    assert per_env < 1e-3, per_env
    assert variant.shape == length.shape == (256,)
    goal = task.init.clone()
    goal[task.atom_index[("onTop", ("cube0", "cube1"))]] = True
    goal[task.atom_index[("onTop", ("cube1", "cube2"))]] = True
    assert planner.first_steps(goal[None])[1].item() == 0


def write(tmp_path, domain_text=None, problem_text=None):
    d = tmp_path / "d.pddl"
    p = tmp_path / "p.pddl"
    d.write_text(domain_text or DOMAIN.read_text())
    p.write_text(problem_text or (PDDL / "stack.pddl").read_text())
    return d, p


def test_syntax_error_names_file_and_line(tmp_path):
    d, p = write(tmp_path, DOMAIN.read_text().replace("(:action close", "(:action close (", 1))
    with pytest.raises(PDDLError, match=r"d\.pddl: cannot parse the PDDL domain.*line"):
        SymbolicTask.load(d, p)


def test_undefined_predicate_in_an_action(tmp_path):
    text = DOMAIN.read_text().replace("(not (openGripper ?g)))\n\n  (:action reach", "(not (gripping ?g)))\n\n  (:action reach")
    d, p = write(tmp_path, text)
    with pytest.raises(PDDLError, match=r"d\.pddl:\d+: action 'close' uses the undefined predicate 'gripping'"):
        SymbolicTask.load(d, p)


def test_undefined_type(tmp_path):
    d, p = write(tmp_path, DOMAIN.read_text().replace("(?g - gripper ?b - block)\n    :precondition (and (openGripper ?g) (graspable",
                                                     "(?g - hand ?b - block)\n    :precondition (and (openGripper ?g) (graspable", 1))
    with pytest.raises(PDDLError, match=r"d\.pddl: .*\['hand'\].* not in available types"):
        SymbolicTask.load(d, p)


def test_undefined_object_in_the_goal(tmp_path):
    d, p = write(tmp_path, problem_text=(PDDL / "stack.pddl").read_text().replace("(onTop cube0 cube1)", "(onTop cube0 cube7)"))
    with pytest.raises(PDDLError, match=r"p\.pddl:\d+: undefined object 'cube7'"):
        SymbolicTask.load(d, p)


def test_undefined_predicate_in_the_problem(tmp_path):
    d, p = write(tmp_path, problem_text=(PDDL / "stack.pddl").read_text().replace("(onTable cube1)", "(onFloor cube1)"))
    with pytest.raises(PDDLError, match="undefined predicate 'onFloor'"):
        SymbolicTask.load(d, p)


def test_unknown_operator_name():
    with pytest.raises(PDDLError, match="unknown operator 'push'; the domain defines open, close"):
        load("stack").operator_index("push")


def test_unreachable_goal_is_an_error_not_a_hang(tmp_path):
    # without the insert operator no block ever gets into a slot
    text = DOMAIN.read_text()
    text = text[:text.index("  (:action insert")] + ")\n"
    d, p = write(tmp_path, text, (PDDL / "insert.pddl").read_text())
    task = SymbolicTask.load(d, p)
    with pytest.raises(PDDLError, match="goal is unreachable"):
        Planner(task)


def test_missing_file():
    with pytest.raises(PDDLError, match="no such PDDL file"):
        SymbolicTask.load(DOMAIN, PDDL / "nope.pddl")


@pytest.mark.parametrize("edit, message", [
    (("  (:action close", "  (:action open\n    :parameters (?g - gripper)\n    :precondition (openGripper ?g)\n"
      "    :effect (not (openGripper ?g)))\n\n  (:action close"),
     r"d\.pddl:28: action 'open' is declared twice \(lines 22 and 28\)"),
    (("    (lifted ?b - block)\n", "    (lifted ?b - block)\n    (lifted ?b - block)\n"),
     r"d\.pddl:17: predicate 'lifted' is declared twice \(lines 16 and 17\)"),
    (("(and (openGripper ?g) (graspable ?g ?b) (onTable ?b)\n", "(and (openGripper ?g) (graspable ?g ?z) (onTable ?b)\n"),
     r"d\.pddl:30: action 'close' uses \?z, which is neither one of its parameters \(\?b, \?g\) nor quantified"),
    ((":effect (openGripper ?g))", ":effect (openGripper ?h))"),
     r"d\.pddl:\d+: action 'open' uses \?h, which is neither"),
    (("(not (= ?b ?t)) (not (openGripper ?g))", "(not (= ?b ?u)) (not (openGripper ?g))"),
     r"action 'open' uses \?u"),
    (("    :parameters (?g - gripper ?b - block)\n    :precondition (and (openGripper ?g) (graspable",
      "    :parameters (?g - gripper ?b - block ?b - block)\n    :precondition (and (openGripper ?g) (graspable"),
     r"d\.pddl:29: action 'close' declares \?b twice in its :parameters; give each parameter its own name"),
])
def test_what_the_pddl_library_lets_through_is_named(tmp_path, edit, message):
    text = DOMAIN.read_text()
    assert text.count(edit[0]) >= 1
    d, p = write(tmp_path, text.replace(edit[0], edit[1], 1))
    with pytest.raises(PDDLError, match=message):
        SymbolicTask.load(d, p)


def test_a_domain_without_actions_is_refused(tmp_path):
    text = DOMAIN.read_text()
    d, p = write(tmp_path, text[:text.index("  (:action open")] + ")")
    with pytest.raises(PDDLError, match="the domain declares no action"):
        SymbolicTask.load(d, p)
