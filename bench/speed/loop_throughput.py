"""Training-loop speed: short jobs of a recipe (``conf/experiment/<experiment>.yaml``), run as given
and with other overrides, one job after the other (alone: nothing else should share the cores).

    python bench/speed/loop_throughput.py variant="collector.kind=async collector.workers=1 learner.threads=1"
    python bench/speed/loop_throughput.py experiment=stack_demos rounds=2 variant="learner.critic_layer_norm=true"

Each job: the recipe (``experiment``, default ``stack_rl``) with 1 k random frames, then up to
``frames`` at its own updates per frame (a recipe with demonstrations collects 1 k of them first).
A job's speed is the median frames/s of its batches after the warm-up (``frames_per_s`` in its
``metrics.csv``), with the median milliseconds per frame its batches spent collecting and learning
(``time/collect_s``, ``time/learn_s``); the jobs alternate baseline, variant, ... for ``rounds``. Last line:
``fps_ratio=<variant / baseline>`` (medians over the rounds).
"""
from __future__ import annotations

import csv
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from hydra import compose, initialize_config_dir

from bench.common import options
from envs.factory import CONF_DIR

DEMOS, WARMUP = 1000, 1000


def job(experiment: str, overrides: list[str], frames: int, run_dir: Path) -> tuple[float, float, float]:
    """Median frames/s of the job's batches after the warm-up, and their median ms per frame collecting
    and learning."""
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=[f"experiment={experiment}", *overrides])
    demos, per_batch = cfg.demos.frames, cfg.collector.frames_per_batch
    cmd = [sys.executable, "-m", "trainers.train", f"experiment={experiment}", f"collector.warmup_frames={WARMUP}",
           f"collector.frames={frames}", "eval.every_frames=1000000", "checkpoint.every_frames=1000000",
           *([f"demos.frames={DEMOS}"] if demos else []), *overrides, f"hydra.run.dir={run_dir}"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    batches = {}
    with (run_dir / "metrics.csv").open() as f:
        for r in csv.DictReader(f):
            if int(r["frames"]) > DEMOS + WARMUP:
                batches.setdefault(r["metric"], []).append(float(r["value"]))
    per_frame_ms = lambda key: 1e3 * statistics.median(batches[key]) / per_batch
    return statistics.median(batches["frames_per_s"]), per_frame_ms("time/collect_s"), per_frame_ms("time/learn_s")


def main():
    # variant, baseline: overrides, space-separated (baseline default: the recipe as it is);
    # frames: each job's frames, demonstrations included
    args = options(__doc__, {"variant": "", "baseline": "", "experiment": "stack_rl", "frames": 6000, "rounds": 1})
    speeds = {"baseline": [], "variant": []}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for name, overrides in (("baseline", args.baseline), ("variant", args.variant)):
                fps, collect, learn = job(args.experiment, overrides.split(), args.frames, Path(tmp) / f"{name}{r}")
                speeds[name].append(fps)
                print(f"round {r} {name} ({overrides or 'recipe'}): {fps:.1f} frames/s; per frame {collect:.1f} ms "
                      f"collecting, {learn:.1f} ms learning", flush=True)
    base, var = (statistics.median(speeds[k]) for k in ("baseline", "variant"))
    print(f"baseline_fps={base:.1f} variant_fps={var:.1f} fps_ratio={var / base:.2f}")


if __name__ == "__main__":
    main()
