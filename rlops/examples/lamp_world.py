"""``LampWorld``: a batched TorchRL env where an agent walks along [0, 1] and switches lamps on.

It exists to show that ``rlops.transforms`` need nothing from ManiSkill: a PDDL domain, a grounding
callable and a reward callable make it operator-conditioned (see ``operator_lamp_world``)."""
from __future__ import annotations

from importlib.resources import files

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from rlops.schedulers import make_scheduler
from rlops.symbolic import SymbolicTask
from rlops.transforms import operator_env

DATA = files("rlops.examples")      # the PDDL files ship inside the package
LAMPS = torch.tensor([0.2, 0.8])
NEAR, STEP = 0.05, 0.1


class LampWorld(EnvBase):
    """Observation ``[x, lit0, lit1]``; action ``[dx, press]`` in [-1, 1] (press > 0 switches the
    lamp within NEAR on); episodes last ``max_steps``."""

    def __init__(self, num_envs: int = 2, max_steps: int = 50, seed: int = 0):
        super().__init__(batch_size=torch.Size([num_envs]))
        B = self.batch_size
        self.max_steps = max_steps
        self.observation_spec = Composite(observation=Unbounded((*B, 3)), shape=B)
        self.action_spec = Bounded(-1.0, 1.0, (*B, 2))
        self.reward_spec = Unbounded((*B, 1))
        flag = Categorical(2, (*B, 1), dtype=torch.bool)
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=B)
        self._x, self._lit = torch.zeros(B), torch.zeros(*B, 2, dtype=torch.bool)
        self._t = torch.zeros(B, dtype=torch.long)
        self.set_seed(seed)

    def _obs(self, reward=None) -> TensorDict:
        done = self._lit.all(-1, keepdim=True)
        trunc = (self._t >= self.max_steps).unsqueeze(-1) & ~done
        out = TensorDict(observation=torch.cat([self._x.unsqueeze(-1), self._lit.float()], -1),
                         done=done | trunc, terminated=done, truncated=trunc, batch_size=self.batch_size)
        if reward is not None:
            out["reward"] = reward
        return out

    def _reset(self, td: TensorDictBase | None = None) -> TensorDictBase:
        mask = td.get("_reset").reshape(self.batch_size) if td is not None and "_reset" in td.keys() \
            else torch.ones(self.batch_size, dtype=torch.bool)
        n = int(mask.sum())
        self._x[mask] = torch.rand(n, generator=self._gen) * 0.2 + 0.4
        self._lit[mask] = False
        self._t[mask] = 0
        return self._obs()

    def _step(self, td: TensorDictBase) -> TensorDictBase:
        a = td["action"].clamp(-1, 1)
        self._x = (self._x + STEP * a[:, 0]).clamp(0, 1)
        near = (self._x.unsqueeze(-1) - LAMPS).abs() < NEAR
        self._lit |= near & (a[:, 1:2] > 0)
        self._t += 1
        return self._obs(reward=self._lit.all(-1, keepdim=True).float())

    def _set_seed(self, seed: int | None):
        self._gen = torch.Generator().manual_seed(seed or 0)


def lamp_predicates(td: TensorDictBase) -> torch.Tensor:
    """Atoms in the task's column order: near(lamp0), near(lamp1), lit(lamp0), lit(lamp1)."""
    obs = td["observation"]
    near = (obs[:, :1] - LAMPS).abs() < NEAR
    return torch.cat([near, obs[:, 1:] > 0.5], -1)


def lamp_rewards(td: TensorDictBase, next_td: TensorDictBase):
    """approach: closeness to the bound lamp; switch: the bound lamp is lit. [B, 2] each."""
    lamp = td["binding"][:, 0].clamp(min=0)
    rows = torch.arange(lamp.shape[0])
    obs = next_td["observation"]
    dist = (obs[:, 0] - LAMPS[lamp]).abs()
    lit = obs[rows, 1 + lamp] > 0.5
    return torch.stack([-dist, lit.float()], -1), torch.stack([dist < NEAR, lit], -1)


def lamp_observation(td: TensorDictBase) -> torch.Tensor:
    """Binding-relative policy input ``[B, 2]``: offset to the bound lamp, whether it is lit."""
    lamp = td["binding"][:, 0].clamp(min=0)
    obs = td["observation"]
    rows = torch.arange(lamp.shape[0])
    return torch.stack([LAMPS[lamp] - obs[:, 0], obs[rows, 1 + lamp]], -1)


def operator_lamp_world(num_envs: int = 2, scheduler: str = "planner", seed: int = 0):
    task = SymbolicTask.load(str(DATA / "lamps_domain.pddl"), str(DATA / "lamps_problem.pddl"))
    hold = {"approach": 1, "switch": 1}
    sched = make_scheduler(scheduler, task, hold, timeout=20, seed=seed)
    env = operator_env(LampWorld(num_envs, seed=seed), task, lamp_predicates, lamp_rewards, hold, sched,
                       lamp_observation, 2)
    return env, task


def lamp_policy(td: TensorDictBase) -> TensorDictBase:
    """Scripted: walk to the bound lamp, press once there."""
    lamp = td["binding"][:, 0].clamp(min=0)
    dx = ((LAMPS[lamp] - td["observation"][:, 0]) / STEP).clamp(-1, 1)
    press = torch.where(td["operator"][:, 0] == 1, 1.0, -1.0)
    td["action"] = torch.stack([dx, press], -1)
    return td
