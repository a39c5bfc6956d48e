"""What keeping the replay buffer on disk costs: memmap (``buffer.storage=memmap``, restored on
resume) against RAM, on real transitions of the STACK operator env, in one run.

    python bench/speed/replay_storage.py [frames=150000] [batch=256] [threads=1]

Collects 500 frames with random actions, tiles them to ``frames`` rows in each storage, then
times (a) sampling a batch (median of 200, the buffers in turn) and (b) a checkpoint's buffer
write: TorchRL's ``dumps`` of the memmap storage in its own directory (metadata only) against
saving the whole buffer as one dict with ``torch.save`` (what rlops did before), in turn. The storages:
every entry the env writes, in RAM and memmap, and memmap with the SAC-X loss's keys only (what
``trainers.replay`` keeps). Last line: ``sample_ratio_memmap_vs_memory=<x>
checkpoint_ratio_dumps_vs_dict=<y> sample_ratio_loss_keys_vs_all=<z>``.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import torch
from omegaconf import OmegaConf
from torchrl.collectors import Collector
from torchrl.data import LazyMemmapStorage, LazyTensorStorage, TensorDictReplayBuffer

from bench.common import median_seconds_in_turn, options
from envs.factory import CONF_DIR, make_env
from rlops.modules import MultiHeadActor, MultiHeadCritic
from rlops.objectives import MultiOperatorSACLoss
from trainers.collectors import NO_POLICY_TRANSFORMS
from trainers.replay import KeepKeys


def transitions(n: int):
    conf = lambda p: OmegaConf.load(CONF_DIR / p)
    make = lambda: make_env(conf("task/stack.yaml"), conf("env/tray.yaml"), conf("scheduler/planner.yaml"),
                            conf("operators/paper.yaml"), seed=0)[0]
    collector = Collector(make, None, frames_per_batch=n, total_frames=n, **NO_POLICY_TRANSFORMS)
    batch = next(iter(collector)).reshape(-1)
    collector.shutdown()
    return batch


def sacx_loss_keys() -> list:
    K, obs, act = 7, 34, 4
    return MultiOperatorSACLoss(MultiHeadActor(obs, act, K, 8), MultiHeadCritic(obs, act, K, 8)).in_keys


def main():
    args = options(__doc__, {"frames": 150_000, "batch": 256, "threads": 1})
    torch.set_num_threads(args.threads)
    chunk = transitions(500)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        buffers = {"memory": TensorDictReplayBuffer(storage=LazyTensorStorage(1_000_000)),
                   "memmap": TensorDictReplayBuffer(storage=LazyMemmapStorage(1_000_000, scratch_dir=tmp / "mm" / "storage")),
                   "memmap, loss keys": TensorDictReplayBuffer(
                       storage=LazyMemmapStorage(1_000_000, scratch_dir=tmp / "keys" / "storage"),
                       transform=KeepKeys(sacx_loss_keys()))}
        for buffer in buffers.values():
            for _ in range(args.frames // len(chunk)):
                buffer.extend(chunk.clone())
        sample = {k: 1000 * t for k, t in
                  zip(buffers, median_seconds_in_turn([lambda b=b: b.sample(args.batch) for b in buffers.values()], 200))}
        kept = len(buffers["memmap, loss keys"][:1].exclude("index").keys(True, True))
        mem = buffers["memory"]
        dumps, save = median_seconds_in_turn([lambda: buffers["memmap"].dumps(tmp / "mm"),
                                              lambda: torch.save(mem[: len(mem)].to_dict(), tmp / "buffer.pt")], 3, 1)
        write = {"dumps (memmap)": 1000 * dumps, "torch.save dict": 1000 * save}
        size = (tmp / "buffer.pt").stat().st_size / 2**20
    print(f"{len(buffers['memmap'])} transitions of {len(chunk.keys(True, True))} entries ({kept} kept for the loss), "
          f"dict checkpoint {size:.0f} MiB, threads={args.threads}")
    for k, v in {**{f"sample {args.batch} ({k})": v for k, v in sample.items()}, **write}.items():
        print(f"{k:<28} {v:9.2f} ms")
    print(f"sample_ratio_memmap_vs_memory={sample['memmap'] / sample['memory']:.2f} "
          f"checkpoint_ratio_dumps_vs_dict={write['dumps (memmap)'] / write['torch.save dict']:.4f} "
          f"sample_ratio_loss_keys_vs_all={sample['memmap, loss keys'] / sample['memmap']:.2f}")


if __name__ == "__main__":
    main()
