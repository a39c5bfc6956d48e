"""Demonstration-guided SAC-X: scripted-operator episodes in a replay buffer of their own, mixed
into every batch at a fixed ratio (RLPD's symmetric sampling; ``demos.ratio``).

The scripted operators run under the run's own scheduler, so the demonstrations hold the same
kind of transitions the learner collects, with every operator's reward stored: every head trains
on them with its own reward, as on its own data. The buffer is written under the run directory
(``demos/``) and reused by path (``demos.path=<dir>``) by runs of the same task and observation
(its size and ``OPERATOR_OBS_VERSION``).

    python -m trainers.train demos=scripted                    # 20 k demonstration frames, 50/50
    python -m trainers.train demos=scripted demos.path=runs/<run>/demos   # reuse a run's demos
"""
from __future__ import annotations

import json
from functools import partial
from pathlib import Path

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from tqdm import tqdm

from envs.factory import load_task
from envs.features import OPERATOR_OBS_VERSION
from envs.scripted import ScriptedOperators
from rlops.nstep import NStep
from trainers.collectors import NO_POLICY_TRANSFORMS, env_factory, shares, task_configs

DEMO_SEED_OFFSET = 10**6       # the demonstrations' env is seeded apart from the learner's

META = "demos.json"


class DemoError(ValueError):
    """A demonstration buffer that does not fit this run; the message says why and what to do."""


def _meta(cfg, obs_dim: int) -> dict:
    return {"task": cfg.task.name, "scheduler": cfg.scheduler.name, "obs_dim": int(obs_dim),
            "obs_version": OPERATOR_OBS_VERSION, "n_step": int(cfg.learner.n_step), "rewards": cfg.env.rewards,
            "undo_penalty": float(cfg.env.undo_penalty)}


def load_or_collect(cfg, obs_dim: int, run_dir: Path, keys: list[NestedKey]) -> TensorDictReplayBuffer:
    """The run's demonstration buffer of ``keys`` (what its loss reads): loaded from ``demos.path``
    or the run directory if it is there (a resumed run keeps its demonstrations), else collected
    now and saved under the run whole (so that runs of other algorithms may reuse it). A task mix
    demonstrates each task in its share of ``demos.frames``, with that task's scripted operators,
    in ``demos/<task>/``."""
    D = cfg.demos
    root = Path(D.path) if D.path else run_dir / "demos"
    configs, share = task_configs(cfg), shares(cfg)
    parts = [_load_or_collect_task(c, obs_dim, root if len(configs) == 1 else root / name,
                                   D.frames if len(configs) == 1 else max(1, round(share[name] * D.frames)))
             for name, c in configs.items()]
    kept = TensorDictReplayBuffer(storage=LazyTensorStorage(sum(len(b) for b in parts)))
    for buffer in parts:                # tasks' states differ in shape (cube count): hold what the loss reads
        kept.extend(buffer[: len(buffer)].select(*keys, strict=False))
    return kept


def _load_or_collect_task(cfg, obs_dim: int, path: Path, frames: int) -> TensorDictReplayBuffer:
    """One task's demonstrations, ``frames`` of them, whole: loaded from ``path`` or collected there."""
    D = cfg.demos
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(frames))
    if (path / META).is_file():
        meta = {"undo_penalty": 0.0, **json.loads((path / META).read_text())}     # written before it existed
        want = _meta(cfg, obs_dim)
        diff = {k: (meta.get(k), v) for k, v in want.items() if meta.get(k) != v}
        if diff:
            raise DemoError(f"demonstrations in {path} were collected for another setting "
                            + ", ".join(f"{k}: theirs {a!r}, this run {b!r}" for k, (a, b) in diff.items())
                            + "; drop demos.path to collect new ones")
        buffer.loads(path)
        return buffer
    if D.path:
        raise DemoError(f"demos.path={D.path} holds no demonstrations ({path / META} missing); "
                        "point it at the demos/ folder of an earlier run, or drop it to collect new ones")
    task = load_task(cfg.task)
    collector = Collector(partial(env_factory, cfg, 1, cfg.seed + DEMO_SEED_OFFSET),
                          ScriptedOperators(task, cfg.task.num_cubes),
                          frames_per_batch=cfg.collector.frames_per_batch, total_frames=frames, **NO_POLICY_TRANSFORMS)
    n_step, episodes, wins = NStep(cfg.learner.n_step, cfg.learner.gamma), 0, 0
    with tqdm(total=frames, desc=f"demonstrations ({cfg.task.name})", unit="frame") as bar:
        for batch in collector:
            episodes += int(batch["next", "done"].sum())
            wins += int(batch["next", "terminated"].sum())
            buffer.extend(n_step(batch))
            bar.update(batch.numel())
    collector.shutdown()
    path.mkdir(parents=True, exist_ok=True)
    buffer.dumps(path)
    meta = {**_meta(cfg, obs_dim), "frames": len(buffer), "episodes": episodes,
            "task_success": wins / max(episodes, 1)}
    (path / META).write_text(json.dumps(meta, indent=1))
    tqdm.write(f"demonstrations ({cfg.task.name}): {len(buffer)} frames, {episodes} episodes, "
               f"task success {meta['task_success']:.2f}")
    return buffer


class MixedSampler:
    """Batches of ``batch_size`` with ``round(ratio * batch_size)`` rows from the demonstrations and
    the rest from the agent's own replay, restricted to the keys both hold (the acting policy
    writes keys the scripted one does not)."""

    def __init__(self, online: TensorDictReplayBuffer, demos: TensorDictReplayBuffer | None,
                 batch_size: int, ratio: float):
        if demos is not None and not 0.0 <= ratio <= 1.0:
            raise ValueError(f"demos.ratio={ratio} must be within [0, 1]")
        self.online, self.demos, self.batch_size = online, demos, int(batch_size)
        self.n_demo = 0 if demos is None else round(ratio * batch_size)
        self.keys = None

    def sample(self) -> TensorDictBase:
        if self.n_demo == 0:
            return self.online.sample(self.batch_size)
        demo = self.demos.sample(self.n_demo)
        if self.n_demo == self.batch_size:
            return demo
        own = self.online.sample(self.batch_size - self.n_demo)
        if self.keys is None:
            self.keys = sorted(set(own.keys(True, True)) & set(demo.keys(True, True)), key=str)
        return torch.cat([demo.select(*self.keys), own.select(*self.keys)])
