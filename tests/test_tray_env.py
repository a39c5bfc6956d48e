"""The tray world on the real ManiSkill simulator, through the TorchRL adapter."""
import math

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from conftest import place_cube
from envs.maniskill_env import ManiSkillEnv
from envs.tray import CUBE_HALF, SLOT_CENTRES, SLOT_DEPTH, TRAY_HALF, WORKSPACE_HIGH, WORKSPACE_LOW

TOL = 0.001  # m: numerical slack on the workspace box


@pytest.fixture(scope="module")
def env2():
    env = ManiSkillEnv("stack", num_envs=2, seed=0)
    yield env
    env.close()


def zero_action(env, grip=1.0):
    a = torch.zeros(*env.batch_size, 4)
    a[:, 3] = grip
    return a


def step(env, td, action):
    td["action"] = action
    return env.step(td)["next"]


def test_specs(env2):
    check_env_specs(env2)
    td = env2.reset()
    assert td["observation"].shape == (2, 37)
    assert td["state", "cube_pos"].shape == (2, 2, 3)
    assert td["state", "contact_cube_cube"].dtype == torch.bool


def test_partial_reset_leaves_other_envs_alone(env2):
    td = env2.reset()
    for _ in range(5):
        td = step(env2, td, torch.rand(2, 4) * 2 - 1)
    before = td["state", "tcp_pos"].clone()
    cubes_before = td["state", "cube_pos"].clone()
    out = env2.reset(td.set("_reset", torch.tensor([[False], [True]])))
    assert torch.equal(out["state", "tcp_pos"][0], before[0])
    assert torch.equal(out["state", "cube_pos"][0], cubes_before[0])
    assert not torch.equal(out["state", "cube_pos"][1], cubes_before[1])
    assert env2._steps.tolist() == [5, 0]


def test_seeding_reproduces_initial_states():
    states = []
    for seed in (7, 7, 8):
        env = ManiSkillEnv("stack", num_envs=1)
        env.set_seed(seed)
        states.append(env.reset()["state"].clone())
        env.close()
    assert torch.allclose(states[0]["cube_pos"], states[1]["cube_pos"])
    assert torch.allclose(states[0]["tcp_pos"], states[1]["tcp_pos"])
    assert not torch.allclose(states[0]["cube_pos"], states[2]["cube_pos"])


def test_start_state_matches_the_paper():
    env = ManiSkillEnv("tower3", num_envs=1, seed=3)
    for _ in range(5):
        s = env.reset()["state"]
        assert 0.05 - TOL <= float(s["tcp_pos"][0, 2]) <= 0.145 + TOL
        assert (s["finger_open"] > 0.95).all()
        xy = s["cube_pos"][0, :, :2]
        gaps = (xy[:, None] - xy[None]).norm(dim=-1) + torch.eye(3)
        assert gaps.min() > 0.08
        slots = torch.tensor(SLOT_CENTRES, dtype=torch.float32)
        assert (xy[:, None] - slots[None]).norm(dim=-1).min() > 0.05
    env.close()


def test_workspace_clamp_under_random_actions(env2):
    lo, hi = torch.tensor(WORKSPACE_LOW), torch.tensor(WORKSPACE_HIGH)
    td = env2.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(500):
        td = step(env2, td, torch.rand(2, 4, generator=gen) * 2 - 1)
        tcp = td["state", "tcp_pos"]
        assert (tcp >= lo - TOL).all() and (tcp <= hi + TOL).all(), tcp


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_workspace_faces_are_reached(axis):
    """From the box centre (over an empty tray floor) full speed along one axis ends at the face."""
    env = ManiSkillEnv("insert", num_envs=1, seed=1)
    lo, hi = WORKSPACE_LOW[axis], WORKSPACE_HIGH[axis]
    centre = torch.tensor([[0.0, 0.0, 0.15]])
    for direction, face in ((-1.0, lo), (1.0, hi)):
        td = env.reset()
        place_cube(env, 0, [0.0, 0.12, CUBE_HALF])           # out of the way of the fingers
        for _ in range(40):
            a = zero_action(env)
            a[:, :3] = ((centre - td["state", "tcp_pos"]) / 0.01).clamp(-1, 1)
            td = step(env, td, a)
        a = zero_action(env)
        a[:, axis] = direction
        for _ in range(40):
            td = step(env, td, a)
        assert abs(float(td["state", "tcp_pos"][0, axis]) - face) < 0.006, (axis, direction)
    env.close()


def test_cubes_stay_in_the_tray_under_random_actions():
    env = ManiSkillEnv("tower3", num_envs=1, seed=2)
    td = env.reset()
    gen = torch.Generator().manual_seed(1)
    for _ in range(400):
        td = step(env, td, torch.rand(1, 4, generator=gen) * 2 - 1)
    pos = td["state", "cube_pos"][0]
    assert (pos[:, :2].abs() < TRAY_HALF + 0.02).all(), pos
    assert (pos[:, 2] > -SLOT_DEPTH).all(), pos
    env.close()


@pytest.mark.parametrize("slot", [0, 1])
def test_cube_dropped_over_a_slot_settles_in_it(slot):
    env = ManiSkillEnv("insert2", num_envs=1, seed=0)
    td = env.reset()
    x, y = SLOT_CENTRES[slot]
    place_cube(env, 0, [x, y, CUBE_HALF + 0.01], yaw=math.radians(0.5))
    for _ in range(30):
        td = step(env, td, zero_action(env))
    assert bool(td["state", "cube_seated"][0, 0, slot]), td["state", "cube_pos"]
    env.close()


def test_cube_resting_on_the_lead_in_is_not_seated():
    """A cube hanging on the chamfer is below the tray top but must not count as inserted."""
    env = ManiSkillEnv("insert", num_envs=1, seed=0)
    td = env.reset()
    x, y = SLOT_CENTRES[0]
    place_cube(env, 0, [x + 0.016, y, CUBE_HALF])          # one edge over the mouth: it tips in
    for _ in range(30):
        td = step(env, td, zero_action(env))
    s = td["state"]
    assert float(s["cube_pos"][0, 0, 2]) - CUBE_HALF < 0.0          # below the tray top ...
    assert not bool(s["cube_seated"][0, 0, 0])                        # ... yet not seated
    env.close()


def test_lean_controller_solves_the_same_ik_as_the_stock_one():
    """Same target pose, same joint targets: the lean path only skips torch pose algebra."""
    from mani_skill.utils.structs import Pose
    env = ManiSkillEnv("stack", num_envs=1, seed=0)
    env.reset()
    arm = env._sims[0].arm
    gen = torch.Generator().manual_seed(0)
    for _ in range(5):
        target = torch.tensor([[0.0, 0.0, 0.1]]) + (torch.rand(1, 3, generator=gen) - 0.5) * 0.1
        arm._target = target.clone()
        arm.set_action(torch.zeros(1, 3))
        lean = arm._target_qpos.clone()
        base = arm.root_link.pose
        stock = arm.kinematics.compute_ik(
            pose=base.inv() * Pose.create_from_pq(arm._target, torch.tensor([[0.0, 1.0, 0.0, 0.0]])),
            q0=arm.articulation.get_qpos())
        assert torch.allclose(lean, stock, atol=1e-5)
    env.close()


@pytest.mark.parametrize("kwargs, message", [
    (dict(task="pyramid"), "unknown task 'pyramid'"),
    (dict(task="stack", num_cubes=0), "num_cubes=0 is out of range"),
    (dict(task="stack", num_cubes=4), "num_cubes=4 is out of range"),
    (dict(task="tower3", num_cubes=2), "needs at least 3 cubes"),
    (dict(task="stack", episode_steps=-5), "episode_steps must be positive"),
    (dict(task="stack", backend="tpu"), "backend must be 'cpu' or 'gpu'"),
    (dict(task="stack", num_envs=0), "num_envs must be >= 1"),
])
def test_bad_config_values_are_refused_clearly(kwargs, message):
    """Each names the problem and the fix; nothing is built."""
    with pytest.raises(ValueError, match=message):
        ManiSkillEnv(**kwargs)


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the CPU-only machine's message")
def test_gpu_backend_without_cuda_says_so():
    with pytest.raises(ValueError, match="needs a CUDA GPU"):
        ManiSkillEnv("stack", backend="gpu")


def test_missing_cuda_render_device_is_reported_once():
    import subprocess
    import sys
    code = "from envs.maniskill_env import ManiSkillEnv\nfor n in (2, 1): ManiSkillEnv(num_envs=n).close()"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stderr.count("CUDA device was not found") == 1


def test_a_cube_is_seated_on_any_face():
    """A cube that rolled 90 degrees in the grasp sits flat in the slot like an upright one; the
    seating test once read only the cube's own z axis and called it tilted by 90 degrees."""
    import math
    from envs.tray import CUBE_HALF, seated
    slot = torch.tensor([[[0.075, 0.0, -0.01]]])
    at = slot + torch.tensor([0.0005, 0.0, CUBE_HALF])

    def state(angle_deg, axis):
        h = math.radians(angle_deg) / 2
        q = torch.tensor([math.cos(h), *(math.sin(h) * torch.tensor(axis, dtype=torch.float32)).tolist()])
        return {"cube_pos": at, "cube_quat": q.view(1, 1, 4), "slot_pos": slot,
                "contact_cube_finger": torch.zeros(1, 1, 2, dtype=torch.bool)}

    assert seated(state(0, [1, 0, 0]))[0, 0, 0]
    assert seated(state(90, [1, 0, 0]))[0, 0, 0] and seated(state(-90, [0, 1, 0]))[0, 0, 0]
    assert seated(state(90, [0, 0, 1]))[0, 0, 0]                       # yaw by a quarter turn
    assert not seated(state(10, [1, 0, 0]))[0, 0, 0]                   # tilted on the lead-in
    assert not seated(state(80, [0, 1, 0]))[0, 0, 0]


def test_a_physics_blow_up_truncates_that_env_only(env2):
    td = env2.reset()
    td = step(env2, td, zero_action(env2))
    assert not td["physics_blowup"].any()
    env2._sims[1].cubes[0].set_linear_velocity(torch.tensor([[0.0, 0.0, 40.0]]))     # flung out of the tray
    td = step(env2, td, zero_action(env2))
    assert td["physics_blowup"].squeeze(-1).tolist() == [False, True]
    assert td["truncated"].squeeze(-1).tolist() == [False, True] and not td["terminated"].any()
    assert torch.isfinite(td["observation"]).all()
    out = env2.reset(td.set("_reset", td["done"].clone()))
    assert not out["physics_blowup"].any() and out["state", "cube_pos"][1, 0, 2] < 0.1


def test_non_finite_simulator_values_are_zeroed_and_cut_that_env_only(env2, monkeypatch):
    """A simulator that returns NaN and inf (not only a fast cube) is caught as a blow-up, and its
    values are zeroed before they reach an observation, a state or a buffer."""
    td = env2.reset()
    read_state, read_obs = env2._read_state, env2._observation

    def poisoned_state():
        s = read_state()
        s["cube_pos"][1, 0] = float("nan")
        s["cube_linvel"][1, 0] = float("inf")
        return s

    def poisoned_obs():
        obs = read_obs()
        obs[1, 0] = float("nan")
        return obs

    monkeypatch.setattr(env2, "_read_state", poisoned_state)
    monkeypatch.setattr(env2, "_observation", poisoned_obs)
    out = step(env2, td, zero_action(env2))
    assert out["physics_blowup"].squeeze(-1).tolist() == [False, True]
    assert torch.isfinite(out["observation"]).all()
    assert all(torch.isfinite(v).all() for v in out["state"].values(True, True) if v.is_floating_point())
    assert out["state", "cube_pos"][1, 0].tolist() == [0.0, 0.0, 0.0]
    assert torch.equal(out["state", "cube_pos"][0], read_state()["cube_pos"][0])     # the other env is untouched
