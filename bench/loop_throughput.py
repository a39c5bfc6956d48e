"""Training-loop speed: one short STACK job of the chained recipe, run as given and with other
overrides, one job after the other (alone: nothing else should share the cores).

    python bench/loop_throughput.py "collector.kind=async collector.workers=1 learner.threads=1"
    python bench/loop_throughput.py --rounds 2 "learner.critic_layer_norm=true"

Each job: the demo-guided STACK recipe (``experiment=stack_demos``) with 1 k demonstrations, 1 k random frames,
then 4 k frames at one update per frame (``--frames``). A job's speed is the median frames/s of
its batches after the warm-up (``frames_per_s`` in its ``metrics.csv``); the jobs alternate
baseline, variant, ... for ``--rounds``. Last line: ``fps_ratio=<variant / baseline>`` (medians over
the rounds).
"""
from __future__ import annotations

import argparse
import csv
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

DEMOS, WARMUP = 1000, 1000


def job(overrides: list[str], frames: int, run_dir: Path) -> float:
    """Median frames/s of the job's batches after the warm-up."""
    cmd = [sys.executable, "-m", "trainers.train", "experiment=stack_demos", f"demos.frames={DEMOS}",
           f"collector.warmup_frames={WARMUP}", f"collector.frames={frames}",
           "eval.every_frames=1000000", "checkpoint.every_frames=1000000", *overrides, f"hydra.run.dir={run_dir}"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    with (run_dir / "metrics.csv").open() as f:
        fps = [float(r["value"]) for r in csv.DictReader(f)
               if r["metric"] == "frames_per_s" and int(r["frames"]) > DEMOS + WARMUP]
    return statistics.median(fps)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("variant", help="the variant's overrides, space-separated")
    ap.add_argument("--baseline", default="", help="the baseline's overrides (default: the recipe as it is)")
    ap.add_argument("--frames", type=int, default=6000, help="each job's frames, demonstrations included")
    ap.add_argument("--rounds", type=int, default=1)
    args = ap.parse_args()
    speeds = {"baseline": [], "variant": []}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for name, overrides in (("baseline", args.baseline), ("variant", args.variant)):
                fps = job(overrides.split(), args.frames, Path(tmp) / f"{name}{r}")
                speeds[name].append(fps)
                print(f"round {r} {name} ({overrides or 'recipe'}): {fps:.1f} frames/s", flush=True)
    base, var = (statistics.median(speeds[k]) for k in ("baseline", "variant"))
    print(f"baseline_fps={base:.1f} variant_fps={var:.1f} fps_ratio={var / base:.2f}")


if __name__ == "__main__":
    main()
