"""rlops' transforms on a small non-ManiSkill TorchRL env with its own PDDL domain."""
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from rlops.examples.lamp_world import lamp_policy, operator_lamp_world


def test_specs_of_the_operator_env():
    env, task = operator_lamp_world(num_envs=3)
    check_env_specs(env)
    td = env.reset()
    assert td["predicates"].shape == (3, 4) and td["predicates"].dtype == torch.bool
    assert td["operator"].shape == (3, 1) and td["binding"].shape == (3, task.arity)
    nxt = env.rand_step(td)["next"]
    assert nxt["reward"].shape == (3, 2)
    assert nxt["operator_success"].shape == (3, 2)


def test_planner_chains_operators_to_the_goal():
    env, task = operator_lamp_world(num_envs=2)
    rollout = env.rollout(40, lamp_policy, break_when_any_done=False)
    ops = rollout["operator"][0, :, 0].tolist()
    names = [task.operators[o] for i, o in enumerate(ops) if i == 0 or o != ops[i - 1]]
    assert names[:4] == ["approach", "switch", "approach", "switch"]
    assert rollout["next", "terminated"].any(1).all()
    # the first run of approach: its reward (closeness to the bound lamp) rises until it succeeds
    first_run = ops.index(1)
    r = rollout["next", "reward"][0, :first_run, 0]
    assert (r[1:] >= r[:-1]).all() and rollout["next", "operator_success"][0, first_run - 1, 0]


def test_partial_reset_keeps_the_other_envs_memory():
    env, _ = operator_lamp_world(num_envs=2)
    td = env.reset()
    for _ in range(3):
        td = env.step_mdp(env.step(lamp_policy(td)))
    before = td.select("sched_steps", "operator_held", "binding").clone()
    td["_reset"] = torch.tensor([[True], [False]])
    out = env.reset(td)
    assert out["sched_steps"][0, 0] == 0                       # env 0: fresh scheduler memory
    assert torch.equal(out["sched_steps"][1], before["sched_steps"][1])
    assert torch.equal(out["operator_held"][1], before["operator_held"][1])
    assert (out["operator_held"][0] == 0).all()


def test_uniform_scheduler_chooses_every_operator_about_equally():
    env, task = operator_lamp_world(num_envs=8, scheduler="uniform")
    rollout = env.rollout(200, lamp_policy, break_when_any_done=False)
    chosen = rollout["operator"][rollout["sched_steps"] == 0]            # the step of each choice
    counts = torch.bincount(chosen.flatten(), minlength=len(task.operators)).float()
    assert counts.sum() > 100 and counts.min() / counts.max() > 0.75, counts


def test_quickstart_notebook_runs():
    import nbformat
    from nbclient import NotebookClient
    from pathlib import Path
    path = Path(__file__).parents[1] / "notebooks" / "transforms_quickstart.ipynb"
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3").execute()
    assert any(o.get("output_type") == "display_data" for c in nb.cells for o in c.get("outputs", []))


def test_weighted_scheduler_prefers_its_main_operator():
    from rlops.examples.lamp_world import DATA
    from rlops.schedulers import make_scheduler
    from rlops.symbolic import SymbolicTask
    import pytest
    task = SymbolicTask.load(DATA / "lamps_domain.pddl", DATA / "lamps_problem.pddl")
    sched = make_scheduler("weighted", task, {"approach": 1, "switch": 1}, main="switch", main_prob=0.9)
    preds = torch.zeros(2000, len(task.atoms), dtype=torch.bool)
    variant, _ = sched._choose(preds, None)
    share = (task.variant_op[variant] == task.operator_index("switch")).float().mean()
    assert 0.85 < share < 0.95
    with pytest.raises(ValueError, match="main_prob"):
        make_scheduler("weighted", task, {"approach": 1, "switch": 1}, main="switch", main_prob=1.5)


def test_learned_scheduler_monte_carlo_update():
    from rlops.examples.lamp_world import DATA
    from rlops.schedulers import LearnedScheduler
    from rlops.symbolic import SymbolicTask
    from tensordict import TensorDict
    task = SymbolicTask.load(DATA / "lamps_domain.pddl", DATA / "lamps_problem.pddl")
    sched = LearnedScheduler(task, {"approach": 1, "switch": 1}, horizon=3, rate=0.5, temperature=10.0,
                             decay=0.5, min_temperature=0.1)
    # one finished episode: approach, switch, approach (reward 0, 1, 3 in those slots), a 4th choice past the horizon
    memory = TensorDict({"sched_schedule": torch.tensor([[0, 1, 0]]), "sched_slot": torch.tensor([[4]]),
                         "sched_returns": torch.tensor([[0.0, 1.0, 3.0]])}, [1])
    sched.end_episodes(memory)
    assert torch.allclose(sched.q_values(()), torch.tensor([2.0, 0.0]))          # 0.5 * G_0 = 0.5 * 4
    assert torch.allclose(sched.q_values((0,)), torch.tensor([0.0, 2.0]))        # 0.5 * G_1 = 0.5 * 4
    assert torch.allclose(sched.q_values((0, 1)), torch.tensor([1.5, 0.0]))      # 0.5 * G_2 = 0.5 * 3
    assert sched.episodes == 1 and sched.temperature == 5.0
    sched.end_episodes(memory)
    assert torch.allclose(sched.q_values(()), torch.tensor([3.0, 0.0]))          # 2 + 0.5 * (4 - 2)
    restored = LearnedScheduler(task, {"approach": 1, "switch": 1}, horizon=3)
    restored.load_learned_state(sched.learned_state())
    assert restored.table.keys() == sched.table.keys() and restored.episodes == 2
    assert all(torch.equal(restored.table[k], sched.table[k]) for k in sched.table)
    # cold: the greedy choice of the table's best operator
    sched.episodes = 100
    preds = torch.zeros(200, len(task.atoms), dtype=torch.bool)
    td = TensorDict({"sched_schedule": torch.full((200, 3), -1), "sched_slot": torch.zeros(200, 1, dtype=torch.long)}, [200])
    variant, _ = sched._choose(preds, td)
    assert (task.variant_op[variant] == 0).all()


def test_learned_scheduler_learns_from_the_env_episodes():
    from rlops.transforms import Schedule
    env, task = operator_lamp_world(num_envs=4, scheduler="learned")
    sched = next(t for t in env.transform if isinstance(t, Schedule)).scheduler
    rollout = env.rollout(200, lamp_policy, break_when_any_done=False)
    episodes = int(rollout["next", "done"].sum())
    assert episodes > 0 and sched.episodes == episodes
    wins = int(rollout["next", "terminated"].sum())
    assert wins > 0 and sched.q_values(()).max() > 0                 # the goal's reward reached the table
    assert (rollout["sched_slot"] >= 1).all() and (rollout["sched_schedule"][..., 0] >= 0).all()


def test_bootstrap_observation_keeps_the_binding_the_step_was_taken_with():
    from rlops.examples.lamp_world import lamp_observation
    env, task = operator_lamp_world(num_envs=1)
    rollout = env.rollout(40, lamp_policy, break_when_any_done=False)[0]
    nxt = rollout["next"]
    switched = (nxt["binding"] != rollout["binding"]).any(-1)
    assert switched.any() and (~switched).any()
    assert torch.equal(nxt["operator_obs_bootstrap"][~switched], nxt["operator_obs"][~switched])
    for t in switched.nonzero().flatten().tolist():     # the next state, seen under the step's binding
        view = nxt[t:t + 1].clone()
        view["binding"], view["operator"] = rollout["binding"][t:t + 1], rollout["operator"][t:t + 1]
        assert torch.equal(nxt["operator_obs_bootstrap"][t:t + 1], lamp_observation(view))
        assert not torch.equal(nxt["operator_obs_bootstrap"][t], nxt["operator_obs"][t])


def test_rechoose_drops_the_previous_schedulers_memory():
    from rlops.schedulers import FixedScheduler
    from rlops.transforms import rechoose, schedule_of
    env, task = operator_lamp_world(num_envs=1)
    td = env.reset()
    td = env.step_mdp(env.step(lamp_policy(td)))
    assert task.operators[int(td["operator"])] == "approach" and int(td["sched_steps"]) == 1
    schedule = schedule_of(env)
    schedule.scheduler = FixedScheduler(task, {"approach": 1, "switch": 1}, "switch", timeout=100)
    kept = env.step_mdp(env.step(lamp_policy(td.clone())))
    assert task.operators[int(kept["operator"])] == "approach"        # the planner's choice lives on
    fresh = rechoose(env, td.clone())
    assert task.operators[int(fresh["operator"])] == "switch" and int(fresh["sched_steps"]) == 0
    from rlops.examples.lamp_world import lamp_observation
    assert torch.equal(fresh["operator_obs"], lamp_observation(fresh))      # recomputed for the new binding


def test_planner_dead_end_after_steps_without_a_plan():
    from rlops.schedulers import PlannerScheduler
    from rlops.symbolic import SymbolicTask
    from tensordict import TensorDict
    from envs.factory import CONF_DIR
    task = SymbolicTask.load(CONF_DIR / "pddl/cubes_domain.pddl", CONF_DIR / "pddl/stack.pddl")
    hold = dict.fromkeys(task.operators, 1)
    sched = PlannerScheduler(task, hold, fallback="open", dead_end_steps=20)
    stuck = torch.zeros(1, len(task.atoms), dtype=torch.bool)            # gripper open, cube0 on nothing
    stuck[0, task.atoms.index(("openGripper", ("gripper",)))] = True
    stuck[0, task.atoms.index(("onTable", ("cube1",)))] = True
    assert sched.planner.plan(stuck[0]) is None
    td = TensorDict({"predicates": stuck, "is_init": torch.ones(1, 1, dtype=torch.bool)}, [1])
    for step in range(1, 21):
        td = sched(td)
        assert bool(sched.dead_end(td)[0]) == (step == 20), step
        td["is_init"] = torch.zeros(1, 1, dtype=torch.bool)
    ok = stuck.clone()
    ok[0, task.atoms.index(("onTable", ("cube0",)))] = True               # a plan again: the count restarts
    td["predicates"] = ok
    assert int(sched(td)["sched_no_plan"]) == 0
    assert PlannerScheduler(task, hold).dead_end(td) is None              # off unless asked


def test_planner_rechooses_after_a_disturbance_held_for_disturbance_hold_steps():
    from rlops.schedulers import PlannerScheduler
    from rlops.symbolic import SymbolicTask
    from tensordict import TensorDict
    from envs.factory import CONF_DIR
    task = SymbolicTask.load(CONF_DIR / "pddl/cubes_domain.pddl", CONF_DIR / "pddl/stack.pddl")
    sched = PlannerScheduler(task, dict.fromkeys(task.operators, 100), timeout=1000, fallback="open")
    start = task.init.clone()
    plan = sched.planner.plan(start)
    near = start
    for v in plan[:3]:                                                    # three steps done: a shorter plan
        near = sched._applied(near, v)
    assert len(sched.planner.plan(near)) == len(plan) - 3
    td = TensorDict({"predicates": near.unsqueeze(0), "is_init": torch.ones(1, 1, dtype=torch.bool)}, [1])
    td = sched(td)
    chosen = int(td["sched_variant"])
    td["is_init"] = torch.zeros(1, 1, dtype=torch.bool)
    td["predicates"] = start.unsqueeze(0)                                 # undone: the plan is 3 steps longer
    for step in range(1, 21):
        td = sched(td)
        rechosen = int(td["sched_steps"]) == 0
        assert rechosen == (step == 20), step                            # 19 steps are not enough, 20 are
    assert int(td["sched_variant"]) != chosen and int(td["sched_variant"]) == plan[0]


@pytest.mark.parametrize("problem,operator,timeout", [("stack", "reach", 45), ("insert", "insert", 90)])
def test_an_operator_is_rechosen_at_its_own_timeout(problem, operator, timeout):
    from omegaconf import OmegaConf
    from rlops.schedulers import make_scheduler
    from rlops.symbolic import SymbolicTask
    from tensordict import TensorDict
    from envs.factory import CONF_DIR
    task = SymbolicTask.load(CONF_DIR / "pddl/cubes_domain.pddl", CONF_DIR / f"pddl/{problem}.pddl")
    ops = OmegaConf.load(CONF_DIR / "operators/paper.yaml")
    sched = make_scheduler("planner", task, dict.fromkeys(task.operators, 1000), timeout=ops.timeout, fallback="open")
    state = task.init.clone()
    while task.ground[sched.planner.plan(state)[0]].name != operator:   # walk the plan to the operator
        state = sched._applied(state, sched.planner.plan(state)[0])
    td = TensorDict({"predicates": state.unsqueeze(0), "is_init": torch.ones(1, 1, dtype=torch.bool)}, [1])
    td = sched(td)
    assert task.operators[int(td["operator"])] == operator
    td["is_init"] = torch.zeros(1, 1, dtype=torch.bool)
    for step in range(1, timeout + 1):                                 # its effect never comes
        td = sched(td)
        assert (int(td["sched_steps"]) == 0) == (step == timeout), step


def test_schedule_truncates_dead_ends():
    from rlops.transforms import schedule_of
    env, _ = operator_lamp_world(num_envs=2)
    td = env.reset()
    schedule_of(env).scheduler.dead_end = lambda memory: torch.tensor([True, False])
    nxt = env.step(lamp_policy(td))["next"]
    assert nxt["truncated"].flatten().tolist() == [True, False] and nxt["done"].flatten().tolist() == [True, False]
    assert not nxt["terminated"].any()


def test_operator_stats_count_superseded_runs_apart():
    from rlops.stats import OperatorStats
    stats = OperatorStats(["a", "b"], timeouts=[5, 5])
    no = torch.zeros(1, 2, dtype=torch.bool)
    a_ok = torch.tensor([[True, False]])

    def run(op, steps, success_at=None):
        for t in range(steps):
            stats.update(torch.tensor([op]), torch.tensor([t == 0]), a_ok if t == success_at else no)

    run(1, 1)                 # the first update only opens a run
    run(0, 3)                 # moved on after 3 steps without success: superseded
    run(0, 5)                 # ran to its time-out: failed
    run(0, 4, success_at=2)   # succeeded
    run(1, 1)
    stats.close()
    a = stats.summary()["a"]
    assert a["runs"] == 3 and a["superseded"] == 1 and a["success_rate"] == 0.5
    assert OperatorStats(["a"]).summary()["a"]["superseded"] == 0
