"""TorchRL's ``RayCollector`` as rlops runs it: a worker that dies is named, and a worker's console
prefix is one line.

A Ray collector actor can die under a run (its node lost, out of memory, ``ray.kill``). TorchRL's
synchronous iterator then raises Ray's ``RayActorError``, which names an actor id, not which of the
run's workers it was or what to do. ``NamedRayCollector`` raises ``RayWorkerError`` instead, naming
the worker's index and saying that ``resume=auto`` continues the run from its last
checkpoint, whose replay buffer keeps exactly the frames it saw (``trainers/replay.py``).
Ray prefixes each actor's console lines with the actor's ``repr``; a TorchRL ``Collector``'s is its
whole policy and last tensordict (some 60 lines per worker at start), so the workers run
``WorkerCollector``, whose ``repr`` is one line. Imported only with ``collector.kind=ray``.
"""
from __future__ import annotations

import ray
from ray.exceptions import RayActorError
from torchrl.collectors import Collector
from torchrl.collectors.distributed import RayCollector


class RayWorkerError(RuntimeError):
    """A Ray collector worker died mid-run."""


class WorkerCollector(Collector):
    """One Ray worker's collector."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(frames_per_batch={self.frames_per_batch})"


class NamedRayCollector(RayCollector):
    def iterator(self):
        try:
            yield from super().iterator()
        except RayActorError as exc:
            raise RayWorkerError(f"Ray collector worker {self.dead_workers(exc)} of {self.num_workers} died "
                                 f"({type(exc).__name__}); the run stops here. Resume it with resume=auto: it "
                                 "continues from its last checkpoint with new workers") from exc

    def dead_workers(self, exc: RayActorError) -> list[int]:
        """The indices of the workers that no longer answer (the error's own actor first)."""
        dead = [i for i, actor in enumerate(self.remote_collectors)
                if getattr(exc, "actor_id", None) == actor._actor_id.hex()]
        for i, actor in enumerate(self.remote_collectors):
            if i not in dead:
                try:
                    ray.get(actor.get_distant_attr.remote("frames_per_batch"), timeout=10)
                except (RayActorError, ray.exceptions.GetTimeoutError):
                    dead.append(i)
        return sorted(dead)
