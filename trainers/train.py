"""Train SAC-X over planning operators.

    python -m trainers.train task=stack scheduler=planner seed=0 collector.frames=200000
    python -m trainers.train resume=<run_dir>            # continue a run from its last checkpoint

One loop, CleanRL style: a TorchRL collector runs the operator env (scheduler inside) with the
scheduled operator's head acting; every frame goes into a replay buffer holding all K operator
rewards; after the random warm-up, ``learner.utd`` updates per frame of the multi-operator SAC
loss; evaluation (chained and per operator, deterministic, fixed seeds) and checkpoints every N
frames; wandb (offline by default) and CSV logs next to the resolved config, git revision and seed.
Last line printed: ``run_dir=<path>``.
"""
from __future__ import annotations

import csv
import subprocess
import time
from functools import partial
from pathlib import Path

import hydra
import torch
from tensordict import TensorDict
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector, MultiSyncCollector
from torchrl.data import LazyMemmapStorage, LazyTensorStorage, TensorDictReplayBuffer
from tqdm import tqdm

from envs.factory import CONF_DIR, make_env
from rlops.stats import OperatorStats
from trainers import checkpoint as ckpt
from trainers.evaluate import evaluate_policy
from trainers.loss import MultiOperatorSACLoss
from trainers.networks import MultiHeadActor, MultiHeadCritic
from trainers.policy import operator_policy

ALGOS = ("sacx", "sac")     # sac: flat SAC, one head on the task's own (sparse) reward


def env_factory(cfg, num_envs: int = 1, seed: int = 0):
    env_cfg = OmegaConf.merge(cfg.env, {"num_envs": num_envs})
    return make_env(cfg.task, env_cfg, cfg.scheduler, cfg.operators, seed=seed)[0]


def git_revision() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              cwd=CONF_DIR.parent, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


class Logger:
    """wandb (offline unless asked) and ``metrics.csv`` in long form (frames, metric, value), whose
    columns stay fixed however many metrics a row has."""

    def __init__(self, run_dir: Path, cfg, run_id: str | None):
        import wandb
        self.run = wandb.init(project=cfg.logging.project, dir=str(run_dir), mode=cfg.logging.wandb_mode,
                              config=ckpt.comparable(cfg), id=run_id, resume="allow",
                              name=run_dir.name)
        self.path = run_dir / "metrics.csv"

    @property
    def id(self) -> str:
        return self.run.id

    def log(self, frames: int, row: dict):
        row = {k: float(v) for k, v in row.items()}
        self.run.log(row, step=frames)
        new = not self.path.exists()
        with self.path.open("a", newline="") as f:
            w = csv.writer(f)
            if new:
                w.writerow(["frames", "metric", "value"])
            w.writerows([frames, k, v] for k, v in row.items())

    def close(self):
        self.run.finish()


def train(cfg: DictConfig, run_dir: Path) -> Path:
    if cfg.algo not in ALGOS:
        raise ValueError(f"algo={cfg.algo!r} is not built yet; choose one of {', '.join(ALGOS)}")
    state = ckpt.load(run_dir, cfg) if cfg.resume else None
    run_dir.mkdir(parents=True, exist_ok=True)
    if state is None:      # a resumed run keeps its files: its config was checked to be the same
        (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
        (run_dir / "run.txt").write_text(f"git_revision={git_revision()}\nseed={cfg.seed}\n")
    torch.manual_seed(cfg.seed)

    probe, task = make_env(cfg.task, cfg.env, cfg.scheduler, cfg.operators, seed=cfg.seed)
    K = len(task.operators) if cfg.algo == "sacx" else 1
    obs_dim, act_dim = probe.observation_spec["operator_obs"].shape[-1], probe.action_spec.shape[-1]
    probe.close()
    L = cfg.learner
    actor = MultiHeadActor(obs_dim, act_dim, K, L.hidden, L.activation)
    critic = MultiHeadCritic(obs_dim, act_dim, K, L.hidden, L.activation)
    loss = MultiOperatorSACLoss(actor, critic, gamma=L.gamma, alpha_init=L.alpha_init,
                                reward_key="reward" if cfg.algo == "sacx" else "task_reward")
    optim = {"actor": torch.optim.Adam(actor.parameters(), lr=L.lr),
             "critic": torch.optim.Adam(critic.parameters(), lr=L.lr),
             "alpha": torch.optim.Adam([loss.log_alpha], lr=L.lr)}
    policy = operator_policy(actor)
    storage = (LazyMemmapStorage(cfg.buffer.size, scratch_dir=run_dir / "buffer") if cfg.buffer.storage == "memmap"
               else LazyTensorStorage(cfg.buffer.size))
    buffer = TensorDictReplayBuffer(storage=storage, batch_size=L.batch_size)

    frames, updates, run_id = 0, 0, None
    if state is not None:
        loss.load_state_dict(state["models"]["loss"])
        for name, opt in optim.items():
            opt.load_state_dict(state["optim"][name])
        ckpt.set_rng_state(state["rng"])
        frames, updates, run_id = state["frames"], state["updates"], state["wandb_id"]
        if "buffer" in state:
            buffer.extend(TensorDict(state["buffer"], batch_size=[state["buffer_size"]]))
    logger = Logger(run_dir, cfg, run_id)

    C = cfg.collector
    remaining = max(C.frames - frames, 0)
    make = partial(env_factory, cfg, 1, cfg.seed + frames)
    kwargs = dict(frames_per_batch=C.frames_per_batch, total_frames=max(remaining, C.frames_per_batch),
                  init_random_frames=max(C.warmup_frames - frames, 0))
    collector = (MultiSyncCollector([make] * C.workers, policy, **kwargs) if C.kind == "multisync"
                 else Collector(make, policy, **kwargs))
    stats = OperatorStats(task.operators)
    next_eval = (frames // cfg.eval.every_frames + 1) * cfg.eval.every_frames
    next_ckpt = (frames // cfg.checkpoint.every_frames + 1) * cfg.checkpoint.every_frames
    eval_env = env_factory(cfg, seed=cfg.eval.seed)
    bar = tqdm(total=C.frames, initial=frames, desc=f"{cfg.task.name} {cfg.scheduler.name}", unit="frame")
    latest, t0 = {}, time.time()

    def checkpoint():
        state = {"config": ckpt.comparable(cfg), "frames": frames, "updates": updates, "wandb_id": logger.id,
                 "models": {"loss": loss.state_dict(), "actor": actor.state_dict()},
                 "optim": {k: o.state_dict() for k, o in optim.items()}, "rng": ckpt.rng_state()}
        if cfg.checkpoint.replay_buffer and len(buffer):
            state["buffer"], state["buffer_size"] = buffer[: len(buffer)].to_dict(), len(buffer)
        ckpt.save(run_dir, state)

    for batch in collector if remaining > 0 else []:
        for t in range(batch.shape[-1]):               # batch is [envs, time]
            step = batch[..., t]
            stats.update(step["operator"], step["sched_steps"] == 0, step["next", "operator_success"])
        batch = batch.reshape(-1)
        n = batch.numel()
        frames += n
        buffer.extend(batch)
        row = {}
        if frames >= C.warmup_frames:
            for _ in range(max(int(n * L.utd), 1)):
                out = loss(buffer.sample())
                for opt in optim.values():
                    opt.zero_grad()
                (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
                torch.nn.utils.clip_grad_norm_(list(actor.parameters()) + list(critic.parameters()), L.grad_clip)
                for opt in optim.values():
                    opt.step()
                loss.update_target(L.tau)
                updates += 1
            row.update({f"loss/{k}": out[k].item() for k in ("loss_actor", "loss_qvalue", "loss_alpha")})
            for k, name in enumerate(task.operators[:K] if K > 1 else ["task"]):
                row[f"alpha/{name}"] = out["alpha"][k].item()
                row[f"q/{name}"] = out["q_mean"][k].item()
                row[f"entropy/{name}"] = out["entropy"][k].item()
            collector.update_policy_weights_()
        summary = stats.summary()
        for name, s in summary.items():
            if s["runs"]:
                row[f"train/runs/{name}"], row[f"train/effect/{name}"] = s["runs"], s["success_rate"]
                row[f"train/steps/{name}"] = s["mean_steps"]
        stats = OperatorStats(task.operators)
        row["frames_per_s"] = (frames - bar.n) / max(time.time() - t0, 1e-9)
        t0 = time.time()
        if frames >= next_eval:
            trials = cfg.eval.operator_trials if K > 1 else 0     # flat SAC has no operator heads
            latest = evaluate_policy(eval_env, task, policy, cfg.eval.episodes, trials, cfg.eval.seed)
            row.update({f"eval/{k}": v for k, v in latest.items()})
            next_eval += cfg.eval.every_frames
        logger.log(frames, row)
        bar.update(frames - bar.n)
        bar.set_postfix(fps=f"{row['frames_per_s']:.0f}", chained=f"{latest.get('chained_success', float('nan')):.2f}")
        if frames >= next_ckpt:
            checkpoint()
            next_ckpt += cfg.checkpoint.every_frames
    collector.shutdown()
    checkpoint()
    bar.close()
    logger.close()
    return run_dir


@hydra.main(config_path=str(CONF_DIR), config_name="train", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run_dir = Path(cfg.resume) if cfg.resume else Path(HydraConfig.get().runtime.output_dir)
    train(cfg, run_dir)
    print(f"run_dir={run_dir}")


if __name__ == "__main__":
    main()
