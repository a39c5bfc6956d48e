"""The run's replay buffer, kept where a killed run finds it again.

``buffer.storage=memmap`` (the default) keeps the transitions in TorchRL's ``LazyMemmapStorage``
under ``<run>/buffer/storage``: a frame is in those files as soon as it is collected, and a
checkpoint writes only the buffer's metadata (TorchRL's ``dumps`` refreshes a memmap storage in
place, copying nothing), whatever the buffer's size. The checkpoint also records the buffer's
length and write cursor; a resumed run reattaches the files (``loads``) and keeps exactly the
checkpoint's frames, so frames a killed process collected after its last checkpoint are
overwritten as the resumed run collects again. (Once the ring buffer has wrapped, those late
frames have already replaced the oldest ones: the resumed buffer then holds them in place of
frames it lost.) ``buffer.storage=memory`` keeps the buffer in RAM and a resumed run starts with
an empty one.

Either keeps of a transition only what the loss reads (``KeepKeys``): about 0.5 KB of the 11 KB
the operator env writes (every state quantity, for the transforms and the logs).
"""
from __future__ import annotations

import shutil
from pathlib import Path

from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import LazyMemmapStorage, LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs.transforms import Transform

STORAGES = ("memmap", "memory")


class KeepKeys(Transform):
    """Replay-buffer transform: what is written keeps only ``keys`` (those absent are skipped);
    what is sampled passes unchanged."""

    def __init__(self, keys: list[NestedKey]):
        super().__init__()
        self.keys = list(keys)

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict.select(*self.keys, strict=False)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict


def open_replay(cfg, run_dir: Path, saved: dict | None, keys: list[NestedKey]) -> TensorDictReplayBuffer:
    """The run's buffer of ``keys``: empty for a new run (files a run killed before its first
    checkpoint left are removed), or the checkpoint's ``saved`` frames (``replay_state``) for a
    resumed one."""
    if cfg.buffer.storage not in STORAGES:
        raise ValueError(f"buffer.storage={cfg.buffer.storage!r} is unknown; choose one of {', '.join(STORAGES)}")
    if cfg.buffer.storage == "memory":
        return TensorDictReplayBuffer(storage=LazyTensorStorage(cfg.buffer.size), transform=KeepKeys(keys))
    path = Path(run_dir) / "buffer"
    if not saved or not saved["len"]:
        shutil.rmtree(path, ignore_errors=True)
    buffer = TensorDictReplayBuffer(storage=LazyMemmapStorage(cfg.buffer.size, scratch_dir=path / "storage"),
                                    transform=KeepKeys(keys))
    if saved and saved["len"]:
        buffer.loads(path)
        # the checkpoint is the record: the metadata on disk may be newer if a kill fell after its write
        buffer.storage._len = saved["len"]
        buffer.writer.load_state_dict(saved["writer"])
    return buffer


def replay_state(buffer: TensorDictReplayBuffer, run_dir: Path) -> dict:
    """Flush a memmap buffer's metadata and return what the checkpoint keeps of it."""
    if isinstance(buffer.storage, LazyMemmapStorage) and len(buffer):
        buffer.dumps(Path(run_dir) / "buffer")
    return {"len": len(buffer), "writer": buffer.writer.state_dict()}
