"""Export a run as its config and actor weights only: a small file that ``trainers.evaluate``
loads like a run directory (no critic, optimiser, replay or RNG state).

    python -m trainers.export checkpoint=runs/<run> out=bench/policies/stack.pt
"""
from __future__ import annotations

import sys
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig

from envs.factory import CONF_DIR
from trainers import checkpoint as ckpt
from trainers.runs import quote_paths


def export(checkpoint: Path, out: Path) -> Path:
    state = ckpt.load(checkpoint)
    policy = {"config": state["config"], "obs_version": state.get("obs_version", 1),
              "frames": state["frames"], "updates": state["updates"], "actor_args": state["actor_args"],
              "models": {"actor": {k: v.clone() for k, v in state["models"]["actor"].items()}}}
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(policy, out)
    return out


@hydra.main(config_path=str(CONF_DIR), config_name="export", version_base="1.3")
def main(cfg: DictConfig) -> None:
    if cfg.checkpoint is None or cfg.out is None:
        raise ValueError("checkpoint=<run_dir or checkpoint.pt> and out=<file.pt> are required")
    out = export(Path(cfg.checkpoint), Path(cfg.out))
    print(f"policy={out} bytes={out.stat().st_size}")


if __name__ == "__main__":
    sys.argv = quote_paths(sys.argv)
    main()
