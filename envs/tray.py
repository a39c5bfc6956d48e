"""The paper's tray world as ManiSkill 3 tasks: a Panda over a 30 x 30 cm tray with sloped rims,
two chamfered 4.1 cm slots and 1 to 3 cubes of 4 cm.

World frame: the tray floor's top surface is z = 0 and its centre the origin, so heights above
the tray floor are plain z values. The slots lie on the x axis, 15 cm apart.

Per step the task computes one dict of named physical quantities (``self.physical_state``):
positions, velocities, accelerations, pairwise contacts. Observations, the task's own success and
(in rlops) grounding and rewards all read it, so nothing is computed twice. On the CPU backend it
reads SAPIEN objects directly (ManiSkill's batched pose wrappers cost more than the physics);
on the GPU backend it uses ManiSkill's batched accessors.
"""
from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import sapien
import torch

from mani_skill.agents.registration import register_agent
from mani_skill.agents.robots import Panda
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.building.ground import build_ground
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs import Pose
from mani_skill.utils.structs.types import SimConfig

from envs import constants as C
from envs.controller import TOP_DOWN_QUAT, ClampedEEPosControllerConfig, LeanGripperControllerConfig

# ---- geometry (metres) -------------------------------------------------------------------------
CUBE_HALF = 0.02
CUBE_MASS = 0.1
CUBE_FRICTION = 0.7
TRAY_HALF = 0.15                      # 30 x 30 cm floor
FLOOR_THICKNESS = 0.02
RIM_WIDTH, RIM_ANGLE = 0.06, math.radians(45)
SLOT_HALF = 0.0205                    # 4.1 cm throat
SLOT_DEPTH = 0.01
CHAMFER = 0.004                       # 4 mm x 45 deg lead-in: mouth 4.9 cm
SLOT_FRICTION = 0.1                   # smooth slot lining (bevels and throat walls)
FINGER_FRICTION = 0.2                 # stock Panda: 2.0; lower lets a grasp square the cube to the fingers
SLOT_CENTRES = ((-0.075, 0.0), (0.075, 0.0))
ROBOT_BASE = (-0.45, 0.0, 0.0)

# TCP workspace box (world frame): the tray floor's footprint, from just above the floor to 30 cm.
WORKSPACE_LOW = (-TRAY_HALF, -TRAY_HALF, 0.009)
WORKSPACE_HIGH = (TRAY_HALF, TRAY_HALF, 0.30)
EE_STEP = 0.01                         # m of target motion per step at |a| = 1
EE_START_HEIGHT = (0.05, 0.145)

# Cube placement: inside reach of an open gripper that must not touch the rims, off the slot mouths,
# and far enough apart that the open fingers fit between cubes.
SPAWN_LOW, SPAWN_HIGH = (-0.115, -0.09), (0.115, 0.09)
SPAWN_SLOT_CLEARANCE = 0.06
SPAWN_MIN_SEPARATION = 0.085

CONTACT_FORCE = 1e-3                   # N: any touching pair

# goal -> (cubes it needs, its episode steps, the towers built at reset as (upper, lower) cube pairs).
# The last two serve a mix of training tasks (issue 22): stack onto a raised base, and a placement
# that follows a stack, so the operators meet a tower beside the cube they work on.
# Two more are goals no training task contains (issue 41), for zero-shot composition: a stack beside a
# filled slot (insert_stack), and a stack onto a cube seated in a slot, a base 1 cm lower than any on the tray.
GOALS = {"stack": (2, 360, ()), "insert": (1, 360, ()), "tower3": (3, 630, ()), "insert2": (2, 630, ()),
         "stack_raised": (3, 360, ((1, 2),)), "stack_insert": (3, 630, ()),
         "insert_stack": (3, 630, ()), "stack_on_seated": (2, 630, ())}
TOWER_GAP = 0.0005      # m: an upper cube built at reset starts this far above its base, and settles on it
TOWER_CLEARANCE = (0.08, 0.02)   # m: a TCP start this close to a tower in xy starts this far above its top


class PandaTray(Panda):
    """Panda with the workspace-clamped EE controller ``pd_ee_clamped_pos``."""

    uid = "panda_tray"
    urdf_config = dict(
        _materials=dict(gripper=dict(static_friction=FINGER_FRICTION, dynamic_friction=FINGER_FRICTION,
                                     restitution=0.0)),
        link={f"panda_{side}finger": dict(material="gripper", patch_radius=0.1, min_patch_radius=0.1)
              for side in ("left", "right")})

    @property
    def _controller_configs(self):
        configs = super()._controller_configs
        arm = ClampedEEPosControllerConfig(
            joint_names=self.arm_joint_names, pos_lower=-EE_STEP, pos_upper=EE_STEP,
            stiffness=self.arm_stiffness, damping=self.arm_damping,
            force_limit=self.arm_force_limit, ee_link=self.ee_link_name, urdf_path=self.urdf_path)
        stock = configs["pd_joint_pos"]["gripper"]
        gripper = LeanGripperControllerConfig(**{f.name: getattr(stock, f.name) for f in fields(stock)})
        configs["pd_ee_clamped_pos"] = dict(arm=arm, gripper=gripper)
        return configs


register_agent()(PandaTray)


def _floor_boxes(hole_half: float, z_lo: float, z_hi: float):
    """Boxes (centre, half sizes) tiling the floor square minus two square holes on the x axis."""
    z, hz = (z_lo + z_hi) / 2, (z_hi - z_lo) / 2
    H, h = TRAY_HALF, hole_half
    boxes = [((0, (H + h) / 2, z), (H, (H - h) / 2, hz)),        # strip y > hole
             ((0, -(H + h) / 2, z), (H, (H - h) / 2, hz))]       # strip y < hole
    edges = [-H] + [e for cx, _ in SLOT_CENTRES for e in (cx - h, cx + h)] + [H]
    for x0, x1 in zip(edges[0::2], edges[1::2]):                # segments between the holes
        boxes.append((((x0 + x1) / 2, 0, z), ((x1 - x0) / 2, h, hz)))
    return boxes


class TrayCubesEnv(BaseEnv):
    """Panda, tray with two slots, ``num_cubes`` cubes; ``goal`` names the task's success test.

    Randomisation: cube xy (rejection-sampled off the slots and apart), cube yaw within
    +-``yaw_range_deg``, TCP start xy in the workspace and height 5 to 14.5 cm, gripper open. A
    goal's towers (``GOALS``) start built: the upper cube on its base, aligned with it.
    """

    SUPPORTED_ROBOTS = ["panda_tray"]
    SUPPORTED_REWARD_MODES = ["sparse", "none"]

    def __init__(self, *args, goal="stack", num_cubes=2, yaw_range_deg=15.0, robot_uids="panda_tray",
                 control_mode="pd_ee_clamped_pos", **kwargs):
        if goal not in GOALS:
            raise ValueError(f"unknown goal {goal!r}; known goals: {', '.join(GOALS)}")
        need, _, self.towers = GOALS[goal]
        if not 1 <= int(num_cubes) <= 3:
            raise ValueError(f"num_cubes={num_cubes} is out of range: the tray holds 1 to 3 cubes")
        if num_cubes < need:
            raise ValueError(f"goal {goal!r} needs at least {need} cubes, got num_cubes={num_cubes}")
        if not 0 <= yaw_range_deg <= 180:
            raise ValueError(f"yaw_range_deg={yaw_range_deg} must lie in [0, 180]")
        self.goal, self.num_cubes, self.yaw_range = goal, int(num_cubes), math.radians(yaw_range_deg)
        self.physical_state: dict[str, torch.Tensor] = {}
        super().__init__(*args, robot_uids=robot_uids, control_mode=control_mode, **kwargs)

    # ---- scene -------------------------------------------------------------------------------
    @property
    def _default_sim_config(self):
        return SimConfig(sim_freq=100, control_freq=20)

    @property
    def _default_sensor_configs(self):
        return []

    @property
    def _default_human_render_camera_configs(self):
        pose = sapien_utils.look_at([0.45, 0.45, 0.45], [0.0, 0.0, 0.02])
        return CameraConfig("render_camera", pose, 384, 384, 1.0, 0.01, 10, shader_pack="minimal")

    def _load_agent(self, options: dict):
        super()._load_agent(options, sapien.Pose(p=ROBOT_BASE))
        self.arm = self.agent.controller.controllers["arm"]
        self.arm.set_workspace(WORKSPACE_LOW, WORKSPACE_HIGH)

    def _load_scene(self, options: dict):
        build_ground(self.scene, altitude=-FLOOR_THICKNESS)
        self.tray = self._build_tray()
        colours = ([0.85, 0.15, 0.1, 1], [0.1, 0.6, 0.2, 1], [0.15, 0.3, 0.85, 1])
        mat = sapien.pysapien.physx.PhysxMaterial(CUBE_FRICTION, CUBE_FRICTION, 0.0)
        density = CUBE_MASS / (2 * CUBE_HALF) ** 3
        self.cubes = []
        for i in range(self.num_cubes):
            b = self.scene.create_actor_builder()
            b.add_box_collision(half_size=[CUBE_HALF] * 3, material=mat, density=density)
            b.add_box_visual(half_size=[CUBE_HALF] * 3,
                             material=sapien.render.RenderMaterial(base_color=colours[i]))
            b.initial_pose = sapien.Pose(p=[0.3 * i, 0.5, CUBE_HALF])
            self.cubes.append(b.build(name=f"cube{i}"))
        self.slot_pos = torch.tensor([[x, y, -SLOT_DEPTH] for x, y in SLOT_CENTRES],
                                     dtype=torch.float32, device=self.device)

    def _build_tray(self):
        b = self.scene.create_actor_builder()
        wood = sapien.render.RenderMaterial(base_color=[0.55, 0.42, 0.3, 1])
        slot_floor = sapien.render.RenderMaterial(base_color=[0.9, 0.85, 0.7, 1])

        lining = sapien.pysapien.physx.PhysxMaterial(SLOT_FRICTION, SLOT_FRICTION, 0.0)

        def box(centre, half, q=(1, 0, 0, 0), mat=wood, physx_mat=None):
            pose = sapien.Pose(p=centre, q=q)
            b.add_box_collision(pose=pose, half_size=half, material=physx_mat)
            b.add_box_visual(pose=pose, half_size=half, material=mat)

        H, d, c = TRAY_HALF, SLOT_DEPTH, CHAMFER
        box((0, 0, -(FLOOR_THICKNESS + d) / 2), (H, H, (FLOOR_THICKNESS - d) / 2), mat=slot_floor)
        for centre, half in _floor_boxes(SLOT_HALF, -d, -c):
            box(centre, half, physx_mat=lining)
        for centre, half in _floor_boxes(SLOT_HALF + c, -c, 0):
            box(centre, half)
        # 45-degree bevels: each box's top face is the plane from the throat edge (depth c) to the mouth edge.
        t, s = 0.004, c * math.sqrt(2) / 2
        r = math.sqrt(0.5)
        for cx, cy in SLOT_CENTRES:
            m, off = SLOT_HALF + c / 2, t / 2 * r     # mid-slope distance, half-thickness offset along normal
            for sign in (1, -1):
                qy = (math.cos(-sign * math.pi / 8), 0, math.sin(-sign * math.pi / 8), 0)
                box((cx + sign * (m + off), cy, -c / 2 - off), (s, SLOT_HALF + c, t / 2), qy, physx_mat=lining)
                qx = (math.cos(sign * math.pi / 8), math.sin(sign * math.pi / 8), 0, 0)
                box((cx, cy + sign * (m + off), -c / 2 - off), (SLOT_HALF + c, s, t / 2), qx, physx_mat=lining)
        # sloped rims, hinged at the floor edges
        half = (RIM_WIDTH / 2, H + RIM_WIDTH, 0.005)
        for sign in (1, -1):
            for axis in ("x", "y"):
                a = sign * RIM_ANGLE
                u = (H + RIM_WIDTH / 2 * math.cos(RIM_ANGLE), RIM_WIDTH / 2 * math.sin(RIM_ANGLE))
                if axis == "x":
                    q = (math.cos(-a / 2), 0, math.sin(-a / 2), 0)
                    box((sign * u[0], 0, u[1]), half, q)
                else:
                    q = (math.cos(a / 2), math.sin(a / 2), 0, 0)
                    box((0, sign * u[0], u[1]), (half[1], half[0], half[2]), q)
        b.initial_pose = sapien.Pose()
        return b.build_static(name="tray")

    # ---- episodes ----------------------------------------------------------------------------
    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        rng = self._batched_episode_rng[env_idx]
        n = len(env_idx)
        xy = np.stack([self._sample_cube_xy(rng[i]) for i in range(n)])        # [n, N, 2]
        yaw = rng.uniform(-self.yaw_range, self.yaw_range, size=(self.num_cubes,))  # [n, N]
        z = np.full((n, self.num_cubes), CUBE_HALF)
        for upper, lower in self.towers:
            xy[:, upper], yaw[:, upper] = xy[:, lower], yaw[:, lower]
            z[:, upper] = z[:, lower] + 2 * CUBE_HALF + TOWER_GAP
        for k, cube in enumerate(self.cubes):
            p = np.concatenate([xy[:, k], z[:, k:k + 1]], axis=1)
            q = np.stack([np.cos(yaw[:, k] / 2), 0 * yaw[:, k], 0 * yaw[:, k], np.sin(yaw[:, k] / 2)], 1)
            cube.set_pose(Pose.create_from_pq(torch.tensor(p, dtype=torch.float32),
                                              torch.tensor(q, dtype=torch.float32)))
            cube.set_linear_velocity(torch.zeros(n, 3))
            cube.set_angular_velocity(torch.zeros(n, 3))
        lo, hi = np.array(WORKSPACE_LOW), np.array(WORKSPACE_HIGH)
        start = np.concatenate([rng.uniform(lo[:2], hi[:2], size=(2,)),
                                rng.uniform(*EE_START_HEIGHT, size=(1,))], axis=1)
        for i in range(n):          # open fingers started inside a tower would knock it down
            while self._in_a_tower(start[i], xy[i], z[i]):
                start[i] = np.concatenate([rng[i].uniform(lo[:2], hi[:2]), rng[i].uniform(*EE_START_HEIGHT, size=1)])
        self.agent.robot.set_qpos(torch.tensor(self._ik_start_qpos(start), dtype=torch.float32))
        self.agent.robot.set_qvel(torch.zeros(n, self.agent.robot.max_dof))

    def _in_a_tower(self, tcp: np.ndarray, xy: np.ndarray, z: np.ndarray) -> bool:
        """Whether a TCP start is within ``TOWER_CLEARANCE`` of a tower built at reset."""
        near, above = TOWER_CLEARANCE
        return any(np.linalg.norm(tcp[:2] - xy[lower]) < near and tcp[2] < z[upper] + CUBE_HALF + above
                   for upper, lower in self.towers)

    def _sample_cube_xy(self, rng) -> np.ndarray:
        slots = np.array(SLOT_CENTRES)
        for _ in range(1000):
            xy = rng.uniform(SPAWN_LOW, SPAWN_HIGH, size=(self.num_cubes, 2))
            far_from_slots = np.linalg.norm(xy[:, None] - slots[None], axis=-1).min() > SPAWN_SLOT_CLEARANCE
            gaps = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.eye(self.num_cubes)
            if far_from_slots and gaps.min() > SPAWN_MIN_SEPARATION:
                return xy
        raise RuntimeError("could not place the cubes apart: lower SPAWN_MIN_SEPARATION")

    def _ik_start_qpos(self, tcp_world: np.ndarray) -> np.ndarray:
        """Joint positions that put the TCP at each row of ``tcp_world``, pointing down, gripper open."""
        pm = self._start_pmodel()
        rest = self.agent.keyframes["rest"].qpos
        qmask = np.zeros(9, dtype=bool); qmask[:7] = True
        to_base = sapien.Pose(p=ROBOT_BASE).inv()
        out = []
        for p in tcp_world:
            q, ok, _ = pm.compute_inverse_kinematics(
                self._tcp_link_idx, to_base * sapien.Pose(p, TOP_DOWN_QUAT), initial_qpos=rest,
                active_qmask=qmask, max_iterations=200)
            if not ok:
                raise RuntimeError(f"no IK solution for the start TCP position {p}")
            q = np.array(q); q[7:] = 0.04
            out.append(q)
        return np.stack(out)

    def _start_pmodel(self):
        """Pinocchio model of the arm in the articulation's own link and joint order."""
        if not hasattr(self, "_pmodel"):
            self._pmodel = self.agent.robot._objs[0].create_pinocchio_model()
        return self._pmodel

    @property
    def _tcp_link_idx(self) -> int:
        names = [link.name for link in self.agent.robot.get_links()]
        return names.index(self.agent.ee_link_name)

    # ---- per-step physical state -------------------------------------------------------------
    def reset(self, seed=None, options=None):
        self._state_stale = True
        return super().reset(seed=seed, options=options)

    def _after_control_step(self):
        self._state_stale = True

    def evaluate(self) -> dict:
        if getattr(self, "_state_stale", True):
            self.physical_state = self._read_physical_state()
            self.success = goal_success(self.goal, self.physical_state)
            self._state_stale = False
        return {"success": self.success}

    def _read_physical_state(self) -> dict[str, torch.Tensor]:
        s = self._read_cpu() if not self.gpu_sim_enabled else self._read_gpu()
        # acceleration by finite difference over one control step; zero on the first step of an episode
        prev = getattr(self, "_prev_cube_linvel", None)
        if prev is None or prev.shape != s["cube_linvel"].shape:
            prev = s["cube_linvel"].clone()
        fresh = self._elapsed_steps == 0
        prev = torch.where(fresh.view(-1, 1, 1).to(prev.device), s["cube_linvel"], prev)
        s["cube_acc"] = (s["cube_linvel"] - prev) * self.control_freq
        self._prev_cube_linvel = s["cube_linvel"].clone()
        s["slot_pos"] = self.slot_pos.expand(self.num_envs, -1, -1)
        s["target_pos"] = self.arm.target_pos_world()
        s["cube_seated"] = seated(s)
        return s

    def _read_cpu(self) -> dict[str, torch.Tensor]:
        tcp = self.agent.tcp._objs[0]
        bodies = [c._bodies[0] for c in self.cubes]
        qpos = self.agent.robot._objs[0].get_qpos()
        n = self.num_cubes
        pose = np.array([np.concatenate([b.entity_pose.p, b.entity_pose.q]) for b in bodies])
        vel = np.array([np.concatenate([b.linear_velocity, b.angular_velocity]) for b in bodies])
        # one pass over PhysX contacts: index 0..n-1 cubes, n tray, n+1 / n+2 left / right finger
        if not hasattr(self, "_contact_index"):
            ents = [c._objs[0] for c in self.cubes] + [self.tray._objs[0],
                    self.agent.finger1_link._objs[0].entity, self.agent.finger2_link._objs[0].entity]
            self._contact_index = {e: i for i, e in enumerate(ents)}
        idx = self._contact_index
        force = np.zeros((n + 3, n + 3, 3), np.float32)
        dt = 1.0 / self.sim_freq
        touching = np.zeros((n + 3, n + 3), bool)
        min_impulse = (CONTACT_FORCE * dt) ** 2
        for c in self.scene.px.get_contacts():
            i, j = idx.get(c.bodies[0].entity), idx.get(c.bodies[1].entity)
            if i is None or j is None:
                continue
            if max(i, j) > n:          # a finger: the wrist force needs the whole impulse
                f = sum(p.impulse for p in c.points) / dt
                force[i, j] += f
                force[j, i] -= f
                touching[i, j] = touching[j, i] = f @ f > CONTACT_FORCE ** 2
            elif not touching[i, j]:  # cubes and tray: touching or not is enough
                touching[i, j] = touching[j, i] = any(p.impulse @ p.impulse > min_impulse for p in c.points)
        touch = torch.from_numpy(touching)[None]
        flat = torch.from_numpy(np.concatenate([
            tcp.entity_pose.p, tcp.linear_velocity, qpos[7:9] / 0.04,
            force[n + 1:n + 3].sum(axis=(0, 1)),            # what the fingers feel, summed
            pose.ravel(), vel.ravel()]).astype(np.float32))[None]
        pose, vel = flat[:, 11:11 + 7 * n].view(1, n, 7), flat[:, 11 + 7 * n:].view(1, n, 6)
        return dict(
            tcp_pos=flat[:, 0:3], tcp_vel=flat[:, 3:6], finger_open=flat[:, 6:8], finger_force=flat[:, 8:11],
            cube_pos=pose[..., :3], cube_quat=pose[..., 3:], cube_linvel=vel[..., :3], cube_angvel=vel[..., 3:],
            contact_cube_cube=touch[:, :n, :n], contact_cube_tray=touch[:, :n, n],
            contact_cube_finger=touch[:, :n, n + 1:n + 3],
        )

    def _read_gpu(self) -> dict[str, torch.Tensor]:
        a, n = self.agent, self.num_cubes
        pairs = lambda x, y: self.scene.get_pairwise_contact_forces(x, y)
        cc = torch.zeros(self.num_envs, n, n, dtype=torch.bool, device=self.device)
        for i in range(n):
            for j in range(i + 1, n):
                cc[:, i, j] = cc[:, j, i] = pairs(self.cubes[i], self.cubes[j]).norm(dim=-1) > CONTACT_FORCE
        finger = torch.stack([torch.stack([pairs(f, c) for f in (a.finger1_link, a.finger2_link)], 1)
                              for c in self.cubes], 1)                       # [B, N, 2, 3]
        return dict(
            tcp_pos=a.tcp.pose.p, tcp_vel=a.tcp.linear_velocity,
            finger_open=a.robot.get_qpos()[:, 7:9] / 0.04,
            cube_pos=torch.stack([c.pose.p for c in self.cubes], 1),
            cube_quat=torch.stack([c.pose.q for c in self.cubes], 1),
            cube_linvel=torch.stack([c.linear_velocity for c in self.cubes], 1),
            cube_angvel=torch.stack([c.angular_velocity for c in self.cubes], 1),
            contact_cube_cube=cc,
            contact_cube_tray=torch.stack([pairs(c, self.tray).norm(dim=-1) > CONTACT_FORCE for c in self.cubes], 1),
            contact_cube_finger=finger.norm(dim=-1) > CONTACT_FORCE,
            finger_force=-finger.sum(dim=(1, 2)),
        )

    # ---- observations and reward -------------------------------------------------------------
    def policy_observation(self) -> torch.Tensor:
        """Flat policy input (paper §V): TCP position and velocity, finger openings, the finger
        contact force (tanh-scaled, the wrist force sensor's stand-in), per cube pose and velocities."""
        s = self.physical_state
        cubes = torch.cat([s["cube_pos"], s["cube_quat"], s["cube_linvel"], s["cube_angvel"]], -1)
        return torch.cat([s["tcp_pos"], s["tcp_vel"], s["finger_open"], torch.tanh(s["finger_force"] / 10),
                          cubes.flatten(1)], -1)

    def _get_obs_agent(self):
        return {}

    def _get_obs_extra(self, info: dict):
        return {"observation": self.policy_observation()}

    def compute_sparse_reward(self, obs, action, info):
        return info["success"].float()


def goal_success(goal: str, s: dict[str, torch.Tensor]) -> torch.Tensor:
    """The task's physical success test (independent of any PDDL goal), bool [B]."""
    if goal == "stack":
        return on_top(s, 0, 1)
    if goal == "tower3":
        return on_top(s, 0, 1) & on_top(s, 1, 2)
    if goal == "stack_raised":
        return on_top(s, 0, 1)
    seat = s["cube_seated"]
    if goal == "stack_insert":
        return on_top(s, 0, 1) & seat[:, 2, 1]
    if goal == "insert_stack":
        return seat[:, 0, 0] & on_top(s, 1, 2)
    if goal == "stack_on_seated":
        return seat[:, 1, 1] & on_top(s, 0, 1)
    if goal == "insert":
        return seat[:, 0, 0]
    return (seat[:, 0, 0] & seat[:, 1, 1]) | (seat[:, 0, 1] & seat[:, 1, 0])


def on_top(s, i: int, j: int) -> torch.Tensor:
    """Cube i rests on cube j, released: touching, centred over it, one cube height higher."""
    d = s["cube_pos"][:, i] - s["cube_pos"][:, j]
    return (s["contact_cube_cube"][:, i, j] & (d[:, 2] > C.ON_TOP_DZ) & (d[:, :2].norm(dim=-1) < C.ON_TOP_XY)
            & ~s["contact_cube_finger"][:, i].any(-1) & ~s["contact_cube_tray"][:, i])


def seated(s) -> torch.Tensor:
    """[B, N, S]: cube i sits in slot k: centred within SLOT_XY, flat (tilt under SEAT_TILT_DEG),
    its lowest corner within SEAT_BOTTOM of the slot floor, and released by the fingers. A cube is
    flat on any of its faces: one that rolled 90 degrees in the grasp seats as well."""
    p, q = s["cube_pos"], s["cube_quat"]
    w, x, y, z = q.unbind(-1)
    # world z component of each cube axis: the third row of the rotation matrix of q (wxyz)
    vertical = torch.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1).abs()
    flat = vertical.max(-1).values > math.cos(math.radians(C.SEAT_TILT_DEG))
    lowest = p[..., 2] - CUBE_HALF * vertical.sum(-1)                         # [B, N]
    slots = s["slot_pos"]
    centred = (p[:, :, None, :2] - slots[:, None, :, :2]).norm(dim=-1) < C.SLOT_XY
    down = lowest[:, :, None] - slots[:, None, :, 2] < C.SEAT_BOTTOM
    free = ~s["contact_cube_finger"].any(-1)
    return centred & down & (flat & free)[:, :, None]


def env_id(goal: str) -> str:
    """ManiSkill's id of a goal's task: ``stack_raised`` -> ``TrayStackRaised-v1``."""
    return f"Tray{''.join(part.capitalize() for part in goal.split('_'))}-v1"


for _goal, (_n, _steps, _) in GOALS.items():
    register_env(env_id(_goal), max_episode_steps=_steps, goal=_goal, num_cubes=_n)(
        type(env_id(_goal).removesuffix("-v1") + "Env", (TrayCubesEnv,), {}))
