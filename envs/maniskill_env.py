"""``ManiSkillEnv``: the tray tasks as a TorchRL ``EnvBase`` with batch ``[num_envs]``.

ManiSkill's CPU backend simulates one scene per env object, so on ``backend="cpu"`` the adapter
holds ``num_envs`` task instances and steps them in turn; on ``backend="gpu"`` one task instance
simulates all ``num_envs`` scenes. Either way the output is one batched TensorDict:

- ``observation``: flat float policy input (see ``TrayCubesEnv.policy_observation``);
- ``state``: the named physical quantities grounding and rewards need, computed once per step;
- ``reward``: the task's sparse success (operator rewards replace it in ``rlops`` transforms);
- ``terminated`` once the task's success has held for ``TASK_HOLD_STEPS``, ``truncated`` at
  ``episode_steps``, or at a physics blow-up (``physics_blowup``: a cube or the TCP faster than
  ``BLOWUP_SPEED`` or farther than ``BLOWUP_DISTANCE`` from the tray, or not finite), whose
  non-finite values are zeroed so that nothing non-finite reaches a buffer.
"""
from __future__ import annotations

import logging

import gymnasium as gym
import torch
from mani_skill.utils.logging_utils import logger as maniskill_logger
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from envs import constants as C
from envs.tray import GOALS, env_id

TASK_IDS = {goal: env_id(goal) for goal in GOALS}


class _OnceOnly(logging.Filter):
    """ManiSkill warns that the CUDA render device is missing once per env built; on a CPU-only
    machine that is one fact, so it is shown once per process."""

    def __init__(self, fragment: str):
        super().__init__()
        self.fragment, self.shown = fragment, False

    def filter(self, record: logging.LogRecord) -> bool:
        if self.fragment not in record.getMessage():
            return True
        shown, self.shown = self.shown, True
        return not shown


maniskill_logger.addFilter(_OnceOnly("CUDA device was not found"))


def blown_up(state: TensorDictBase) -> torch.Tensor:
    """``[B]``: the simulation has failed in this env (see the module docstring)."""
    where = torch.cat([state["tcp_pos"].unsqueeze(1), state["cube_pos"]], 1)        # [B, 1 + N, 3]
    speed = torch.cat([state["tcp_vel"].unsqueeze(1), state["cube_linvel"]], 1).norm(dim=-1)
    far = where.norm(dim=-1) > C.BLOWUP_DISTANCE
    return (~torch.isfinite(where).all(-1) | ~torch.isfinite(speed) | far | (speed > C.BLOWUP_SPEED)).any(-1)


class ManiSkillEnv(EnvBase):
    """TorchRL env over the tray tasks (``task``: a goal of ``envs.tray.GOALS``)."""

    def __init__(self, task: str = "stack", num_envs: int = 1, backend: str = "cpu",
                 num_cubes: int | None = None, episode_steps: int | None = None,
                 yaw_range_deg: float = 15.0, render: bool = False, seed: int | None = None):
        if task not in TASK_IDS:
            raise ValueError(f"unknown task {task!r}; choose one of: {', '.join(TASK_IDS)}")
        if backend not in ("cpu", "gpu"):
            raise ValueError(f"backend must be 'cpu' or 'gpu', got {backend!r}")
        if backend == "gpu" and not torch.cuda.is_available():
            raise ValueError("backend='gpu' (env.backend=gpu) needs a CUDA GPU and this machine has none; "
                             "use backend='cpu'")
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        spec = gym.spec(TASK_IDS[task])
        episode_steps = spec.max_episode_steps if episode_steps is None else int(episode_steps)
        if episode_steps <= 0:
            raise ValueError(f"episode_steps must be positive, got {episode_steps}")
        kwargs = dict(spec.kwargs, obs_mode="none", reward_mode="none", yaw_range_deg=yaw_range_deg,
                      render_mode="rgb_array" if render else None)
        if num_cubes is not None:
            kwargs["num_cubes"] = int(num_cubes)
        self.task, self.episode_steps = task, episode_steps
        cls = spec.entry_point.keywords["env_id"]
        make = lambda n, b: gym.make(cls, num_envs=n, sim_backend=b, **kwargs).unwrapped
        self._sims = [make(1, "cpu") for _ in range(num_envs)] if backend == "cpu" else [make(num_envs, "gpu")]
        device = self._sims[0].device
        super().__init__(batch_size=torch.Size([num_envs]), device=device)
        self.num_cubes = self._sims[0].num_cubes
        self._slices = []
        start = 0
        for sim in self._sims:
            self._slices.append(slice(start, start + sim.num_envs))
            start += sim.num_envs
        self._steps = torch.zeros(num_envs, dtype=torch.long, device=device)
        self._held = torch.zeros(num_envs, dtype=torch.long, device=device)
        self._last_gripper = torch.ones(num_envs, 1, device=device)
        self._seed = seed
        self._make_specs()

    # ---- specs -------------------------------------------------------------------------------
    def _make_specs(self):
        B = self.batch_size
        state = self._read_state()
        self.observation_spec = Composite(
            observation=Unbounded(shape=(*B, self._observation().shape[-1]), device=self.device),
            state=Composite({k: (Categorical(2, v.shape, dtype=torch.bool, device=self.device)
                                 if v.dtype == torch.bool else Unbounded(v.shape, device=self.device))
                             for k, v in state.items()}, shape=B, device=self.device),
            shape=B, device=self.device)
        self.action_spec = Bounded(-1.0, 1.0, shape=(*B, 4), device=self.device)
        self.reward_spec = Unbounded(shape=(*B, 1), device=self.device)
        flag = Categorical(2, (*B, 1), dtype=torch.bool, device=self.device)
        self.observation_spec["physics_blowup"] = flag.clone()
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(),
                                   shape=B, device=self.device)

    # ---- reading the simulators --------------------------------------------------------------
    def _read_state(self) -> TensorDict:
        parts = [sim.physical_state for sim in self._sims]
        state = {k: torch.cat([p[k] for p in parts]).to(self.device) for k in parts[0]}
        state["last_gripper_action"] = self._last_gripper.clone()
        return TensorDict(state, batch_size=self.batch_size, device=self.device)

    def _observation(self) -> torch.Tensor:
        return torch.cat([sim.policy_observation() for sim in self._sims]).to(self.device)

    def _success(self) -> torch.Tensor:
        return torch.cat([sim.evaluate()["success"] for sim in self._sims]).to(self.device)

    # ---- EnvBase -----------------------------------------------------------------------------
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = tensordict.get("_reset", None) if tensordict is not None else None
        mask = torch.ones(self.batch_size, dtype=torch.bool, device=self.device) if mask is None \
            else mask.reshape(self.batch_size)
        seed, self._seed = self._seed, None
        for k, (sim, sl) in enumerate(zip(self._sims, self._slices)):
            local = mask[sl].nonzero().flatten()
            if len(local) == 0:
                continue
            sim_seed = None if seed is None else [seed + sl.start + int(i) for i in local]
            if sim_seed is not None and len(local) == sim.num_envs:
                sim_seed = sim_seed if sim.num_envs > 1 else sim_seed[0]
            options = {} if len(local) == sim.num_envs else {"env_idx": local.to(sim.device)}
            sim.reset(seed=sim_seed, options=options)
        self._steps[mask] = 0
        self._held[mask] = 0
        self._last_gripper[mask] = 1.0
        return self._output(reward=None, state=self._read_state())

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").detach().clamp(-1, 1)
        for sim, sl in zip(self._sims, self._slices):
            sim.step(action[sl].to(sim.device))
        self._last_gripper = action[:, 3:4].clone()
        self._steps += 1
        state = self._read_state()
        blowup = blown_up(state)
        success = self._success() & ~blowup
        self._held = torch.where(success, self._held + 1, torch.zeros_like(self._held))
        return self._output(reward=success.float().unsqueeze(-1), state=state, blowup=blowup)

    def _output(self, reward, state: TensorDict, blowup: torch.Tensor | None = None) -> TensorDict:
        blowup = (blown_up(state) if blowup is None else blowup).unsqueeze(-1)
        terminated = (self._held >= C.TASK_HOLD_STEPS).unsqueeze(-1)
        truncated = ((self._steps >= self.episode_steps).unsqueeze(-1) | blowup) & ~terminated
        observation = self._observation()
        if blowup.any():      # only a blown-up env can hold non-finite values: zero them, none reach a buffer
            observation = observation.nan_to_num(0.0, 0.0, 0.0)
            state = state.apply(lambda v: v.nan_to_num(0.0, 0.0, 0.0) if v.is_floating_point() else v)
        out = TensorDict(observation=observation, state=state, terminated=terminated, truncated=truncated,
                         done=terminated | truncated, physics_blowup=blowup, batch_size=self.batch_size,
                         device=self.device)
        if reward is not None:
            out["reward"] = reward
        return out

    def _set_seed(self, seed: int | None) -> None:
        self._seed = seed

    # ---- extras ------------------------------------------------------------------------------
    def render(self) -> torch.Tensor:
        """RGB frame of the first env, uint8 [H, W, 3] (requires ``render=True``)."""
        return self._sims[0].render()[0].cpu()

    def close(self, *, raise_if_closed: bool = True):
        for sim in self._sims:
            sim.close()
        super().close(raise_if_closed=raise_if_closed)
