"""Train SAC-X over planning operators.

    python -m trainers.train task=stack scheduler=planner seed=0 collector.frames=200000
    python -m trainers.train task=stack seed=0 resume=auto  # continue runs/stack-planner-sacx-s0 (skip if done)
    python -m trainers.train -m seed=0,1,2 resume=auto     # a sweep; the same command again finishes a crashed one

Two halves, as TorchRL's ``sota-implementations/sac`` reads: ``build`` makes the run's parts from
its config (learner, replay and demonstrations, collector, evaluation env, logger, restored from
the checkpoint when resuming); ``train`` runs one loop over them, CleanRL style. A TorchRL
collector (in this process, in env processes in step with the loop or stepping while it updates,
or Ray actors) runs the operator env (scheduler inside) with the scheduled operator's head acting;
every frame goes into a replay buffer holding all K operator rewards; after the warm-up,
``learner.utd`` updates per frame; evaluation (chained with the planner and per operator,
deterministic, fixed seeds) and checkpoints every N frames; wandb (offline by default) and CSV
logs next to the resolved config, git revision and seed. Last line printed: ``run_dir=<path>``.
Each concern has its module: the learner on its device (``trainers.learner``), the replay buffer
a resumed run finds again (``trainers.replay``), the logs (``trainers.logs``), the run's name and
resume mode (``trainers.runs``).

Algorithms (``algo=``, one record each in ``trainers.algorithms``): ``sacx``, one head per
operator, each on its own reward (multi-operator SAC); ``sac``, flat SAC, one head on the task's
own sparse reward; ``bc``, behaviour cloning: the collector runs the scripted operators and each
head learns its operator's demonstrated actions; ``dagger``: the heads act and learn the scripted
operators' actions on the states they visit (``trainers.dagger``). ``demos=scripted`` adds a
buffer of scripted-operator episodes sampled into every batch (``trainers.demos``);
``demos.count_in_budget`` says whether its frames count in ``collector.frames``.
"""
from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig, OmegaConf
from tensordict.nn import TensorDictSequential
from torchrl.data import TensorDictReplayBuffer
from torchrl.modules import ProbabilisticActor
from tqdm import tqdm

from envs.factory import CONF_DIR, load_task, make_env, planner_config
from envs.features import OPERATOR_OBS_VERSION, head_inputs
from envs.scripted import ScriptedOperators
from rlops.exploration import HeldActionNoise
from rlops.modules import operator_policy
from rlops.nstep import NStep
from rlops.planner import Planner
from rlops.stats import OperatorStats
from rlops.symbolic import SymbolicTask
from rlops.transforms import schedule_of
from trainers import checkpoint as ckpt, runs
from trainers.algorithms import Algorithm, algorithm
from trainers.collectors import (COLLECTORS, check_mix, collector_seeds, task_configs,
                                 training_collector)
from trainers.dagger import ScriptedLabels
from trainers.demos import MixedSampler, load_or_collect
from trainers.evaluate import evaluate_policy
from trainers.learner import Learner
from trainers.logs import RunLogger
from trainers.replay import open_replay, replay_state

def check_config(cfg):
    """Refuse, before anything is built, what this trainer cannot run."""
    algo = algorithm(cfg.algo)
    if cfg.collector.kind not in COLLECTORS:
        raise ValueError(f"collector.kind={cfg.collector.kind!r} is unknown; choose one of {', '.join(COLLECTORS)}")
    if cfg.scheduler.name == "learned" and cfg.collector.kind != "single":
        raise ValueError("scheduler=learned keeps its Q-table in the env, so it needs collector.kind=single "
                         f"(got collector.kind={cfg.collector.kind})")
    if cfg.learner.scene_inputs is not None and not cfg.env.scene_objects:
        raise ValueError(f"learner.scene_inputs={list(cfg.learner.scene_inputs)} needs a scene to read: set "
                         "env.scene_objects=M (M > 0), or learner.scene_inputs=null")
    check_mix(cfg, algo)


def heads_of(cfg, *tasks) -> tuple[tuple[str, ...], torch.Tensor | None, tuple[int, ...] | None]:
    """The heads the run's algorithm has, the observation columns each reads
    (``envs.features.head_inputs``, over all the tasks it trains on; the motion columns unless
    ``learner.motion_inputs`` or the algorithm's default hides them; the scene's columns to the heads
    of ``learner.scene_inputs``), and those it trains
    (``learner.heads``; None: all)."""
    algo = algorithm(cfg.algo)
    heads = algo.head_names(tasks[0].operators)
    if not algo.per_operator:
        return heads, None, trained_heads(cfg, heads, tasks)
    motion = algo.motion_inputs if cfg.learner.motion_inputs is None else bool(cfg.learner.motion_inputs)
    masks = torch.stack([head_inputs(task, motion, cfg.env.scene_objects, cfg.learner.scene_inputs) for task in tasks])
    return heads, masks.any(0), trained_heads(cfg, heads, tasks)


def trained_heads(cfg, heads: tuple[str, ...], tasks) -> tuple[int, ...] | None:
    """``learner.heads`` as head indices, refused where it leaves out an operator the planner can
    schedule on some task of the run (``rlops.planner.Planner.scheduled_operators``)."""
    names = cfg.learner.heads
    if names is None:
        return None
    algo = algorithm(cfg.algo)
    if not algo.per_operator or algo.loss != "sac":
        raise ValueError(f"learner.heads trains a subset of SAC-X's operator heads; algo={cfg.algo} has "
                         f"{'one head' if not algo.per_operator else 'cloned heads'}: set learner.heads=null")
    unknown = sorted(set(names) - set(heads))
    if unknown:
        raise ValueError(f"learner.heads names {unknown}, not operators of the domain; choose among {', '.join(heads)}")
    for task in tasks:
        missing = [heads[k] for k in Planner(task).scheduled_operators() if heads[k] not in names]
        if missing:
            raise ValueError(f"learner.heads leaves out {missing}, which the planner schedules on the way to "
                             f"problem {task.problem.name}'s goal; add them (or learner.heads=null: every head)")
    return tuple(k for k, h in enumerate(heads) if h in names)


def exploring(cfg, task: SymbolicTask, policy: ProbabilisticActor):
    """The collecting policy: the heads, then ``exploration.hold`` where it names operators
    (``rlops.exploration.HeldActionNoise``; evaluation acts without it)."""
    H = cfg.exploration.hold
    if not H.operators:
        return policy
    unknown = [o for o in H.operators if o not in task.operators]
    if unknown:
        raise ValueError(f"exploration.hold.operators names {unknown}, not operators of task={cfg.task.name}; "
                         f"choose among {', '.join(task.operators)}")
    noise = HeldActionNoise(H.dims, H.prob, H.steps, [task.operators.index(o) for o in H.operators])
    return TensorDictSequential(policy, noise)


def git_revision() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              cwd=CONF_DIR.parent, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


@dataclass
class Run:
    """A run's parts, built from its config by ``build``; the loop (``train``) only uses them."""
    cfg: DictConfig
    run_dir: Path
    algo: Algorithm
    task: SymbolicTask
    learner: Learner
    policy: ProbabilisticActor            # the learned heads acting
    acting: object                        # what steps the envs: the policy, or the scripted operators
    relabel: ScriptedLabels | None        # DAgger's labels, put in place of the actions taken
    buffer: TensorDictReplayBuffer
    sampler: MixedSampler                 # online replay, with demonstrations mixed in if any
    n_step: NStep
    collector: object
    scheduler: object | None              # the env's scheduler, whose learned state a checkpoint keeps
    eval_envs: dict                       # task -> (env, task model): chained evaluation, always the planner
    logger: RunLogger
    learning_starts: int
    frames: int = 0                       # env frames spent, demonstrations counted or not

    def save(self):
        """The buffer's metadata first: the checkpoint, written last, is the record."""
        state = {"config": ckpt.comparable(self.cfg), "obs_version": OPERATOR_OBS_VERSION, "frames": self.frames,
                 "wandb_id": self.logger.id, "nonfinite": self.learner.nonfinite,
                 "replay": replay_state(self.buffer, self.run_dir), "n_step": self.n_step.state_dict(),
                 "rng": ckpt.rng_state(), **self.learner.state_dict()}
        if self.scheduler is not None:
            state["scheduler"] = self.scheduler.learned_state()
        ckpt.save(self.run_dir, state)

    def evaluate(self) -> dict[str, float]:
        """Deterministic, fixed seeds: the run's task chained and each operator alone (``eval/...``),
        then each other task of its mix chained (``eval/<task>/chained_success``)."""
        E, row = self.cfg.eval, {}
        for name, (env, model) in self.eval_envs.items():
            main = name == self.cfg.task.name
            trials = E.operator_trials if main and self.algo.per_operator else 0    # flat SAC: no operator heads
            result = evaluate_policy(env, model, self.policy, E.episodes, trials, E.seed,
                                     operators=self.learner.trained_heads)
            row.update({f"eval/{k}" if main else f"eval/{name}/{k}": v for k, v in result.items()})
        return row


def build(cfg: DictConfig, run_dir: Path, state: dict | None, tags: list[str] = ()) -> Run:
    """Every part of the run from its config, restored from ``state`` (a checkpoint) when resuming."""
    algo, L = algorithm(cfg.algo), cfg.learner
    probe, task = make_env(cfg.task, cfg.env, cfg.scheduler, cfg.operators, seed=cfg.seed)
    obs_dim, act_dim = probe.observation_spec["operator_obs"].shape[-1], probe.action_spec.shape[-1]
    probe.close()
    configs = task_configs(cfg)                        # the run's task, then the other tasks of its mix
    others = [load_task(c.task) for c in list(configs.values())[1:]]
    learner = Learner(L, algo, obs_dim, act_dim, *heads_of(cfg, task, *others))
    buffer = open_replay(cfg, run_dir, state and state["replay"], learner.loss.in_keys)
    demos = load_or_collect(cfg, obs_dim, run_dir, learner.loss.in_keys) if cfg.demos.frames else None
    demo_frames = len(demos) if demos is not None and cfg.demos.count_in_budget else 0
    n_step, frames = NStep(L.n_step, L.gamma), demo_frames
    if state is not None:
        learner.load_state_dict(state)
        ckpt.set_rng_state(state["rng"])
        frames, learner.nonfinite = state["frames"], state["nonfinite"]
        n_step.load_state_dict(state["n_step"])
        cut = n_step.flush()      # steps waiting for their n-step window: the restarted envs cut their episodes
        if cut is not None and cut.numel():
            buffer.extend(cut)
    policy = operator_policy(learner.acting)
    acting = ScriptedOperators(task, cfg.task.num_cubes) if algo.scripted_acts else exploring(cfg, task, policy)
    collector = training_collector(cfg, acting, frames - demo_frames, max(cfg.collector.frames - frames, 0))
    with (run_dir / "run.txt").open("a") as f:      # every collector start, so a resumed run's seeds are known too
        f.write(f"collector_seeds@{frames}={','.join(map(str, collector_seeds(cfg, frames - demo_frames)))}\n")
    single = cfg.collector.kind == "single" and len(configs) == 1
    scheduler = schedule_of(collector.env).scheduler if single else None
    eval_envs = {name: make_env(c.task, OmegaConf.merge(c.env, {"num_envs": 1}), planner_config(), c.operators,
                                seed=cfg.eval.seed) for name, c in configs.items()}
    if state is not None and "scheduler" in state:
        scheduler.load_learned_state(state["scheduler"])
    return Run(cfg, run_dir, algo, task, learner, policy, acting,
               ScriptedLabels(task, cfg.task.num_cubes) if algo.scripted_labels else None,
               buffer, MixedSampler(buffer, demos, L.batch_size, cfg.demos.ratio), n_step, collector, scheduler,
               eval_envs, RunLogger(run_dir, cfg, state, list(tags)),
               demo_frames + algo.learning_starts(cfg), frames)


def train(cfg: DictConfig, run_dir: Path, tags: list[str] = ()) -> Path:
    check_config(cfg)
    state = runs.starting_state(cfg, run_dir)
    if state is runs.FINISHED:
        tqdm.write(f"{run_dir} has reached collector.frames={cfg.collector.frames}: skipped")
        return run_dir
    run_dir.mkdir(parents=True, exist_ok=True)
    if state is None:      # a resumed run keeps its files: its config was checked to be the same
        (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
        (run_dir / "run.txt").write_text(f"git_revision={git_revision()}\nseed={cfg.seed}\n")
    if cfg.learner.threads:
        torch.set_num_threads(cfg.learner.threads)
    torch.manual_seed(cfg.seed)
    run = build(cfg, run_dir, state, tags)
    C, E, heads = cfg.collector, cfg.eval, run.learner.trained_heads
    stats = OperatorStats(run.task.operators)
    next_eval = (run.frames // E.every_frames + 1) * E.every_frames
    next_ckpt = (run.frames // cfg.checkpoint.every_frames + 1) * cfg.checkpoint.every_frames
    bar = tqdm(total=C.frames, initial=run.frames, desc=f"{cfg.task.name} {cfg.scheduler.name} {cfg.algo}", unit="frame")
    latest, out = {}, None
    t0 = t_done = time.time()
    for batch in run.collector if run.frames < C.frames else []:
        t_collected = time.time()
        batch = batch.reshape(-1, batch.shape[-1])    # [envs, time] (Ray adds a leading collector dim)
        for t in range(batch.shape[-1]):
            step = batch[..., t]
            stats.update(step["operator"], step["sched_steps"] == 0, step["next", "operator_success"])
        run.frames += batch.numel()
        run.buffer.extend(run.n_step(batch if run.relabel is None else run.relabel(batch)))
        row = {}
        if run.frames >= run.learning_starts:
            for _ in range(max(int(batch.numel() * cfg.learner.utd), 1)):
                done_update = run.learner.update(run.sampler.sample())
                if done_update is not None:       # the latest of each term (a policy-delayed update has the critic's)
                    out = done_update if out is None else out.update(done_update)
            if out is not None:
                row.update({f"loss/{k}": v.item() for k, v in out.items() if k.startswith("loss_")})
                for key, values in out["per_operator"].items():
                    row.update({f"{key}/{name}": v for name, v in zip(heads, values.tolist())})
            row["train/nonfinite_updates"] = run.learner.nonfinite
            if not run.algo.scripted_acts:
                run.learner.sync_acting()
                run.collector.update_policy_weights_()
        for name, s in stats.summary().items():
            if s["runs"]:
                row[f"train/runs/{name}"], row[f"train/effect/{name}"] = s["runs"], s["success_rate"]
                row[f"train/steps/{name}"] = s["mean_steps"]
        stats = OperatorStats(run.task.operators)
        row["train/physics_blowups"] = int(batch["next", "physics_blowup"].sum())      # episodes the env cut
        now = time.time()          # the batch's wall splits exactly into bookkeeping, collecting and learning
        row["frames_per_s"] = (run.frames - bar.n) / max(now - t0, 1e-9)
        row["time/bookkeeping_s"] = t_done - t0     # the previous batch's evaluation, logging and checkpoint
        row["time/collect_s"], row["time/learn_s"] = t_collected - t_done, now - t_collected
        t0 = now
        if run.frames >= next_eval:
            latest = run.evaluate()
            row.update(latest)
            row["time/eval_s"] = time.time() - t0
            next_eval += E.every_frames
        run.logger.log(run.frames, row)
        bar.update(run.frames - bar.n)
        bar.set_postfix(fps=f"{row['frames_per_s']:.0f}", chained=f"{latest.get('eval/chained_success', float('nan')):.2f}")
        if run.frames >= next_ckpt:
            run.save()
            next_ckpt += cfg.checkpoint.every_frames
        t_done = time.time()
    run.collector.shutdown()
    run.save()
    bar.close()
    run.logger.close()
    return run_dir


@hydra.main(config_path=str(CONF_DIR), config_name="train", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run_dir = runs.run_dir_of(cfg)
    train(cfg, run_dir, runs.overrides())
    print(f"run_dir={run_dir}")


if __name__ == "__main__":
    sys.argv = runs.quote_paths(sys.argv)
    main()
