"""Frames/s against Ray collector workers, collection alone and with the recipe's updates, beside the
single-process loop measured in the same run (alone: nothing else should share the cores).

    python bench/speed/ray_throughput.py                      # workers 1, 2, 4 on experiment=stack_rl
    python bench/speed/ray_throughput.py workers="[1,2]" frames=4000

Each job is ``bench/speed/loop_throughput.py``'s (a short ``trainers.train`` run, its speed the median
frames/s of its batches after the first 2 k frames): ``collect`` runs every frame as a random warm-up
(no update: what the envs and the transport deliver), ``train`` the recipe's own updates after a
1 k warm-up. ``per_core`` divides by the cores the job keeps busy (workers, plus the learner's for
``train``), capped at the machine's: what one more worker-core buys, to size a bigger machine.
Lines ``<mode> <collector> fps=<x> vs_single=<ratio> per_core=<y>``.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from bench.common import options
from bench.speed.loop_throughput import job

MODES = {"collect": ["collector.warmup_frames=1000000000"], "train": []}


def main():
    args = options(__doc__, {"experiment": "stack_rl", "workers": [1, 2, 4], "frames": 5000})
    cores = os.cpu_count()
    with tempfile.TemporaryDirectory() as tmp:
        for mode, extra in MODES.items():
            single = job(args.experiment, [*extra, "learner.threads=1"], args.frames, Path(tmp) / f"{mode}-single")
            print(f"{mode} single fps={single:.1f} vs_single=1.00 per_core={single:.1f}", flush=True)   # one process, one thread
            for w in args.workers:
                fps = job(args.experiment, [*extra, "collector.kind=ray", f"collector.workers={w}",
                                            f"collector.ray_init.num_cpus={max(w, cores)}", "learner.threads=1"],
                          args.frames, Path(tmp) / f"{mode}-ray{w}")
                busy = min(w + (mode == "train"), cores)
                print(f"{mode} ray_workers={w} fps={fps:.1f} vs_single={fps / single:.2f} per_core={fps / busy:.1f}",
                      flush=True)


if __name__ == "__main__":
    main()
