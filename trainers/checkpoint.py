"""Checkpoints that resume a run exactly and refuse what does not belong to it: another config,
or policy inputs of another meaning (``obs_version``; evaluating such a policy only warns).

A checkpoint holds tensors and plain Python values only, and is read with
``torch.load(weights_only=True)``: loading never unpickles arbitrary objects.
"""
from __future__ import annotations

import copy
import random
import warnings
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from envs.features import OPERATOR_OBS_VERSION

CHECKPOINT = "checkpoint.pt"


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used; the message says why and what to do."""


def rng_state() -> dict:
    np_state = np.random.get_state()
    return {"torch": torch.get_rng_state(), "numpy_keys": torch.from_numpy(np_state[1].astype(np.int64)),
            "numpy_pos": int(np_state[2]), "python": random.getstate()}


def set_rng_state(state: dict):
    torch.set_rng_state(state["torch"])
    np.random.set_state(("MT19937", state["numpy_keys"].numpy().astype(np.uint32), state["numpy_pos"], 0, 0.0))
    random.setstate(state["python"])


HOW_NOT_WHAT = ("learner.threads", "learner.device")    # may change on resume: the same run, run elsewhere
HOW_LONG = ("collector.frames",)                        # may change on resume: the same run, continued further
ADDED_SINCE = {"learner.critic_layer_norm": False, "learner.crossq": False, "learner.policy_delay": 1, "collector.envs": 1, "task_mix": None, "env.undo_penalty": 0.0,
               "env.scene_objects": 0, "learner.scene_inputs": None, "learner.target_entropy": None, "learner.heads": None,
               "exploration": {"hold": {"operators": [], "dims": [3], "prob": 0.05, "steps": 5}}}   # options added later: what a checkpoint without one ran


def comparable(cfg) -> dict:
    """The config a checkpoint must match: everything but whether to resume and how many threads
    or which device run it (a paired run may continue alone, a CPU run on a GPU)."""
    c = OmegaConf.to_container(cfg, resolve=True) if not isinstance(cfg, dict) else copy.deepcopy(cfg)
    c.pop("resume", None)
    for key in HOW_NOT_WHAT:
        group, name = key.split(".")
        c.get(group, {}).pop(name, None)
    return c


def resume_diff(cfg, saved: dict) -> list[str]:
    """What keeps ``cfg`` from resuming a checkpoint saved with config ``saved``: every difference but
    threads, device and how many frames the run aims at (a stopped run may be continued to more)."""
    now, then = comparable(cfg), comparable(saved)
    for c in (now, then):
        for key in HOW_LONG:
            group, name = key.split(".")
            c.get(group, {}).pop(name, None)
    return config_diff(now, then)


def config_diff(a: dict, b: dict, prefix: str = "") -> list[str]:
    out = []
    for k in sorted(set(a) | set(b)):
        va, vb = a.get(k, "<missing>"), b.get(k, "<missing>")
        if isinstance(va, dict) and isinstance(vb, dict):
            out += config_diff(va, vb, f"{prefix}{k}.")
        elif va != vb:
            out.append(f"{prefix}{k}: checkpoint {vb!r}, now {va!r}")
    return out


def actor_args_from_weights(weights: dict, learner: dict) -> dict:
    """``MultiHeadActor``'s constructor arguments of a checkpoint that predates ``actor_args``."""
    heads, _, two_a = weights["head2.weight"].shape
    return {"obs_dim": weights["inputs.masks"].shape[1], "action_dim": two_a // 2, "num_operators": heads,
            "hidden": learner["hidden"], "act": learner["activation"],
            "head_inputs": weights["inputs.masks"][weights["inputs.group_of"]].bool()}


def save(run_dir: Path, state: dict):
    """Atomically replace the run's checkpoint (a crash mid-write keeps the previous one)."""
    path = run_dir / CHECKPOINT
    tmp = path.with_suffix(".tmp")
    torch.save(state, tmp)
    tmp.replace(path)


def load(path: Path, cfg=None) -> dict:
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}; pass a run directory written by trainers.train")
    try:
        state = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as exc:
        raise CheckpointError(f"{path} is not a readable rlops checkpoint ({type(exc).__name__}: {exc}); "
                              "it may be truncated or from another program") from exc
    if not isinstance(state, dict) or "config" not in state or "models" not in state:
        raise CheckpointError(f"{path} is not an rlops checkpoint (no config or models in it)")
    for key, value in ADDED_SINCE.items():
        *group, name = key.split(".")
        (state["config"].get(group[0], {}) if group else state["config"]).setdefault(name, value)
    if "actor_args" not in state and "actor" in state["models"]:   # written before checkpoints kept them
        state["actor_args"] = actor_args_from_weights(state["models"]["actor"], state["config"]["learner"])
    version = state.get("obs_version", 1)          # checkpoints before the field read version 1
    if version != OPERATOR_OBS_VERSION:
        what = (f"{path} was trained on policy inputs of version {version}, and this rlops reads version "
                f"{OPERATOR_OBS_VERSION} (envs/features.py: OPERATOR_OBS_VERSION): some columns mean another thing")
        if cfg is not None:      # resuming would train on replay data of both meanings
            raise CheckpointError(f"{what}. Start a new run, or resume with the rlops revision that wrote it")
        warnings.warn(f"{what}; its success may differ from what it scored in training", stacklevel=2)
    if cfg is not None:
        diff = resume_diff(cfg, state["config"])
        if diff:
            raise CheckpointError(f"{path} was written by another config; resume with the same overrides, "
                                  "or start a new run. Differences:\n  " + "\n  ".join(diff))
    return state
