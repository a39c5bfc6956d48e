"""n-step returns for replayed transitions, with a vector reward (one column per operator).

TorchRL's ``MultiStep`` post-processor takes a scalar reward; SAC-X's reward is ``[K]``. ``NStep``
rewrites each collected ``[envs, time]`` batch so transition t carries
``sum_{j<m} gamma^j r_{t+j}`` (all K columns), the ``next`` entries of m - 1 steps later and
``steps_to_next_obs = m`` (m = n, or fewer where the episode ends first); the loss bootstraps
with ``gamma ** m``. The last n - 1 steps of a batch wait for the next batch, so every transition
gets its full window (collectors hand out contiguous rollouts per env).
"""
from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase

STEPS_KEY = "steps_to_next_obs"
REWARD_KEYS = ("reward", "task_reward")     # every operator's reward, and the task's (flat SAC)


class NStep:
    def __init__(self, n: int, gamma: float):
        if n < 1:
            raise ValueError(f"learner.n_step={n} must be at least 1")
        self.n, self.gamma = int(n), float(gamma)
        self.pending: TensorDictBase | None = None

    def __call__(self, batch: TensorDictBase) -> TensorDictBase:
        """``[envs, time]`` -> transitions ready for the buffer, ``[envs * time']``. One-step
        transitions go through as they are (no ``steps_to_next_obs``: the loss then uses gamma)."""
        if self.n == 1:
            return batch.reshape(-1)
        data = batch if self.pending is None else torch.cat([self.pending, batch], dim=1)
        ready = max(data.shape[1] - (self.n - 1), 0)
        self.pending = data[:, ready:]
        return self._windows(data, ready)

    def flush(self) -> TensorDictBase | None:
        """The waiting steps as transitions whose windows stop where the data stops: their episodes
        were cut (a run resumed from a checkpoint restarts its envs), so each bootstraps from the
        last next state it has."""
        data, self.pending = self.pending, None
        return None if data is None else self._windows(data, data.shape[1])

    def state_dict(self) -> dict:
        if self.pending is None:
            return {}
        return {"pending": self.pending.to_dict(), "shape": list(self.pending.shape)}

    def load_state_dict(self, state: dict):
        self.pending = TensorDict(state["pending"], batch_size=state["shape"]) if state else None

    def _windows(self, data: TensorDictBase, ready: int) -> TensorDictBase:
        """Transitions for the first ``ready`` steps of ``data``, each over up to n steps of it."""
        if ready <= 0:
            return data[:, :0].reshape(-1)
        T = data.shape[1]
        done = data["next", "done"].squeeze(-1)                             # [E, T]
        E = done.shape[0]
        alive = torch.ones(E, ready, dtype=torch.bool)
        steps = torch.zeros(E, ready, dtype=torch.long)
        last = torch.arange(ready).expand(E, -1).clone()                    # index of the window's last step
        returns = {k: torch.zeros_like(data["next", k][:, :ready]) for k in REWARD_KEYS}
        for j in range(self.n):
            idx = torch.arange(ready) + j
            alive = alive & (idx < T)
            idx = idx.clamp(max=T - 1)
            for k in REWARD_KEYS:
                returns[k] += alive.unsqueeze(-1) * self.gamma ** j * data["next", k][:, idx]
            steps += alive
            last = torch.where(alive, idx.expand_as(last), last)
            alive = alive & ~done[:, idx]
        out = data[:, :ready].clone()
        out["next"] = data["next"][torch.arange(E).unsqueeze(-1), last]
        for k, v in returns.items():
            out["next", k] = v
        out[STEPS_KEY] = steps.unsqueeze(-1)
        return out.reshape(-1)
