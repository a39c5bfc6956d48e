"""State variables and operator rewards on cubes placed in known poses in the real simulator."""
import pytest
import torch

from conftest import place_cube
from envs.tray import CUBE_HALF, SLOT_CENTRES


def settle(env, td, steps=15, grip=1.0):
    for _ in range(steps):
        td["action"] = torch.tensor([[0.0, 0.0, 0.0, grip]])
        td = env.step_mdp(env.step(td))
    return td


def atoms(task, td):
    return {name for name, v in zip(task.atom_names(), td["predicates"][0].tolist()) if v}


def test_cubes_resting_apart(make_operator_env):
    env, task = make_operator_env("stack")
    td = env.reset()
    place_cube(env.base_env, 0, [0.08, 0.06, CUBE_HALF])
    place_cube(env.base_env, 1, [-0.02, -0.07, CUBE_HALF])
    held = atoms(task, settle(env, td))
    assert held == {"openGripper(gripper)", "onTable(cube0)", "onTable(cube1)"}


def test_cube_on_cube(make_operator_env):
    env, task = make_operator_env("stack")
    td = env.reset()
    place_cube(env.base_env, 1, [0.05, 0.05, CUBE_HALF])
    place_cube(env.base_env, 0, [0.05, 0.05, 3 * CUBE_HALF + 0.001])
    held = atoms(task, settle(env, td))
    assert {"onTop(cube0,cube1)", "lifted(cube0)", "onTable(cube1)"} <= held
    assert "onTable(cube0)" not in held and "onTop(cube1,cube0)" not in held


def test_a_goals_tower_starts_built(make_operator_env):
    """STACK_RAISED resets with cube1 on cube2, aligned, and its grounding says so once it has settled
    (seed 3's third start put the open fingers inside the tower before TCP starts kept clear of it)."""
    env, task = make_operator_env("stack_raised", seed=3)
    for _ in range(3):
        td = settle(env, env.reset(), steps=3)
        pos = td["state", "cube_pos"][0]
        assert (pos[1, :2] - pos[2, :2]).norm() < 1e-3 and abs(pos[1, 2] - 3 * CUBE_HALF) < 1e-3
        held = atoms(task, td)
        assert {"onTop(cube1,cube2)", "onTable(cube0)", "onTable(cube2)"} <= held and "onTable(cube1)" not in held


def test_cube_in_slot(make_operator_env):
    env, task = make_operator_env("insert2")
    td = env.reset()
    x, y = SLOT_CENTRES[1]
    place_cube(env.base_env, 0, [x, y, CUBE_HALF + 0.003])
    held = atoms(task, settle(env, td, steps=25))
    assert "inSlot(cube0,slot1)" in held and "onTable(cube0)" not in held and "lifted(cube0)" not in held


def test_graspable_needs_the_tcp_at_the_cube_and_open_fingers(make_operator_env):
    env, task = make_operator_env("insert")
    td = env.reset()
    place_cube(env.base_env, 0, [0.0, 0.0, CUBE_HALF])
    for _ in range(40):                                   # servo the TCP onto the cube centre
        s = td["state"]
        goal = s["cube_pos"][:, 0] + torch.tensor([0.0, 0.0, 0.05 if (s["cube_pos"][:, 0, :2] - s["tcp_pos"][:, :2]).norm() > 0.004 else 0.0])
        td["action"] = torch.cat([((goal - s["tcp_pos"]) / 0.01).clamp(-1, 1), torch.ones(1, 1)], -1)
        td = env.step_mdp(env.step(td))
    assert "graspable(gripper,cube0)" in atoms(task, td)
    td = settle(env, td, steps=8, grip=-1.0)               # closing on the cube keeps it graspable
    assert {"graspable(gripper,cube0)", "onTable(cube0)"} <= atoms(task, td)
    assert "openGripper(gripper)" not in atoms(task, td)


def test_above_and_moving_from_their_thresholds(make_operator_env):
    from envs.grounding import state_variables
    env, task = make_operator_env("stack")
    s = env.reset()["state"].clone()
    s["cube_pos"][0, 0] = s["cube_pos"][0, 1] + torch.tensor([0.005, 0.0, 0.07])
    s["cube_linvel"][0, 0] = torch.tensor([0.1, 0.0, 0.0])
    v = state_variables(s)
    assert v["above"][0, 0, 1] and not v["above"][0, 1, 0]
    assert v["moving"][0, 0] and not v["moving"][0, 1]
    s["cube_acc"][0, 0] = torch.tensor([10.0, 0.0, 0.0])       # a jolt is not a carry
    assert not state_variables(s)["moving"][0, 0]


def on_cube1(td, dx: float = 0.002):
    """A copy of ``td`` with cube0 resting on cube1, ``dx`` off its centre: touching it, off the tray."""
    on = td.clone()
    on["state", "cube_pos"][0, 0] = on["state", "cube_pos"][0, 1] + torch.tensor([dx, 0.0, 2 * CUBE_HALF])
    on["state", "contact_cube_cube"][0, 0, 1] = on["state", "contact_cube_cube"][0, 1, 0] = True
    on["state", "contact_cube_tray"][0, 0] = False
    return on


def rewards(env, td, action, binding):
    fn = env.transform[1].reward_fn                                   # the env's CubeRewards
    td = td.clone()
    td["action"], td["binding"] = action, binding
    return fn(td, td)


def test_rewards_have_one_column_per_operator_and_the_right_signs(make_operator_env):
    env, task = make_operator_env("stack")
    td = env.reset()
    g, c0, c1 = (task.objects.index(o) for o in ("gripper", "cube0", "cube1"))
    bind = torch.tensor([[g, c0, c1]])
    still, k = torch.tensor([[0.0, 0.0, 0.0, 1.0]]), task.operators.index
    far, ok = rewards(env, td, still, bind)
    assert far.shape == ok.shape == (1, 7)
    s = td["state"]
    td["state", "tcp_pos"] = s["cube_pos"][:, 0].clone()             # TCP at the cube: reach succeeds
    near, ok = rewards(env, td, still, bind)
    assert near[0, k("reach")] > far[0, k("reach")] and ok[0, k("reach")]
    closing_near, _ = rewards(env, td, torch.tensor([[0.0, 0.0, 0.0, -1.0]]), bind)
    assert near[0, k("reach")] > closing_near[0, k("reach")]          # reach keeps the gripper open
    td["state", "cube_pos"][:, 0, 2] += 0.06                         # cube 6 cm up: lift succeeds
    up, ok = rewards(env, td, torch.tensor([[0.0, 0.0, 0.0, -1.0]]), bind)
    assert up[0, k("lift")] > near[0, k("lift")] and ok[0, k("lift")]
    opening, _ = rewards(env, td, still, bind)
    closing, _ = rewards(env, td, torch.tensor([[0.0, 0.0, 0.0, -1.0]]), bind)
    assert opening[0, k("open")] > closing[0, k("open")] and closing[0, k("close")] > opening[0, k("close")]
    unbound, ok = rewards(env, td, still, torch.tensor([[g, -1, -1]]))
    assert not ok.any()


def test_operator_features_are_the_same_whatever_operator_runs(make_operator_env):
    """Every head trains on every transition, so the input may depend on the binding only."""
    from envs.features import LEAD_SCALE, POSITION_SCALE, CubeOperatorObservation, head_inputs
    env, task = make_operator_env("stack")
    td = env.reset()
    features = CubeOperatorObservation(task, 2)
    g, c0, c1 = (task.objects.index(o) for o in ("gripper", "cube0", "cube1"))
    td["binding"] = torch.tensor([[g, c0, c1]])
    s = td["state"]
    goal = s["cube_pos"][0, 1] + torch.tensor([0.0, 0.0, 2 * CUBE_HALF]) - s["cube_pos"][0, 0]
    seen = []
    for name in task.operators:
        td["operator"] = torch.tensor([[task.operators.index(name)]])
        seen.append(features(td)[0])
    x = seen[0]
    assert all(torch.equal(x, y) for y in seen)
    assert torch.allclose(x[15:18], POSITION_SCALE * (s["cube_pos"][0, 0] - s["tcp_pos"][0]))   # cube - TCP
    assert torch.allclose(x[29:32], POSITION_SCALE * goal, atol=1e-6) and x[33] == 1               # the goal
    td["state", "target_pos"] = s["tcp_pos"] + torch.tensor([[0.01, 0.0, -0.005]])               # controller lead
    assert torch.allclose(features(td)[0, 6:9], LEAD_SCALE * torch.tensor([0.01, 0.0, -0.005]), atol=1e-5)
    reads = dict(zip(task.operators, head_inputs(task)[:, 29:34].all(-1).tolist()))
    assert reads == {"open": True, "close": False, "reach": False, "lift": False, "move": False,
                     "stack": True, "insert": True}


def test_scene_inputs_keep_their_meaning_when_a_cube_is_added(make_operator_env):
    """One set of heads runs on 2- and 3-cube worlds: the scene rows (nearest other things first,
    with a mask) read the same when a third cube stands far away, and shift down a row for one
    near the TCP; the bound cube and its target never appear among them."""
    from envs.features import OPERATOR_OBS_DIM, SCENE_OBJECT_DIM, CubeOperatorObservation
    _, stack = make_operator_env("stack")
    env3, tower = make_operator_env("tower3")
    td3 = env3.reset()
    g, c0, c1 = (tower.objects.index(o) for o in ("gripper", "cube0", "cube1"))
    td3["binding"] = torch.tensor([[g, c0, c1]])
    tcp = td3["state", "tcp_pos"][0]

    def world(third_xyz):
        """The 3-cube state with cube2 at ``third_xyz``, and the same state without cube2."""
        three = td3.clone()
        three["state", "cube_pos"][0, 2] = torch.tensor(third_xyz)
        two = three.clone()
        for key in ("cube_pos", "cube_quat", "cube_linvel", "cube_angvel"):
            two["state", key] = three["state", key][:, :2]
        two["binding"] = torch.tensor([[stack.objects.index(o) for o in ("gripper", "cube0", "cube1")]])
        return two, three

    M = 4
    rows = lambda x: x[0, OPERATOR_OBS_DIM:].reshape(M, SCENE_OBJECT_DIM)
    two_cubes, three_cubes = CubeOperatorObservation(stack, 2, M), CubeOperatorObservation(tower, 3, M)
    far = [0.12, 0.12, CUBE_HALF] if float(tcp[0]) < 0 else [-0.12, -0.12, CUBE_HALF]
    two, three = world(far)
    a, b = two_cubes(two), three_cubes(three)
    assert a.shape[-1] == b.shape[-1] == OPERATOR_OBS_DIM + M * SCENE_OBJECT_DIM
    assert torch.equal(a[0, :OPERATOR_OBS_DIM], b[0, :OPERATOR_OBS_DIM])
    ra, rb = rows(a), rows(b)
    assert ra[:, 6:].tolist() == [[1, 1], [1, 1], [0, 0], [0, 0]]          # the 2 slots (is-slot, present), then empty
    assert torch.allclose(ra[:2], rb[:2]) and rb[2, 6:].tolist() == [0, 1]     # cube2 after the nearer slots
    assert torch.allclose(rb[2, :3], 10 * (torch.tensor(far) - tcp), atol=1e-5)
    assert torch.allclose(rb[2, 3:6], 10 * (torch.tensor(far) - three["state", "cube_pos"][0, 0]), atol=1e-5)
    near = (tcp + torch.tensor([0.0, 0.0, -0.01])).tolist()
    two, three = world(near)
    ra, rb = rows(two_cubes(two)), rows(three_cubes(three))
    assert rb[0, 6:].tolist() == [0, 1] and torch.allclose(ra[:2], rb[1:3])  # the near cube first, the slots after
    assert torch.equal(CubeOperatorObservation(tower, 3)(three), three_cubes(three)[:, :OPERATOR_OBS_DIM])


def test_cube_orientation_input_is_the_same_whatever_face_is_up(make_operator_env):
    """A cube that rolled 90 degrees in the grasp is physically an upright cube; the heads must see
    it as one (the learned insert failed on 8 of 8 rolled cubes the scripted insert seated)."""
    import math
    from mani_skill.utils.geometry.rotation_conversions import quaternion_multiply
    from envs.features import CUBE_SYMMETRIES, CubeOperatorObservation, canonical_cube_quat
    q = torch.nn.functional.normalize(torch.randn(500, 4, generator=torch.Generator().manual_seed(0)), dim=-1)
    for sym in CUBE_SYMMETRIES:
        assert torch.allclose(canonical_cube_quat(quaternion_multiply(q, sym.expand_as(q))), canonical_cube_quat(q), atol=1e-5)

    env, task = make_operator_env("insert")
    features = CubeOperatorObservation(task, 1)
    g, c0 = task.objects.index("gripper"), task.objects.index("cube0")
    yaw = torch.tensor([math.cos(0.1), 0.0, 0.0, math.sin(0.1)])
    rolled = quaternion_multiply(yaw, torch.tensor([math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0]))
    seen = []
    for quat in (yaw, rolled):
        td = env.reset()
        place_cube(env.base_env, 0, [0.02, -0.03, CUBE_HALF], quat=quat.tolist())
        td = settle(env, td, steps=10)
        td["binding"] = torch.tensor([[g, c0, -1]])
        seen.append((td["state", "cube_quat"][0, 0], features(td)[0, 18:22]))
    (raw_up, up), (raw_rolled, rolled_in) = seen
    assert (raw_up - raw_rolled).abs().max() > 0.3            # the sim's quaternions differ ...
    assert torch.allclose(up, rolled_in, atol=2e-3)           # ... the heads' input does not
    assert torch.allclose(up, yaw, atol=2e-3)


def test_stack_reward_peaks_placed_and_released_not_hovering(make_operator_env):
    """Scripted STACK scored 7.6 per step holding the cube over its goal and 4.2 once placed and
    released with the arm withdrawn (Table III); rlops' e11 makes the placed state the optimum."""
    from envs.rewards import CubeRewards
    env, task = make_operator_env("stack")
    td = env.reset()
    g, c0, c1 = (task.objects.index(o) for o in ("gripper", "cube0", "cube1"))
    bind, k = torch.tensor([[g, c0, c1]]), task.operators.index("stack")
    s = td["state"]
    base = s["cube_pos"][0, 1].clone()
    hover = td.clone()                                   # held closed 8 mm above its rest, carried slowly
    hover["state", "cube_pos"][0, 0] = base + torch.tensor([0.0, 0.0, 2 * CUBE_HALF + 0.008])
    hover["state", "tcp_pos"][0] = hover["state", "cube_pos"][0, 0]
    hover["state", "cube_linvel"][0, 0] = torch.tensor([0.0, 0.0, -0.06])
    hover["state", "finger_open"][0] = torch.tensor([0.5, 0.5])
    hover["state", "contact_cube_finger"][0, 0] = True
    hover["action"], hover["binding"] = torch.tensor([[0.0, 0.0, -0.3, -1.0]]), bind
    placed = on_cube1(td)                                # on top, released, the arm 4 cm above it
    placed["state", "tcp_pos"][0] = placed["state", "cube_pos"][0, 0] + torch.tensor([0.0, 0.0, 0.04])
    placed["state", "finger_open"][0] = torch.tensor([1.0, 1.0])
    placed["action"], placed["binding"] = torch.tensor([[0.0, 0.0, 0.5, 1.0]]), bind
    for table, placing_wins in (("rlops", True), ("paper", False)):
        fn = CubeRewards(task, 2, table)
        (r_hover, ok_hover), (r_placed, ok_placed) = fn(hover, hover), fn(placed, placed)
        assert (r_placed[0, k] > r_hover[0, k]) == placing_wins, table
        assert ok_placed[0, k] and not ok_hover[0, k]
    touching = placed.clone()                            # a finger still on it: not the task's on_top
    touching["state", "contact_cube_finger"][0, 0, 0] = True
    assert not CubeRewards(task, 2)(touching, touching)[1][0, k]

    # touching down while still holding: rlops' e1 scores it 1 below hovering still, rlops_let_go not
    still = hover.clone()
    still["state", "cube_linvel"][0, 0] = 0.0
    still["action"] = torch.tensor([[0.0, 0.0, 0.0, -1.0]])
    held_on_base = on_cube1(still)
    held_on_base["state", "tcp_pos"][0] = held_on_base["state", "cube_pos"][0, 0]
    letting_go = held_on_base.clone()
    letting_go["action"] = torch.tensor([[0.0, 0.0, 0.0, 1.0]])
    score = lambda fn, td: fn(td, td)[0][0, k].item()
    rlops, let_go = CubeRewards(task, 2, "rlops"), CubeRewards(task, 2, "rlops_let_go")
    assert score(rlops, held_on_base) < score(rlops, still) - 0.8
    assert score(let_go, still) < score(let_go, held_on_base) < score(let_go, letting_go) - 0.9
    graded = CubeRewards(task, 2, "rlops_graded_let_go_toward")      # the same, in proportion to the command
    easing = held_on_base.clone()
    easing["action"] = torch.tensor([[0.0, 0.0, 0.0, -0.5]])
    assert score(graded, easing) - score(graded, held_on_base) == pytest.approx(0.25, abs=1e-4)
    assert score(graded, letting_go) - score(graded, held_on_base) == pytest.approx(1.0, abs=1e-4)
    assert score(graded, still) == pytest.approx(score(let_go, still), abs=1e-4)
    opening_over = still.clone()                     # 8 mm over its rest point, centred: it lands on the base
    opening_over["action"] = torch.tensor([[0.0, 0.0, 0.0, 1.0]])
    assert score(graded, opening_over) - score(graded, still) == pytest.approx(1.0, abs=1e-4)
    assert score(let_go, opening_over) == pytest.approx(score(let_go, still), abs=1e-4)
    high = opening_over.clone()                      # 2 cm over it: let go there, it may not land square
    high["state", "cube_pos"][0, 0, 2] += 0.012
    high["state", "tcp_pos"][0] = high["state", "cube_pos"][0, 0]
    closed_high = high.clone()
    closed_high["action"] = still["action"]
    assert score(graded, high) == pytest.approx(score(graded, closed_high), abs=1e-4)
    with pytest.raises(ValueError, match="env.rewards='table4' is unknown"):
        CubeRewards(task, 2, "table4")


def test_insert_let_go_pays_opening_only_where_letting_go_seats_the_cube(make_operator_env):
    """rlops_graded_let_go_toward_insert: insert scores (a_g + 1) / 2 held centred in its slot's throat,
    nothing for the same command above the throat or off centre; stack's reward is the table it extends."""
    from envs.grounding import rest_point
    from envs.rewards import CubeRewards
    env, task = make_operator_env("insert")
    td = env.reset()
    g, c0, s0 = (task.objects.index(o) for o in ("gripper", "cube0", "slot0"))
    k = task.operators.index("insert")
    seat = rest_point(td["state"], torch.tensor([1]))[0]                 # slot0 is thing 1 of a one-cube world
    held = td.clone()
    held["binding"] = torch.tensor([[g, c0, s0]])
    held["state", "contact_cube_finger"][0, 0] = True
    plain, insert_let_go = CubeRewards(task, 1, "rlops_graded_let_go_toward"), CubeRewards(task, 1, "rlops_graded_let_go_toward_insert")
    score = lambda fn, td: fn(td, td)[0][0, k].item()

    def at(offset, grip):
        out = held.clone()
        out["state", "cube_pos"][0, 0] = seat + torch.tensor(offset)
        out["state", "tcp_pos"][0] = out["state", "cube_pos"][0, 0]
        out["action"] = torch.tensor([[0.0, 0.0, 0.0, grip]])
        return out
    in_throat = [0.001, 0.0, 0.004]
    gain = lambda offset, grip: score(insert_let_go, at(offset, grip)) - score(plain, at(offset, grip))
    assert gain(in_throat, 1.0) == pytest.approx(1.0, abs=1e-4) and gain(in_throat, 0.0) == pytest.approx(0.5, abs=1e-4)
    assert gain(in_throat, -1.0) == pytest.approx(0.0, abs=1e-4)
    assert gain([0.001, 0.0, 0.015], 1.0) == pytest.approx(0.0, abs=1e-4)     # above the throat
    assert gain([0.006, 0.0, 0.004], 1.0) == pytest.approx(0.0, abs=1e-4)     # off the slot's centre
    other = [o for o in task.operators if o != "insert"]
    both = at(in_throat, 1.0)
    r_plain, r_let_go = plain(both, both)[0][0], insert_let_go(both, both)[0][0]
    assert torch.equal(r_plain[[task.operators.index(o) for o in other]], r_let_go[[task.operators.index(o) for o in other]])


@pytest.mark.parametrize("base", ["rlops", "rlops_graded_let_go_toward_centre"])
def test_withdraw_pays_stack_for_rising_clear_of_its_placed_cube(make_operator_env, base):
    """<base> with ``_withdraw`` (rlops_withdraw; stack_rl's table + _withdraw): placed and released, stack
    scores the TCP 3 cm over the cube's centre above the open fingers left around it (<base> the reverse:
    e3 and e4 pay nearness); unplaced, nothing changes."""
    from envs.rewards import SPARSE, WITHDRAWN, CubeRewards
    env, task = make_operator_env("stack")
    td = env.reset()
    g, c0, c1 = (task.objects.index(o) for o in ("gripper", "cube0", "cube1"))
    k = task.operators.index("stack")
    around = on_cube1(td)                                # on top, released, the open fingers at its sides
    around["state", "tcp_pos"][0] = around["state", "cube_pos"][0, 0]
    around["state", "finger_open"][0] = torch.tensor([1.0, 1.0])
    around["action"], around["binding"] = torch.tensor([[0.0, 0.0, 1.0, 1.0]]), torch.tensor([[g, c0, c1]])
    clear = around.clone()
    clear["state", "tcp_pos"][0, 2] += WITHDRAWN
    score = lambda fn, td: fn(td, td)[0][0, k].item()
    withdrawn = {"rlops": "rlops_withdraw", "rlops_graded_let_go_toward_centre": "rlops_graded_let_go_toward_centre_withdraw"}
    plain, withdraw = CubeRewards(task, 2, base), CubeRewards(task, 2, withdrawn[base])
    assert score(plain, around) > score(plain, clear)
    assert score(withdraw, clear) - score(withdraw, around) == pytest.approx(SPARSE, abs=1e-4)
    held = around.clone()                                # the same pose still gripped: not placed yet
    held["state", "contact_cube_finger"][0, 0] = True
    assert score(withdraw, held) == pytest.approx(score(plain, held), abs=1e-4)


@pytest.mark.parametrize("base", ["rlops_withdraw", "rlops_graded_let_go_toward"])
def test_centre_pays_stack_for_a_cube_centred_on_its_base(make_operator_env, base):
    """<base>_centre: a cube placed 2 mm off its base's centre scores stack about 2 per step more than
    one placed 13 mm off (the learned stack's offset on TOWER3, and stack_rl's on STACK); <base> tells
    them apart by e10 alone."""
    from envs.rewards import CubeRewards
    env, task = make_operator_env("stack")
    td = env.reset()
    g, c0, c1 = (task.objects.index(o) for o in ("gripper", "cube0", "cube1"))
    k = task.operators.index("stack")

    def placed(offset):
        p = on_cube1(td, offset)
        p["state", "tcp_pos"][0] = p["state", "cube_pos"][0, 0] + torch.tensor([0.0, 0.0, 0.03])
        p["action"], p["binding"] = torch.tensor([[0.0, 0.0, 0.0, 1.0]]), torch.tensor([[g, c0, c1]])
        return p
    score = lambda fn, td: fn(td, td)[0][0, k].item()
    plain, centre = CubeRewards(task, 2, base), CubeRewards(task, 2, f"{base}_centre")
    assert score(plain, placed(0.002)) - score(plain, placed(0.013)) < 0.2
    assert score(centre, placed(0.002)) - score(centre, placed(0.013)) > 1.8


def test_every_operator_pays_for_a_placement_it_undoes_but_its_own_cube(make_operator_env):
    """undo_penalty: cube0 came off cube1 in the step; each operator bound to cube1 loses it, one bound
    to cube0 (whose placement it is working on) does not, and without the penalty nobody does."""
    from envs.rewards import CubeRewards
    env, task = make_operator_env("stack")
    td = settle(env, env.reset(), steps=2)
    g, c0, c1 = (task.objects.index(o) for o in ("gripper", "cube0", "cube1"))
    stacked = on_cube1(td)
    stacked["action"] = torch.tensor([[0.0, 0.0, 0.0, 1.0]])
    knocked = td.clone()                                       # the next state: both cubes on the tray
    for block, penalised in ((c1, True), (c0, False)):
        stacked["binding"] = torch.tensor([[g, block, -1]])
        plain, undo = CubeRewards(task, 2, "rlops")(stacked, knocked)[0], CubeRewards(task, 2, "rlops", 5.0)(stacked, knocked)[0]
        assert torch.allclose(plain - undo, torch.full_like(plain, 5.0 if penalised else 0.0)), block
    kept = CubeRewards(task, 2, "rlops", 5.0)(stacked, stacked)[0]     # still stacked: nothing undone
    assert torch.allclose(kept, CubeRewards(task, 2, "rlops")(stacked, stacked)[0])


def test_toward_scores_the_cubes_approach_to_its_goal_not_its_speed(make_operator_env):
    """rlops_toward: stack scores TOWARD per metre its cube came closer to its goal in the step
    (e12) instead of e8's speed in any direction; insert adds e12; the other operators are unchanged."""
    from envs.rewards import TOWARD, CubeRewards
    env, task = make_operator_env("stack")
    td = env.reset()
    g, c0, c1 = (task.objects.index(o) for o in ("gripper", "cube0", "cube1"))
    td["binding"], td["action"] = torch.tensor([[g, c0, c1]]), torch.tensor([[1.0, 0.0, 0.0, -1.0]])
    goal = td["state", "cube_pos"][0, 1] + torch.tensor([0.0, 0.0, 2 * CUBE_HALF])
    before = td.clone()
    before["state", "cube_pos"][0, 0] = goal + torch.tensor([-0.10, 0.0, 0.02])
    before["state", "tcp_pos"][0] = before["state", "cube_pos"][0, 0]
    before["state", "cube_linvel"][0, 0] = torch.tensor([0.2, 0.0, 0.0])        # e8: 5 x 0.2 m/s
    closer, farther = before.clone(), before.clone()
    closer["state", "cube_pos"][0, 0] += torch.tensor([0.01, 0.0, 0.0])
    farther["state", "cube_pos"][0, 0] -= torch.tensor([0.01, 0.0, 0.0])
    plain, toward = CubeRewards(task, 2, "rlops"), CubeRewards(task, 2, "rlops_toward")
    k = [task.operators.index(o) for o in ("stack", "reach", "move")]
    for nxt in (closer, farther):
        gain = (before["state", "cube_pos"][0, 0] - goal).norm() - (nxt["state", "cube_pos"][0, 0] - goal).norm()
        diff = toward(before, nxt)[0][0, k] - plain(before, nxt)[0][0, k]
        assert torch.allclose(diff, torch.tensor([TOWARD * gain - 1.0, 0.0, 0.0]), atol=1e-4), diff
    assert toward(before, closer)[0][0, k[0]] - toward(before, farther)[0][0, k[0]] > 1.5


def test_the_withdraw_variants_change_only_the_operators_they_name():
    """``rlops_..._stack_withdraw`` swaps e3/e4 for e13 in stack alone (insert keeps stack_rl's terms);
    ``rlops_..._withdraw_insert`` withdraws both and adds the graded let-go to insert; ``..._withdraw_reach_grasp``
    withdraws both and adds e16 to reach alone; ``..._withdraw_slot_centre`` adds e14 to insert alone, and its
    ``_reach_grasp`` e16 to reach on top."""
    from envs.rewards import REWARDS, STACK_RL
    base, both = STACK_RL, REWARDS["rlops_graded_let_go_toward_centre_withdraw"]
    stack_only = REWARDS["rlops_graded_let_go_toward_centre_stack_withdraw"]
    assert stack_only["stack"] == both["stack"] != base["stack"] and stack_only["insert"] == base["insert"]
    insert_let_go = REWARDS["rlops_graded_let_go_toward_centre_withdraw_insert"]
    assert insert_let_go["insert"] == (*both["insert"], "e1_graded_let_go") and insert_let_go["stack"] == both["stack"]
    assert {o: t for o, t in stack_only.items() if o not in ("stack", "insert")} == \
           {o: t for o, t in base.items() if o not in ("stack", "insert")}
    reach_grasp = REWARDS["rlops_graded_let_go_toward_centre_withdraw_reach_grasp"]
    assert reach_grasp == {**both, "reach": (*both["reach"], "e16")}
    slot_centre = REWARDS["rlops_graded_let_go_toward_centre_withdraw_slot_centre"]
    assert slot_centre == {**both, "insert": (*both["insert"], "e14")}
    assert REWARDS["rlops_graded_let_go_toward_centre_withdraw_slot_centre_reach_grasp"] == \
           {**slot_centre, "reach": (*slot_centre["reach"], "e16")}


def test_slot_centre_pays_insert_for_a_cube_centred_over_its_slot(make_operator_env):
    """``..._withdraw_slot_centre``: insert scores 2 x SPARSE for its cube at its slot's centre, about 1.5 more
    2 mm off it than 9 mm off (on the rim); the other operators' rewards are the withdraw table's."""
    from envs.grounding import rest_point
    from envs.rewards import SPARSE, CubeRewards
    env, task = make_operator_env("insert")
    td = env.reset()
    g, c0, s0 = (task.objects.index(o) for o in ("gripper", "cube0", "slot0"))
    k = task.operators.index("insert")
    seat = rest_point(td["state"], torch.tensor([1]))[0]                 # slot0 is thing 1 of a one-cube world
    td["binding"], td["action"] = torch.tensor([[g, c0, s0]]), torch.tensor([[0.0, 0.0, 0.0, -1.0]])
    td["state", "contact_cube_finger"][0, 0] = True
    plain = CubeRewards(task, 1, "rlops_graded_let_go_toward_centre_withdraw")
    centre = CubeRewards(task, 1, "rlops_graded_let_go_toward_centre_withdraw_slot_centre")

    def gain(dx: float):
        out = td.clone()
        out["state", "cube_pos"][0, 0] = seat + torch.tensor([dx, 0.0, 0.02])      # held 2 cm over the seat
        out["state", "tcp_pos"][0] = out["state", "cube_pos"][0, 0]
        r_plain, r_centre = plain(out, out)[0][0], centre(out, out)[0][0]
        others = [i for i in range(len(task.operators)) if i != k]
        assert torch.equal(r_plain[others], r_centre[others])
        return (r_centre[k] - r_plain[k]).item()
    assert gain(0.0) == pytest.approx(2 * SPARSE, abs=1e-4)
    assert gain(0.002) - gain(0.009) > 1.4


def test_reach_from_above_costs_reach_a_low_tcp_away_from_its_cube(make_operator_env):
    """``..._reach_above``: reach loses SPARSE for a TCP at its cube's height 10 cm away, half that at half the
    hover height, nothing at REACH_HOVER over it; a quarter at the cube's height 5 cm away (the floor's ramp),
    nothing at it within REACH_FREE; no other operator's reward changes."""
    from envs.rewards import REACH_FREE, REACH_HOVER, SPARSE, CubeRewards
    env, task = make_operator_env("stack")
    td = env.reset()
    g, c0, c1 = (task.objects.index(o) for o in ("gripper", "cube0", "cube1"))
    k = task.operators.index("reach")
    td["binding"], td["action"] = torch.tensor([[g, c0, c1]]), torch.tensor([[0.0, 0.0, -1.0, 1.0]])
    cube = td["state", "cube_pos"][0, 0]

    def at(dx: float, dz: float):
        p = td.clone()
        p["state", "tcp_pos"][0] = cube + torch.tensor([dx, 0.0, dz])
        return p
    plain = CubeRewards(task, 2, "rlops_graded_let_go_toward_centre_withdraw")
    above = CubeRewards(task, 2, "rlops_graded_let_go_toward_centre_withdraw_reach_above")
    cost = lambda p: (plain(p, p)[0] - above(p, p)[0])[0]
    others = [i for i in range(len(task.operators)) if i != k]
    for p, expected in ((at(0.10, 0.0), SPARSE), (at(0.10, REACH_HOVER / 2), SPARSE / 2), (at(0.10, REACH_HOVER), 0.0),
                        (at(1.25 * REACH_FREE, 0.0), SPARSE / 4), (at(REACH_FREE - 0.005, 0.0), 0.0), (at(0.0, 0.0), 0.0)):
        assert cost(p)[k].item() == pytest.approx(expected, abs=1e-4)
        assert torch.allclose(cost(p)[others], torch.zeros(len(others)))


def test_reach_grasp_pays_reach_where_its_cube_is_graspable(make_operator_env):
    """``..._reach_grasp``: reach gains SPARSE with the TCP 5 mm from its cube and the fingers apart (the planner's
    graspable), nothing at 15 mm (inside Table III's 2 cm success) or with a finger under GRASP_MIN_OPENING;
    no other operator's reward changes."""
    from envs.constants import GRASP_MIN_OPENING
    from envs.rewards import SPARSE, CubeRewards
    env, task = make_operator_env("stack")
    td = env.reset()
    g, c0, c1 = (task.objects.index(o) for o in ("gripper", "cube0", "cube1"))
    k = task.operators.index("reach")
    td["binding"], td["action"] = torch.tensor([[g, c0, c1]]), torch.tensor([[0.0, 0.0, 0.0, 1.0]])
    cube = td["state", "cube_pos"][0, 0]

    def at(dx: float, fingers: float):
        p = td.clone()
        p["state", "tcp_pos"][0] = cube + torch.tensor([dx, 0.0, 0.0])
        p["state", "finger_open"][0] = torch.tensor([1.0, fingers])
        return p
    plain = CubeRewards(task, 2, "rlops_graded_let_go_toward_centre")
    grasp = CubeRewards(task, 2, "rlops_graded_let_go_toward_centre_reach_grasp")
    gain = lambda p: (grasp(p, p)[0] - plain(p, p)[0])[0]
    others = [i for i in range(len(task.operators)) if i != k]
    for p, expected in ((at(0.005, 1.0), SPARSE), (at(0.015, 1.0), 0.0), (at(0.005, GRASP_MIN_OPENING - 0.05), 0.0)):
        assert gain(p)[k].item() == pytest.approx(expected, abs=1e-5)
        assert torch.allclose(gain(p)[others], torch.zeros(len(others)))
