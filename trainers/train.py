"""Train SAC-X over planning operators.

    python -m trainers.train task=stack scheduler=planner seed=0 collector.frames=200000
    python -m trainers.train resume=<run_dir>            # continue a run from its last checkpoint

One loop, CleanRL style: a TorchRL collector (one process, several, or Ray actors) runs the
operator env (scheduler inside) with the scheduled operator's head acting; every frame goes into
a replay buffer holding all K operator rewards; after the random warm-up, ``learner.utd`` updates
per frame; evaluation (chained with the planner and per operator, deterministic, fixed seeds) and
checkpoints every N frames; wandb (offline by default) and CSV logs next to the resolved config,
git revision and seed. Last line printed: ``run_dir=<path>``.

Algorithms (``algo=``): ``sacx``, one head per operator, each on its own reward (multi-operator
SAC); ``sac``, flat SAC, one head on the task's own sparse reward; ``bc``, behaviour cloning: the
collector runs the scripted operators and each head learns its operator's demonstrated actions;
``dagger``: the heads act and learn the scripted operators' actions on the states they visit
(``trainers.dagger``). ``demos=scripted`` adds a buffer of scripted-operator episodes sampled into
every batch (``trainers.demos``); ``demos.count_in_budget`` says whether its frames count in
``collector.frames``.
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

from envs.factory import CONF_DIR, make_env, planner_config
from envs.features import head_inputs
from envs.scripted import ScriptedOperators
from rlops.stats import OperatorStats
from rlops.transforms import schedule_of
from trainers import checkpoint as ckpt
from trainers.evaluate import evaluate_policy
from trainers.dagger import ScriptedLabels
from trainers.demos import MixedSampler, load_or_collect
from trainers.loss import MultiOperatorSACLoss, OperatorBCLoss
from trainers.networks import MultiHeadActor, MultiHeadCritic
from trainers.nstep import NStep
from trainers.policy import operator_policy

ALGOS = ("sacx", "sac", "bc", "dagger")
COLLECTORS = ("single", "multisync", "ray")


def env_factory(cfg, num_envs: int = 1, seed: int = 0, scheduler_cfg=None):
    env_cfg = OmegaConf.merge(cfg.env, {"num_envs": num_envs})
    return make_env(cfg.task, env_cfg, scheduler_cfg or cfg.scheduler, cfg.operators, seed=seed)[0]


def check_config(cfg):
    """Refuse, before anything is built, what this trainer cannot run."""
    if cfg.algo not in ALGOS:
        raise ValueError(f"algo={cfg.algo!r} is unknown; choose one of {', '.join(ALGOS)}")
    if cfg.collector.kind not in COLLECTORS:
        raise ValueError(f"collector.kind={cfg.collector.kind!r} is unknown; choose one of {', '.join(COLLECTORS)}")
    if cfg.scheduler.name == "learned" and cfg.collector.kind != "single":
        raise ValueError("scheduler=learned keeps its Q-table in the env, so it needs collector.kind=single "
                         f"(got collector.kind={cfg.collector.kind})")


WORKER_SEED_STRIDE = 10**7     # worker i's envs are seeded this far apart, so workers never share starts
DEMO_SEED_OFFSET = 10**6       # the demonstrations' env is seeded apart from the learner's


def worker_seeds(cfg, frames: int) -> list[int]:
    """One seed per env process: the run's seed plus the (online) frame count the collector starts
    from, then ``WORKER_SEED_STRIDE`` apart per worker; reproducible, and distinct across workers."""
    workers = 1 if cfg.collector.kind == "single" else cfg.collector.workers
    return [cfg.seed + frames + WORKER_SEED_STRIDE * i for i in range(workers)]


def make_collector(cfg, policy, frames: int, remaining: int):
    """The configured TorchRL collector, each worker's envs seeded by ``worker_seeds``."""
    C = cfg.collector
    makes = [partial(env_factory, cfg, 1, seed) for seed in worker_seeds(cfg, frames)]
    warmup = 0 if cfg.algo == "bc" else max(C.warmup_frames - frames, 0)   # bc collects demonstrations only
    kwargs = dict(frames_per_batch=C.frames_per_batch, total_frames=max(remaining, C.frames_per_batch),
                  init_random_frames=warmup)
    if C.kind == "multisync":
        return MultiSyncCollector(makes, policy, **kwargs)
    if C.kind == "ray":      # synchronous: each batch holds one rollout of every Ray collector
        try:
            import ray  # noqa: F401
        except ImportError:
            raise ImportError("collector.kind=ray needs Ray: pip install -e '.[ray]'") from None
        from torchrl.collectors.distributed import RayCollector
        ray_init = {k: v for k, v in C.ray_init.items() if v is not None}
        return RayCollector(makes, policy, num_collectors=C.workers, sync=True, collector_class=Collector,
                            remote_configs={"num_cpus": 1, "num_gpus": 0}, ray_init_config=ray_init, **kwargs)
    return Collector(makes[0], policy, **kwargs)


def make_learner(cfg, task, obs_dim: int, act_dim: int):
    """Actor, loss and optimisers of the configured algorithm: one head per operator, each reading
    its operator's input columns (``envs.features.head_inputs``), or one head for flat SAC."""
    L = cfg.learner
    flat = cfg.algo == "sac"
    K, inputs = (1, None) if flat else (len(task.operators), head_inputs(task))
    actor = MultiHeadActor(obs_dim, act_dim, K, L.hidden, L.activation, head_inputs=inputs)
    if cfg.algo in ("bc", "dagger"):
        loss = OperatorBCLoss(actor)
        return actor, loss, {"actor": torch.optim.Adam(actor.parameters(), lr=L.lr)}
    critic = MultiHeadCritic(obs_dim, act_dim, K, L.hidden, L.activation, head_inputs=inputs)
    loss = MultiOperatorSACLoss(actor, critic, gamma=L.gamma, alpha_init=L.alpha_init,
                                reward_key="task_reward" if flat else "reward", bootstrap_through_task_end=not flat)
    return actor, loss, {"actor": torch.optim.Adam(actor.parameters(), lr=L.lr),
                         "critic": torch.optim.Adam(critic.parameters(), lr=L.lr),
                         "alpha": torch.optim.Adam([loss.log_alpha], lr=L.lr)}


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
    check_config(cfg)
    state = ckpt.load(run_dir, cfg) if cfg.resume else None
    run_dir.mkdir(parents=True, exist_ok=True)
    if state is None:      # a resumed run keeps its files: its config was checked to be the same
        (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
        (run_dir / "run.txt").write_text(f"git_revision={git_revision()}\nseed={cfg.seed}\n")
    torch.manual_seed(cfg.seed)

    probe, task = make_env(cfg.task, cfg.env, cfg.scheduler, cfg.operators, seed=cfg.seed)
    obs_dim, act_dim = probe.observation_spec["operator_obs"].shape[-1], probe.action_spec.shape[-1]
    probe.close()
    L = cfg.learner
    actor, loss, optim = make_learner(cfg, task, obs_dim, act_dim)
    params = [p for group in optim.values() for g in group.param_groups for p in g["params"]]
    policy = operator_policy(actor)
    storage = (LazyMemmapStorage(cfg.buffer.size, scratch_dir=run_dir / "buffer") if cfg.buffer.storage == "memmap"
               else LazyTensorStorage(cfg.buffer.size))
    buffer = TensorDictReplayBuffer(storage=storage)
    demos = (load_or_collect(cfg, partial(env_factory, cfg, 1, cfg.seed + DEMO_SEED_OFFSET), task, obs_dim, run_dir)
             if cfg.demos.frames else None)
    sampler = MixedSampler(buffer, demos, L.batch_size, cfg.demos.ratio)
    demo_frames = len(demos) if demos is not None and cfg.demos.count_in_budget else 0

    frames, updates, run_id = demo_frames, 0, None      # frames: env frames spent, demonstrations counted or not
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
    acting = ScriptedOperators(task, cfg.task.num_cubes) if cfg.algo == "bc" else policy
    relabel = ScriptedLabels(task, cfg.task.num_cubes) if cfg.algo == "dagger" else None
    learning_starts = demo_frames + (L.batch_size if cfg.algo == "bc" else C.warmup_frames)
    collector = make_collector(cfg, acting, frames - demo_frames, remaining)
    with (run_dir / "run.txt").open("a") as f:      # every collector start, so a resumed run's seeds are known too
        f.write(f"collector_seeds@{frames}={','.join(map(str, worker_seeds(cfg, frames - demo_frames)))}\n")
    scheduler = schedule_of(collector.env).scheduler if C.kind == "single" else None
    if state is not None and "scheduler" in state:
        scheduler.load_learned_state(state["scheduler"])
    n_step = NStep(L.n_step, L.gamma)
    stats = OperatorStats(task.operators)
    heads = task.operators if cfg.algo != "sac" else ("task",)
    next_eval = (frames // cfg.eval.every_frames + 1) * cfg.eval.every_frames
    next_ckpt = (frames // cfg.checkpoint.every_frames + 1) * cfg.checkpoint.every_frames
    eval_env = env_factory(cfg, seed=cfg.eval.seed, scheduler_cfg=planner_config())   # chained = with the planner
    bar = tqdm(total=C.frames, initial=frames, desc=f"{cfg.task.name} {cfg.scheduler.name} {cfg.algo}", unit="frame")
    latest, t0 = {}, time.time()

    def checkpoint():
        state = {"config": ckpt.comparable(cfg), "frames": frames, "updates": updates, "wandb_id": logger.id,
                 "models": {"loss": loss.state_dict(), "actor": actor.state_dict()},
                 "optim": {k: o.state_dict() for k, o in optim.items()}, "rng": ckpt.rng_state()}
        if scheduler is not None:
            state["scheduler"] = scheduler.learned_state()
        if cfg.checkpoint.replay_buffer and len(buffer):
            state["buffer"], state["buffer_size"] = buffer[: len(buffer)].to_dict(), len(buffer)
        ckpt.save(run_dir, state)

    for batch in collector if remaining > 0 else []:
        batch = batch.reshape(-1, batch.shape[-1])    # [envs, time] (Ray adds a leading collector dim)
        for t in range(batch.shape[-1]):
            step = batch[..., t]
            stats.update(step["operator"], step["sched_steps"] == 0, step["next", "operator_success"])
        n = batch.numel()
        frames += n
        buffer.extend(n_step(batch if relabel is None else relabel(batch)))
        row = {}
        if frames >= learning_starts:
            for _ in range(max(int(n * L.utd), 1)):
                out = loss(sampler.sample())
                for opt in optim.values():
                    opt.zero_grad()
                sum(v for k, v in out.items() if k.startswith("loss_")).backward()
                torch.nn.utils.clip_grad_norm_(params, L.grad_clip)
                for opt in optim.values():
                    opt.step()
                if hasattr(loss, "update_target"):
                    loss.update_target(L.tau)
                updates += 1
            row.update({f"loss/{k}": v.item() for k, v in out.items() if k.startswith("loss_")})
            for key, values in out["per_operator"].items():
                row.update({f"{key}/{name}": v for name, v in zip(heads, values.tolist())})
            if acting is policy:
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
            trials = cfg.eval.operator_trials if cfg.algo != "sac" else 0     # flat SAC has no operator heads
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
