"""Workspace-clamped end-effector position controller for the Panda.

The stock ``pd_ee_delta_pos`` controller re-reads the EE pose through batched torch pose algebra
every step (about half of a step on one CPU env) and lets the EE wander out of any workspace. This
controller keeps a target that accumulates the commanded deltas (about 1 cm per step at |a| = 1,
like the paper's PyBullet arm), clamps it to a box, keeps it within ``max_lead`` of the TCP so a
blocked arm does not wind up, holds a fixed top-down orientation, and solves IK with the same
pinocchio solver as the stock controller but on plain numpy poses (CPU backend). On ManiSkill's GPU
backend it uses the stock batched Jacobian step on the same clamped target.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien
import torch

from mani_skill.agents.controllers.pd_ee_pose import PDEEPosController, PDEEPosControllerConfig
from mani_skill.agents.controllers.pd_joint_pos import (PDJointPosMimicController,
                                                       PDJointPosMimicControllerConfig)
from mani_skill.utils.structs import Pose

# TCP orientation pointing straight down, fingers closing along the base's y axis (wxyz).
TOP_DOWN_QUAT = (0.0, 1.0, 0.0, 0.0)


class ClampedEEPosController(PDEEPosController):
    config: "ClampedEEPosControllerConfig"

    def _initialize_joints(self):
        super()._initialize_joints()
        self._lo = torch.full((3,), -np.inf, device=self.device)
        self._hi = torch.full((3,), np.inf, device=self.device)
        self._target = None
        self._down = torch.tensor(TOP_DOWN_QUAT, device=self.device)
        if not self.use_gpu:
            km = self.kinematics
            self._pmodel = km.pmodel
            self._link_idx = km.end_link_idx
            self._qmask = km.qmask.cpu().numpy()
            self._pm_from_art = km.pmodel_active_joint_indices.cpu().numpy()
            self._ctrl_in_pm = km.pmodel_controlled_joint_indices.cpu().numpy()
            self._art = self.articulation._objs[0]
            self._tcp = self.ee_link._objs[0]
            self._drives = [j._objs[0] for j in self.joints]

    @property
    def use_gpu(self) -> bool:
        return self.device.type == "cuda"

    def set_workspace(self, low, high):
        """Box the TCP must stay in (world frame). The target is clamped ``overshoot_margin``
        inside it: the PD-tracked arm overshoots a target it approaches at full speed by ~3 mm."""
        m = self.config.overshoot_margin
        self._lo = torch.as_tensor(low, dtype=torch.float32, device=self.device) + m
        self._hi = torch.as_tensor(high, dtype=torch.float32, device=self.device) - m

    def tcp_pos_world(self) -> torch.Tensor:
        if self.use_gpu:
            return self.ee_link.pose.p
        return torch.from_numpy(np.asarray(self._tcp.entity_pose.p, dtype=np.float32))[None]

    def reset(self):
        super().reset()
        if not self.use_gpu:  # the base is fixed: one world-to-base transform per reset
            self._world_to_base = self._art.root_pose.inv()
        pos = self.tcp_pos_world().clone()
        if self._target is None or self._target.shape != pos.shape:
            self._target = pos
        else:
            mask = self.scene._reset_mask
            self._target[mask] = pos[mask]

    def target_pos_world(self) -> torch.Tensor:
        return self._target

    def set_action(self, action):
        delta = self._preprocess_action(action)
        tcp = self.tcp_pos_world()
        lead = self.config.max_lead
        target = torch.minimum(torch.maximum(self._target + delta, tcp - lead), tcp + lead)
        self._target = torch.minimum(torch.maximum(target, self._lo), self._hi)
        if self.use_gpu:
            self._set_action_gpu()
        else:
            self._set_action_cpu()

    def _set_action_cpu(self):
        goal = self._world_to_base * sapien.Pose(self._target[0].numpy(), TOP_DOWN_QUAT)
        q0 = self._art.get_qpos()[self._pm_from_art]
        qpos, ok, _ = self._pmodel.compute_inverse_kinematics(
            self._link_idx, goal, initial_qpos=q0, active_qmask=self._qmask, max_iterations=100)
        if not ok:  # like the stock controller: hold the current joint targets
            return
        q = qpos[self._ctrl_in_pm]
        for drive, value in zip(self._drives, q):
            drive.set_drive_target(float(value))
        self._target_qpos = torch.from_numpy(q.astype(np.float32))[None]

    def _set_action_gpu(self):
        root = self.root_link.pose
        goal = root.inv() * Pose.create_from_pq(self._target, self._down.expand(len(self._target), 4))
        self._target_qpos = self.kinematics.compute_ik(
            pose=goal, q0=self.articulation.get_qpos(), current_pose=self.ee_pose_at_base,
            solver_config=self.config.delta_solver_config)
        self.set_drive_targets(self._target_qpos)

    def get_state(self) -> dict:
        return {"target_pos": self._target}

    def set_state(self, state: dict):
        self._target = state["target_pos"]


@dataclass
class ClampedEEPosControllerConfig(PDEEPosControllerConfig):
    max_lead: float = 0.02
    """How far (m, per axis) the target may run ahead of the TCP."""
    overshoot_margin: float = 0.003
    """How far (m) inside the workspace box the target is clamped."""
    controller_cls = ClampedEEPosController


class LeanGripperController(PDJointPosMimicController):
    """ManiSkill's mimic gripper controller (+1 open, -1 close) with a CPU path that sets the two
    finger drive targets directly instead of through batched torch indexing."""

    def _initialize_joints(self):
        super()._initialize_joints()
        self._drives = None if self.device.type == "cuda" else [j._objs[0] for j in self.joints]

    def set_action(self, action):
        if self._drives is None:
            return super().set_action(action)
        lo, hi = self.config.lower, self.config.upper
        a = min(max(float(action[0, 0]), -1.0), 1.0)
        q = lo + (a + 1.0) * 0.5 * (hi - lo)
        for drive in self._drives:
            drive.set_drive_target(q)
        self._target_qpos[:] = q


@dataclass
class LeanGripperControllerConfig(PDJointPosMimicControllerConfig):
    controller_cls = LeanGripperController
