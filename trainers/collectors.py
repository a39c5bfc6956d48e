"""The training envs and their TorchRL collector, for one task or a mix of a world's tasks.

``collector.kind`` picks the collector (in this process, env processes in step with the loop or
stepping while it updates, or Ray actors); each worker's ``ManiSkillEnv`` holds ``collector.envs``
task instances. ``task_mix`` (``{task: share}``, the run's ``task`` among them) trains one set of
heads on several tasks of one world: one collector per task, their batches interleaved so each
task's frames follow its share (``MixedCollector``). Every task of a world has the same operators
and policy inputs, so the heads and the replay buffer are shared; what differs per task is its
envs, its symbolic problem (which the scheduler plans in) and its evaluation.
"""
from __future__ import annotations

import math
from functools import partial

from omegaconf import OmegaConf
from torchrl.collectors import Collector, MultiAsyncCollector, MultiSyncCollector

from envs.factory import make_env, task_config
from trainers.algorithms import algorithm

COLLECTORS = ("single", "multisync", "async", "ray")
# The heads are feed-forward and read no ``is_init``: TorchRL's collectors must not append an
# InitTracker to the envs (their default flips to doing so in TorchRL 0.16, with a warning until then).
NO_POLICY_TRANSFORMS = {"auto_register_policy_transforms": False}
WORKER_SEED_STRIDE = 10**7     # worker i's envs are seeded this far apart, so workers never share starts
TASK_SEED_STRIDE = 10**8       # and a mix's task j's this far apart


def env_factory(cfg, num_envs: int = 1, seed: int = 0, scheduler_cfg=None):
    env_cfg = OmegaConf.merge(cfg.env, {"num_envs": num_envs})
    return make_env(cfg.task, env_cfg, scheduler_cfg or cfg.scheduler, cfg.operators, seed=seed)[0]


def worker_seeds(cfg, frames: int) -> list[int]:
    """One seed per env process: the run's seed plus the (online) frame count the collector starts
    from, then ``WORKER_SEED_STRIDE`` apart per worker; reproducible, and distinct across workers."""
    workers = 1 if cfg.collector.kind == "single" else cfg.collector.workers
    return [cfg.seed + frames + WORKER_SEED_STRIDE * i for i in range(workers)]


def make_collector(cfg, policy, frames: int, remaining: int):
    """The configured TorchRL collector, each worker's envs seeded by ``worker_seeds``."""
    C = cfg.collector
    makes = [partial(env_factory, cfg, C.envs, seed) for seed in worker_seeds(cfg, frames)]
    warmup = max(algorithm(cfg.algo).warmup_frames(cfg) - frames, 0)
    kwargs = dict(frames_per_batch=C.frames_per_batch, total_frames=max(remaining, C.frames_per_batch),
                  init_random_frames=warmup)
    if C.kind == "multisync":
        return MultiSyncCollector(makes, policy, **kwargs, **NO_POLICY_TRANSFORMS)
    if C.kind == "async":     # the envs step while the learner updates; the acting weights lag one batch
        return MultiAsyncCollector(makes, policy, **kwargs, **NO_POLICY_TRANSFORMS)
    if C.kind == "ray":      # synchronous: each batch holds one rollout of every Ray collector
        try:
            import ray  # noqa: F401
        except ImportError:
            raise ImportError("collector.kind=ray needs Ray: pip install -e '.[ray]'") from None
        from trainers.ray_workers import NamedRayCollector, WorkerCollector
        ray_init = {k: v for k, v in C.ray_init.items() if v is not None}
        return NamedRayCollector(makes, policy, num_collectors=C.workers, sync=True, collector_class=WorkerCollector,
                                 remote_configs={"num_cpus": 1, "num_gpus": 0}, ray_init_config=ray_init,
                                 collector_kwargs=dict(NO_POLICY_TRANSFORMS), **kwargs)
    return Collector(makes[0], policy, **kwargs, **NO_POLICY_TRANSFORMS)


def shares(cfg) -> dict[str, float]:
    """``{task: share of the online frames}``, the run's task first: ``task_mix`` normalised, or the task alone."""
    mix = dict(cfg.get("task_mix") or {cfg.task.name: 1.0})
    total = sum(mix.values())
    return {name: mix[name] / total for name in sorted(mix, key=lambda n: n != cfg.task.name)}


def check_mix(cfg, algo):
    """Refuse a ``task_mix`` this trainer cannot train, naming the fix."""
    if not cfg.get("task_mix"):
        return
    mix = dict(cfg.task_mix)
    if cfg.task.name not in mix:
        raise ValueError(f"task_mix {mix} leaves out the run's task={cfg.task.name}; add it (it names the run and "
                         "its main evaluation)")
    if any(not isinstance(v, (int, float)) or v <= 0 for v in mix.values()):
        raise ValueError(f"task_mix {mix}: every share must be a positive number")
    for name in mix:
        if task_config(name).domain != cfg.task.domain:
            raise ValueError(f"task_mix: task {name} has another PDDL domain than {cfg.task.name}; a mix shares its "
                             "operators, so its tasks must be of one world")
    limits = [(algo.scripted_acts or algo.scripted_labels, f"algo={cfg.algo}: its scripted operators are built per task"),
              (cfg.scheduler.name == "learned", "scheduler=learned: its Q-table lives in one env"),
              (cfg.learner.n_step > 1, f"learner.n_step={cfg.learner.n_step}: windows would run across tasks' batches")]
    for hit, why in limits:
        if hit:
            raise ValueError(f"task_mix cannot train with {why}; train one task, or change that option")


def task_configs(cfg) -> dict[str, object]:
    """The run's config for each task it trains on: the task as ``conf/task`` defines it, its episodes
    cut to the fraction of its own length the run's task trains at (STACK at 180 of its 360 steps:
    STACK_INSERT at 315 of 630, room for its two placements), its envs seeded ``TASK_SEED_STRIDE``
    apart (the run's task: ``cfg``)."""
    out, fraction = {}, cfg.task.episode_steps / task_config(cfg.task.name).episode_steps
    for j, name in enumerate(shares(cfg)):
        own = task_config(name)
        task = cfg.task if name == cfg.task.name else OmegaConf.merge(
            own, {"episode_steps": max(1, round(own.episode_steps * fraction))})
        out[name] = cfg if j == 0 else OmegaConf.merge(cfg, {"task": task, "seed": cfg.seed + j * TASK_SEED_STRIDE})
    return out


class MixedCollector:
    """Batches of one collector per task, the task furthest below its share of the frames first."""

    def __init__(self, collectors: dict, shares: dict[str, float]):
        self.collectors, self.shares = collectors, shares
        self.frames = dict.fromkeys(collectors, 0)

    def __iter__(self):
        running = {name: iter(c) for name, c in self.collectors.items()}
        while running:
            total = sum(self.frames.values())
            name = min(running, key=lambda n: self.frames[n] - self.shares[n] * total)
            try:
                batch = next(running[name])
            except StopIteration:
                del running[name]
                continue
            self.frames[name] += batch.numel()
            yield batch

    def update_policy_weights_(self):
        for c in self.collectors.values():
            c.update_policy_weights_()

    def shutdown(self):
        for c in self.collectors.values():
            c.shutdown()


def training_collector(cfg, policy, frames: int, remaining: int):
    """The collector of the run's online frames: ``frames`` so far, ``remaining`` to go, split by task."""
    configs, split = task_configs(cfg), shares(cfg)
    if len(configs) == 1:
        return make_collector(cfg, policy, frames, remaining)
    fpb = cfg.collector.frames_per_batch
    return MixedCollector({name: make_collector(c, policy, round(frames * split[name]),
                                                math.ceil(remaining * split[name] / fpb) * fpb)
                           for name, c in configs.items()}, split)


def collector_seeds(cfg, frames: int) -> list[int]:
    """Every env process's seed, task by task, as ``training_collector`` seeds them."""
    split = shares(cfg)
    return [s for name, c in task_configs(cfg).items() for s in worker_seeds(c, round(frames * split[name]))]
