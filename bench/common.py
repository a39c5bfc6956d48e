"""What the bench scripts share: one command-line style, Hydra's ``key=value`` overrides, and timing.

    python bench/speed/env_throughput.py steps=600 batch=8
    python bench/learning/learning_chained.py experiment=stack_rl seed=1 episodes=50   # its own keys, then the
                                                                                        # training config's
Benchmarks print ratios against a baseline timed in the same run, in turn with it: this machine's
speed drifts by more than most changes gain.
"""
from __future__ import annotations

import shutil
import statistics
import sys
import time
from pathlib import Path

from omegaconf import OmegaConf


class OptionError(SystemExit):
    """A bench script's argument it does not know; the message names the known ones."""


def options(doc: str, defaults: dict, passthrough: bool = False, argv: list[str] | None = None):
    """The script's options: ``defaults`` overridden by the ``key=value`` arguments. ``--help`` prints
    ``doc``. With ``passthrough`` the arguments that are not the script's own come back as a list,
    Hydra overrides of the training config (which refuses a typo there); without, they are refused.
    A default of ``"???"`` (OmegaConf's missing value) is required: reading it unset names it.
    Returns ``cfg`` or, with ``passthrough``, ``(cfg, overrides)``."""
    argv = sys.argv[1:] if argv is None else argv
    if {"-h", "--help"} & set(argv):
        print(doc)
        raise SystemExit(0)
    own, rest = [], []
    for arg in argv:
        key = arg.split("=", 1)[0].split(".")[0]       # curves.<label>=<dir> is one of key ``curves``
        if "=" not in arg or key.startswith("-"):
            raise OptionError(f"{arg!r}: arguments are key=value (Hydra's override style); "
                              f"this script's keys: {', '.join(defaults)}")
        (own if key in defaults else rest).append(arg)
    if rest and not passthrough:
        raise OptionError(f"unknown option(s) {', '.join(a.split('=', 1)[0] for a in rest)}; "
                          f"this script's keys: {', '.join(defaults)}")
    cfg = OmegaConf.merge(OmegaConf.create(defaults), OmegaConf.from_dotlist(own))
    return (cfg, rest) if passthrough else cfg


class Stopwatch:
    """Wall time in seconds: ``t = Stopwatch()`` then ``t.s`` (since then), or ``with Stopwatch() as t:``
    then ``t.s`` (the block's)."""

    def __init__(self):
        self.t0, self.stopped = time.perf_counter(), None

    @property
    def s(self) -> float:
        return (self.stopped or time.perf_counter()) - self.t0

    def __enter__(self) -> Stopwatch:
        self.t0, self.stopped = time.perf_counter(), None
        return self

    def __exit__(self, *exc):
        self.stopped = time.perf_counter()


def median_seconds_in_turn(steps: list, repeats: int, warmup: int = 3) -> list[float]:
    """Each callable's median wall time per call, timed in turn (``a, b, a, b, ...``) so a machine
    whose speed drifts slows every variant alike."""
    for step in steps:
        for _ in range(warmup):
            step()
    times = [[] for _ in steps]
    for _ in range(repeats):
        for step, out in zip(steps, times):
            with Stopwatch() as t:
                step()
            out.append(t.s)
    return [statistics.median(t) for t in times]


def train_or_reuse(cfg, run_dir, skip_train: bool) -> float:
    """Train ``cfg`` into ``run_dir`` (or, with ``skip_train``, keep the run already there) and return
    its training wall time in seconds (a kept run's: its first file to its last checkpoint)."""
    from trainers import checkpoint as ckpt
    from trainers.train import train
    if skip_train:
        return (run_dir / ckpt.CHECKPOINT).stat().st_mtime - (run_dir / "run.txt").stat().st_mtime
    with Stopwatch() as training:
        train(cfg, run_dir)
    return training.s


RECORDS = Path(__file__).resolve().parent / "runs"
RECORDED_FILES = ("config.yaml", "run.txt", "metrics.csv")


def record(run_dir: Path, lines: list[str]) -> Path:
    """Copy a finished run's small files and its final evaluation (``lines``, as
    ``evaluation.txt``) to ``bench/runs/<run name>/``: curves and tables redraw without ``runs/``."""
    out = RECORDS / Path(run_dir).name
    out.mkdir(parents=True, exist_ok=True)
    for name in RECORDED_FILES:
        shutil.copy2(Path(run_dir) / name, out / name)
    (out / "evaluation.txt").write_text("\n".join(lines) + "\n")
    return out
