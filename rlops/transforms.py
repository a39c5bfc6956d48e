"""TorchRL transforms that make any env operator-conditioned.

- ``GroundPredicates(grounding_fn, num_atoms)`` writes ``predicates`` (bool ``[B, P]``) after every
  step and reset, from whatever the env outputs (``grounding_fn(tensordict) -> [B, P]``).
- ``OperatorRewards(reward_fn, hold_steps)`` replaces ``reward`` by one reward per operator
  ``[B, K]`` and writes ``operator_success`` (bool ``[B, K]``): an operator's success test has held
  for its hold time; the env's own reward stays as ``task_reward``. ``reward_fn(tensordict, next_tensordict) -> (reward [B, K], success [B, K])``
  sees the step's input (action, binding) and output. The hold counters travel in the tensordict
  (``operator_held``), so partial resets and replays need no hidden state.
- ``Schedule(scheduler)`` runs a scheduler (``rlops.schedulers``) after every step and reset, so
  ``operator`` and ``binding`` arrive with the observation, like a goal in goal-conditioned RL:
  any policy, collector or random rollout sees them, and rewards are computed relative to the
  binding the action was taken under.
- ``OperatorObservation(fn, dim)`` writes the binding-relative policy input ``operator_obs`` and,
  after a step, ``operator_obs_bootstrap``: the same next state under the binding the step was
  taken with, which is what a critic bootstraps from (``operator_obs`` already describes the
  binding the scheduler has just chosen).
- ``rechoose(env, td)`` makes the env's scheduler choose afresh for ``td`` (no memory).
- ``operator_env(env, task, grounding_fn, reward_fn, hold_steps, scheduler, observation_fn)``
  composes them.
"""
from __future__ import annotations

from typing import Callable, Sequence

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import Compose, EnvBase, TransformedEnv
from torchrl.envs.transforms import Transform

from rlops.symbolic import SymbolicTask


def _reset_mask(tensordict: TensorDictBase | None, batch_size, device) -> torch.Tensor:
    mask = None if tensordict is None else tensordict.get("_reset", None)
    if mask is None:
        return torch.ones(batch_size, dtype=torch.bool, device=device)
    return mask.reshape(batch_size)


class _ComputedKey(Transform):
    """Writes ``fn(tensordict)`` under ``out_key`` after every step and every reset."""

    def __init__(self, fn: Callable[[TensorDictBase], torch.Tensor], out_key: str):
        super().__init__(in_keys=[], out_keys=[out_key])
        self.fn, self.out_key = fn, out_key

    def _value(self, td: TensorDictBase) -> torch.Tensor:
        return self.fn(td)

    def _spec(self, batch_shape, device):
        raise NotImplementedError

    def _write(self, td: TensorDictBase) -> TensorDictBase:
        td.set(self.out_key, self._value(td))
        return td

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self._write(next_tensordict)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._write(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[self.out_key] = self._spec(observation_spec.shape, observation_spec.device)
        return observation_spec


class GroundPredicates(_ComputedKey):
    """Symbolic state of every env: ``predicates`` bool ``[*B, num_atoms]``."""

    def __init__(self, grounding_fn: Callable[[TensorDictBase], torch.Tensor], num_atoms: int,
                 out_key: str = "predicates"):
        super().__init__(grounding_fn, out_key)
        self.num_atoms = int(num_atoms)

    def _value(self, td: TensorDictBase) -> torch.Tensor:
        preds = self.fn(td)
        if preds.shape[-1] != self.num_atoms or preds.dtype != torch.bool:
            raise ValueError(f"grounding_fn returned {tuple(preds.shape)} {preds.dtype}; "
                             f"expected bool [..., {self.num_atoms}]")
        return preds

    def _spec(self, batch_shape, device):
        return Categorical(2, (*batch_shape, self.num_atoms), dtype=torch.bool, device=device)


class OperatorRewards(Transform):
    """Every operator's reward ``[*B, K]`` and held success ``operator_success`` ``[*B, K]``."""

    HELD_KEY = "operator_held"
    TASK_REWARD_KEY = "task_reward"     # the env's own reward, kept for flat baselines

    def __init__(self, reward_fn: Callable, hold_steps: Sequence[int],
                 success_key: str = "operator_success"):
        super().__init__(in_keys=[], out_keys=["reward", success_key, self.HELD_KEY])
        self.reward_fn = reward_fn
        self.register_buffer("hold", torch.as_tensor(list(hold_steps), dtype=torch.long))
        self.success_key = success_key

    @property
    def num_operators(self) -> int:
        return len(self.hold)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        reward, success = self.reward_fn(tensordict, next_tensordict)
        K = self.num_operators
        if reward.shape[-1] != K or success.shape[-1] != K:
            raise ValueError(f"reward_fn returned {tuple(reward.shape)} and {tuple(success.shape)}; "
                             f"expected [..., {K}] each (one per operator)")
        held = tensordict.get(self.HELD_KEY)
        held = torch.where(success, held + 1, torch.zeros_like(held))
        next_tensordict.set(self.TASK_REWARD_KEY, next_tensordict.get("reward").to(torch.float32))
        next_tensordict.set("reward", reward.to(torch.float32))
        next_tensordict.set(self.HELD_KEY, held)
        next_tensordict.set(self.success_key, held >= self.hold.to(held.device))
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        B, dev = tensordict_reset.batch_size, tensordict_reset.device
        fresh = torch.zeros((*B, self.num_operators), dtype=torch.long, device=dev)
        old = None if tensordict is None else tensordict.get(self.HELD_KEY, None)
        if old is not None:
            mask = _reset_mask(tensordict, B, dev).unsqueeze(-1)
            fresh = torch.where(mask, fresh, old)
        tensordict_reset.set(self.HELD_KEY, fresh)
        tensordict_reset.set(self.success_key, fresh >= self.hold.to(fresh.device))
        tensordict_reset.set(self.TASK_REWARD_KEY, torch.zeros((*B, 1), device=dev))
        return tensordict_reset

    def transform_reward_spec(self, reward_spec: Composite) -> Composite:
        B = reward_spec.shape
        reward_spec["reward"] = Unbounded((*B, self.num_operators), device=reward_spec.device)
        return reward_spec

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        B, dev = observation_spec.shape, observation_spec.device
        observation_spec[self.success_key] = Categorical(2, (*B, self.num_operators), dtype=torch.bool, device=dev)
        observation_spec[self.HELD_KEY] = Unbounded((*B, self.num_operators), dtype=torch.long, device=dev)
        observation_spec[self.TASK_REWARD_KEY] = Unbounded((*B, 1), device=dev)
        return observation_spec


class Schedule(Transform):
    """Runs ``scheduler`` on each step's and reset's ``predicates``; its outputs (``operator``,
    ``binding`` and its memory keys) become observations carried to the next step. An episode in a
    dead end (``scheduler.dead_end``: no plan to the goal for a while) is truncated, so its frames
    stop filling replay with operators run on arbitrary bindings. Episodes that end (``done``) are
    handed to ``scheduler.end_episodes`` with their final memory."""

    def __init__(self, scheduler):
        super().__init__(in_keys=["predicates"], out_keys=list(scheduler.out_keys))
        self.scheduler = scheduler

    def _run(self, predicates, memory: TensorDictBase | None, is_init: torch.Tensor) -> TensorDictBase:
        td = memory.select(*self.scheduler.out_keys[2:]) if memory is not None else None
        B = predicates.shape[:-1]
        if td is None:
            from tensordict import TensorDict
            td = TensorDict({}, batch_size=B, device=predicates.device)
        td.set("predicates", predicates)
        td.set("is_init", is_init.reshape(*B, 1))
        return self.scheduler(td)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        preds = next_tensordict.get("predicates")
        out = self._run(preds, tensordict, torch.zeros(preds.shape[:-1], dtype=torch.bool, device=preds.device))
        next_tensordict.update(out.select(*self.scheduler.out_keys))
        dead = self.scheduler.dead_end(out)
        if dead is not None and dead.any() and "truncated" in next_tensordict.keys():
            dead = dead.reshape(next_tensordict.get("truncated").shape)
            next_tensordict.set("truncated", next_tensordict.get("truncated") | dead)
            next_tensordict.set("done", next_tensordict.get("done") | dead)
        done = next_tensordict.get("done", None)
        if done is not None and done.any():    # finished episodes, for schedulers that learn from them
            self.scheduler.end_episodes(out.select(*self.scheduler.out_keys[2:])[done.reshape(preds.shape[:-1])])
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        preds = tensordict_reset.get("predicates")
        B, dev = preds.shape[:-1], preds.device
        keys = self.scheduler.out_keys
        have_memory = tensordict is not None and all(k in tensordict.keys() for k in keys)
        mask = _reset_mask(tensordict, B, dev)
        if not have_memory or mask.all():
            out = self._run(preds, None, torch.ones(B, dtype=torch.bool, device=dev))
            tensordict_reset.update(out.select(*keys))
            return tensordict_reset
        merged = tensordict.select(*keys).clone()
        if mask.any():
            fresh = self._run(preds[mask], None, torch.ones(int(mask.sum()), dtype=torch.bool, device=dev))
            merged[mask] = fresh.select(*keys)
        tensordict_reset.update(merged)
        return tensordict_reset

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        B, dev = observation_spec.shape, observation_spec.device
        arity = self.scheduler.task.arity
        observation_spec["operator"] = Unbounded((*B, 1), dtype=torch.long, device=dev)
        observation_spec["binding"] = Unbounded((*B, arity), dtype=torch.long, device=dev)
        for k, spec in self.scheduler.state_spec(B).items():
            observation_spec[k] = spec.to(dev)
        return observation_spec


class OperatorObservation(_ComputedKey):
    """Policy input relative to the current binding: ``observation_fn(td) -> [B, dim]`` written to
    ``operator_obs`` after the scheduler has chosen (so it describes the operator about to act).
    After a step it also writes ``operator_obs_bootstrap``, the next state under the step's own
    ``operator`` and ``binding``: the reward was scored against those, so the bootstrap must be too."""

    BINDING_KEYS = ("operator", "binding")

    def __init__(self, observation_fn: Callable[[TensorDictBase], torch.Tensor], dim: int,
                 out_key: str = "operator_obs", bootstrap_key: str = "operator_obs_bootstrap"):
        super().__init__(observation_fn, out_key)
        self.dim, self.bootstrap_key = int(dim), bootstrap_key
        self.out_keys = [out_key, bootstrap_key]

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        next_tensordict = self._write(next_tensordict)
        if all(torch.equal(next_tensordict.get(k), tensordict.get(k)) for k in self.BINDING_KEYS):
            next_tensordict.set(self.bootstrap_key, next_tensordict.get(self.out_key))   # no switch: the same
            return next_tensordict
        under_step_binding = next_tensordict.copy()           # shallow: only the binding keys differ
        for key in self.BINDING_KEYS:
            under_step_binding.set(key, tensordict.get(key))
        next_tensordict.set(self.bootstrap_key, self.fn(under_step_binding))
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        tensordict_reset = self._write(tensordict_reset)
        tensordict_reset.set(self.bootstrap_key, tensordict_reset.get(self.out_key).clone())
        return tensordict_reset

    def _spec(self, batch_shape, device):
        return Unbounded((*batch_shape, self.dim), device=device)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec = super().transform_observation_spec(observation_spec)
        observation_spec[self.bootstrap_key] = self._spec(observation_spec.shape, observation_spec.device)
        return observation_spec


def schedule_of(env: TransformedEnv) -> Schedule:
    """The ``Schedule`` transform of an operator env (to swap or inspect its scheduler), also
    under further transforms (a collector may wrap the env)."""
    for t in _transforms(env):
        if isinstance(t, Schedule):
            return t
    raise ValueError("the env has no Schedule transform: build it with rlops.transforms.operator_env")


def rechoose(env: TransformedEnv, td: TensorDictBase, variant: int | None = None) -> TensorDictBase:
    """Make the env's scheduler choose for ``td`` as at an episode's start (its memory dropped), or
    take ground ``variant`` if given, and recompute the observation that depends on the choice. For
    switching schedulers mid-episode: a scheduler handed another one's memory keeps that one's
    operator running until it ends."""
    schedule = schedule_of(env)
    preds = td.get("predicates")
    fresh = schedule._run(preds, None, torch.ones(preds.shape[:-1], dtype=torch.bool, device=preds.device))
    if variant is not None:
        task = schedule.scheduler.task
        args = task.variant_args[variant].to(preds.device).expand_as(fresh.get("binding"))
        fresh.set("sched_variant", torch.full_like(fresh.get("sched_variant"), variant))
        fresh.set("operator", torch.full_like(fresh.get("operator"), int(task.variant_op[variant])))
        fresh.set("binding", args.clone())
        fresh.set("sched_binding", args.clone())
    td.update(fresh.select(*schedule.scheduler.out_keys))
    for t in _transforms(env):
        if isinstance(t, OperatorObservation):
            t._write(td)
    return td


def _transforms(env: TransformedEnv):
    while isinstance(env, TransformedEnv):
        yield from env.transform
        env = env.base_env


def operator_transforms(task: SymbolicTask, grounding_fn: Callable, reward_fn: Callable, hold_steps: dict[str, int],
                        scheduler, observation_fn: Callable | None = None, observation_dim: int | None = None) -> Compose:
    """The transforms that make an env operator-conditioned, in order (``operator_env``)."""
    missing = [o for o in task.operators if o not in hold_steps]
    if missing:
        raise ValueError(f"hold_steps has no entry for operator(s) {missing} of the domain")
    transforms = [GroundPredicates(grounding_fn, len(task.atoms)),
                  OperatorRewards(reward_fn, [hold_steps[o] for o in task.operators]),
                  Schedule(scheduler)]
    if observation_fn is not None:
        transforms.append(OperatorObservation(observation_fn, observation_dim))
    return Compose(*transforms)


def operator_env(env: EnvBase, task: SymbolicTask, grounding_fn: Callable, reward_fn: Callable,
                 hold_steps: dict[str, int], scheduler, observation_fn: Callable | None = None,
                 observation_dim: int | None = None) -> TransformedEnv:
    """Wrap ``env`` so it outputs ``predicates``, the scheduled ``operator`` and ``binding``, one
    reward per operator of ``task``, ``operator_success`` and, given ``observation_fn``, the
    binding-relative policy input ``operator_obs``."""
    return TransformedEnv(env, operator_transforms(task, grounding_fn, reward_fn, hold_steps, scheduler,
                                                   observation_fn, observation_dim))
