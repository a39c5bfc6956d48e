"""Where a run lives, and whether to start, continue or skip it.

A run is named by what it is, ``<task>-<scheduler>-<algo>-s<seed>`` (``run_name``; an experiment
names its runs ``<experiment>-<scheduler>-<algo>-s<seed>``) then the
command's other overrides (Hydra's ``override_dirname``, cut and hashed past 100 characters), and lives in ``runs/<name>``, for a
single run and a sweep's job alike; wandb shows the same name. ``resume`` says what to do there:

- ``null``: start a new run; a directory that already holds a checkpoint is refused, so a
  repeated command never overwrites a run;
- ``auto``: continue from the checkpoint if there is one, skip a run that reached its frames,
  else start: re-running a crashed ``-m`` sweep finishes its unfinished jobs and skips the rest;
- a run directory: continue that run (it must hold a checkpoint).
"""
from __future__ import annotations

import hashlib
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf, open_dict

from envs.factory import CONF_DIR
from trainers import checkpoint as ckpt

FINISHED = "finished"


SUFFIX_CHARS = 100     # a longer list of overrides is cut and hashed: a path component holds 255 bytes


def _suffix(override_dirname: str) -> str:
    if len(override_dirname) > SUFFIX_CHARS:
        digest = hashlib.sha1(override_dirname.encode()).hexdigest()[:8]
        override_dirname = f"{override_dirname[:SUFFIX_CHARS - 9]}-{digest}"
    return f"_{override_dirname}" if override_dirname else ""


OmegaConf.register_new_resolver("rlops.suffix", _suffix, replace=True)     # used by conf/train.yaml's hydra dirs

PATH_KEYS = ("checkpoint", "out", "resume", "demos.path", "hydra.run.dir", "hydra.sweep.dir")


def quote_paths(argv: list[str]) -> list[str]:
    """``argv`` with each path override whose value holds ``=`` quoted for Hydra: run names carry
    their overrides (``runs/<name>_env.rewards=rlops_withdraw``), which Hydra's grammar would refuse
    unquoted ("mismatched input '='"), so a run directory is passed as it is printed."""
    def quoted(arg: str) -> str:
        key, sep, value = arg.partition("=")
        if sep and key.lstrip("+~") in PATH_KEYS and "=" in value and value[:1] not in "'\"" and "'" not in value:
            return f"{key}='{value}'"
        return arg
    return [argv[0], *map(quoted, argv[1:])]


def compose_run(overrides: list[str]):
    """The training config of ``overrides`` outside ``@hydra.main`` (a benchmark's own runs), and the
    name ``python -m trainers.train <overrides>`` gives its run: ``(cfg, name)``, ``cfg`` without
    its ``hydra`` node."""
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=overrides, return_hydra_config=True)
    name = Path(cfg.hydra.run.dir).name
    with open_dict(cfg):
        del cfg.hydra
    return cfg, name


class RunExistsError(RuntimeError):
    """A new run was asked for in a directory that already holds one."""


def run_dir_of(cfg) -> Path:
    """The directory of the run a Hydra job trains: ``resume=<dir>``, else the job's output dir."""
    if cfg.resume not in (None, "auto"):
        return Path(cfg.resume)
    return Path(HydraConfig.get().runtime.output_dir)


def overrides() -> list[str]:
    """The command's task overrides (wandb tags), those the run name already says left out."""
    if not HydraConfig.initialized():
        return []
    named = ("experiment", "task", "scheduler", "algo", "seed", "resume")
    return [o for o in HydraConfig.get().overrides.task if o.split("=", 1)[0].lstrip("+~") not in named]


def starting_state(cfg, run_dir: Path):
    """None to start a new run, the checkpoint's state to continue one, or ``FINISHED``."""
    found = (Path(run_dir) / ckpt.CHECKPOINT).is_file()
    if cfg.resume is None:
        if found:
            raise RunExistsError(f"{run_dir} already holds a run; pass resume=auto to continue it (or skip it "
                                 "if finished), or start another with a different seed or run_name=<name>")
        return None
    if cfg.resume == "auto" and not found:
        return None
    state = ckpt.load(run_dir, cfg)          # refuses a checkpoint of another config
    if cfg.resume == "auto" and state["frames"] >= cfg.collector.frames:
        return FINISHED
    return state
