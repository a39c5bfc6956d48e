"""Training, resuming and evaluating through the Hydra entry points, on the real simulator."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from envs.features import OPERATOR_OBS_VERSION
from trainers import checkpoint as ckpt

SMALL = ["task=stack", "collector.frames_per_batch=100", "collector.warmup_frames=200",
         "learner.batch_size=32", "learner.hidden=32", "learner.utd=0.25", "eval.episodes=1",
         "eval.operator_trials=1", "checkpoint.every_frames=200", "logging.wandb_mode=offline"]


def train_cmd(run_dir, *overrides):
    return [sys.executable, "-m", "trainers.train", *SMALL, *overrides, f"hydra.run.dir={run_dir}"]


def metrics(run_dir: Path) -> list[tuple[int, str, float]]:
    rows = (run_dir / "metrics.csv").read_text().strip().splitlines()[1:]
    return [(int(f), m, float(v)) for f, m, v in (r.split(",") for r in rows)]


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("runs") / "short"
    out = subprocess.run(train_cmd(run_dir, "collector.frames=400", "eval.every_frames=400"),
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip().splitlines()[-1] == f"run_dir={run_dir}"
    assert "auto_register_policy_transforms" not in out.stderr      # the collector's choice is made explicitly
    return run_dir


def test_short_training_run_writes_everything(short_run):
    rows = metrics(short_run)
    names = {m for _, m, _ in rows}
    assert {"loss/loss_qvalue", "alpha/reach", "eval/chained_success", "frames_per_s"} <= names
    assert max(f for f, _, _ in rows) == 400
    assert "learner:" in (short_run / "config.yaml").read_text()
    assert "git_revision=" in (short_run / "run.txt").read_text()
    assert list((short_run / "wandb").glob("offline-run-*"))
    state = torch.load(short_run / ckpt.CHECKPOINT, weights_only=True)
    assert state["frames"] == 400 and state["updates"] > 0


def test_readme_names_every_metric_a_run_logs(short_run):
    heads = {"open", "close", "reach", "lift", "move", "stack", "insert"}
    logged = {"/".join("<op>" if part in heads else part for part in m.split("/")) for _, m, _ in metrics(short_run)}
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    assert sorted(m for m in logged if f"`{m}`" not in readme) == []


def test_a_batch_logs_where_its_time_went(short_run):
    """The previous batch's bookkeeping, collecting and learning sum to the batch's wall time, the one behind
    its frames/s; an evaluation logs its own seconds, which the next batch's bookkeeping carries."""
    by = {}
    for f, m, v in metrics(short_run):
        by.setdefault(f, {})[m] = v
    for f in (100, 200, 300, 400):
        parts = [by[f][f"time/{part}_s"] for part in ("bookkeeping", "collect", "learn")]
        assert min(parts[1:]) > 0 and sum(parts) == pytest.approx(100 / by[f]["frames_per_s"], rel=1e-3)
    assert by[100]["time/bookkeeping_s"] == 0 < by[200]["time/bookkeeping_s"]
    assert by[400]["time/eval_s"] > 0 and all("time/eval_s" not in by[f] for f in (100, 200, 300))


def test_the_replay_keeps_only_what_the_loss_reads(short_run):
    from torchrl.data import LazyMemmapStorage, TensorDictReplayBuffer
    replay = TensorDictReplayBuffer(storage=LazyMemmapStorage(10_000, scratch_dir=short_run / "buffer" / "storage"))
    replay.loads(short_run / "buffer")
    assert len(replay) == 400
    assert set(replay[:4].exclude("index").keys(True, True)) == {"operator_obs", "action", ("next", "operator_obs"),
                                                ("next", "operator_obs_bootstrap"), ("next", "reward"),
                                                ("next", "terminated")}


def evaluate_lines(checkpoint, tmp_path, *overrides) -> list[str]:
    out = subprocess.run([sys.executable, "-m", "trainers.evaluate", f"checkpoint={checkpoint}", *overrides,
                          f"hydra.run.dir={tmp_path}"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout.strip().splitlines()


def test_evaluate_prints_chained_success_once_and_last(short_run, tmp_path):
    """An untrained policy never stacks: its episodes end by time limit, which is not success."""
    lines = evaluate_lines(short_run, tmp_path, "episodes=1", "operator_trials=1")
    assert lines[-1] == "chained_success=0.000"
    assert sum(line.startswith("chained_success=") for line in lines) == 1


def test_the_committed_stack_policy_chains_its_known_episodes(tmp_path):
    """bench/policies/stack.pt chained 49 of 50 episodes at evaluation seed 5000; its first 3 stack."""
    policy = Path(__file__).parents[1] / "bench" / "policies" / "stack.pt"
    lines = evaluate_lines(policy, tmp_path, "episodes=3", "operator_trials=0", "seed=5000")
    assert lines[-1] == "chained_success=1.000"
    assert {"chained_runs/reach=1.000", "chained_runs/stack=1.000"} <= set(lines)    # each at its first try


def test_one_command_evaluates_a_policy_on_every_task_of_its_world(tmp_path):
    """stack.pt stacks its known episodes; it never trained on INSERT, whose insert head it cannot use.
    Its path holds an ``=``, as a run named by its overrides does: passed as it is, unquoted."""
    policy = tmp_path / "stack-planner-sacx-s0_env.rewards=rlops" / "stack.pt"
    policy.parent.mkdir()
    shutil.copy(Path(__file__).parents[1] / "bench" / "policies" / "stack.pt", policy)
    run = lambda *args: subprocess.run([sys.executable, "-m", "trainers.evaluate_tasks", f"checkpoint={policy}", *args,
                                        f"hydra.run.dir={tmp_path}"], capture_output=True, text=True, timeout=600)
    out = run("episodes=1", "seed=5000", "tasks=[stack,insert]")
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip().splitlines()[-3:] == [
        "task=stack chained_success=1.000 episodes=1 trained=yes",
        "task=insert chained_success=0.000 episodes=1 trained=no",
        "mean_chained_success=0.500 tasks=2 unseen_mean=0.000"]
    refused = run("tasks=[stack,lamps]")
    assert refused.returncode != 0 and "lamps are not of this policy's world; choose from insert, insert2, insert_stack, stack, stack_insert, stack_on_seated, stack_raised, tower3" \
        in refused.stderr


def test_evaluate_on_another_task_reuses_the_operators(short_run, tmp_path):
    out = subprocess.run([sys.executable, "-m", "trainers.evaluate", f"checkpoint={short_run}", "task=insert",
                          "episodes=1", "operator_trials=1", f"hydra.run.dir={tmp_path}"], capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip().splitlines()[-1].startswith("chained_success=")
    assert "success/stack=" not in out.stdout          # one cube: INSERT has no stack to try


def test_exported_policy_is_small_and_evaluates_like_the_run(short_run, tmp_path):
    policy = tmp_path / "policy.pt"
    out = subprocess.run([sys.executable, "-m", "trainers.export", f"checkpoint={short_run}", f"out={policy}"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    state = torch.load(policy, weights_only=True)
    assert set(state["models"]) == {"actor"} and "optim" not in state and policy.stat().st_size < 2_000_000
    runs = [subprocess.run([sys.executable, "-m", "trainers.evaluate", f"checkpoint={c}", "episodes=1",
                            "operator_trials=1", "seed=77", f"hydra.run.dir={tmp_path}"],
                           capture_output=True, text=True, timeout=600) for c in (policy, short_run)]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr[-3000:]
    assert runs[0].stdout.strip().splitlines()[-3:] == runs[1].stdout.strip().splitlines()[-3:]


def test_resume_refuses_a_checkpoint_from_another_config(short_run, tmp_path):
    out = subprocess.run(train_cmd(tmp_path, "collector.frames=400", "eval.every_frames=400", "learner.lr=1e-3",
                                   f"resume={short_run}"), capture_output=True, text=True, timeout=600)
    assert out.returncode != 0
    assert "written by another config" in out.stderr and "learner.lr" in out.stderr


def test_a_checkpoint_of_older_policy_inputs_is_refused_to_resume_and_evaluated_with_a_warning(short_run, tmp_path):
    from omegaconf import OmegaConf
    state = ckpt.load(short_run)
    assert state["obs_version"] == OPERATOR_OBS_VERSION
    cfg = OmegaConf.create(state["config"])
    for old in ({**state, "obs_version": OPERATOR_OBS_VERSION - 1}, {k: v for k, v in state.items() if k != "obs_version"}):
        torch.save(old, tmp_path / ckpt.CHECKPOINT)
        with pytest.raises(ckpt.CheckpointError, match=f"version {OPERATOR_OBS_VERSION - 1}, and this rlops reads"):
            ckpt.load(tmp_path, cfg)
        with pytest.warns(UserWarning, match="some columns mean another thing"):
            assert ckpt.load(tmp_path)["frames"] == state["frames"]


def test_corrupt_checkpoint_is_refused(tmp_path):
    (tmp_path / ckpt.CHECKPOINT).write_bytes(b"not a checkpoint")
    with pytest.raises(ckpt.CheckpointError, match="not a readable rlops checkpoint"):
        ckpt.load(tmp_path)
    with pytest.raises(ckpt.CheckpointError, match="no checkpoint at"):
        ckpt.load(tmp_path / "elsewhere")


def test_flat_sac_baseline_trains_on_the_task_reward(tmp_path):
    run_dir = tmp_path / "sac"
    out = subprocess.run(train_cmd(run_dir, "algo=sac", "collector.frames=300", "eval.every_frames=300"),
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    state = torch.load(run_dir / ckpt.CHECKPOINT, weights_only=True)
    assert state["models"]["actor"]["head2.weight"].shape[0] == 1          # one head
    assert "alpha/task" in {m for _, m, _ in metrics(run_dir)}


def test_a_crossq_run_of_the_plans_heads_learns_without_a_target_critic_its_critic_batch_renormalised(tmp_path):
    run_dir = tmp_path / "crossq"
    out = subprocess.run(train_cmd(run_dir, "learner.crossq=true", "learner.heads=[open,close,reach,lift,move,stack]",
                                   "collector.frames=300", "eval.every_frames=300"),
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    state = torch.load(run_dir / ckpt.CHECKPOINT, weights_only=False)
    loss = state["models"]["loss"]
    assert not any(k.startswith("target_critic.") for k in loss)
    assert loss["critic.norms.0.steps"] > 0 and loss["critic.norms.2.running_var"].ne(1).any()   # updated in training
    assert state["optim"]["critic"]["param_groups"][0]["betas"] == (0.5, 0.999)
    assert loss["critic.head2.weight"].shape[1] == 6 and state["models"]["actor"]["head2.weight"].shape[0] == 7
    logged = {m for _, m, _ in metrics(run_dir)}
    assert "alpha/stack" in logged and not any(m.endswith("/insert") for m in logged)   # insert neither trains nor is tried


def test_behaviour_cloning_learns_the_scripted_operators(tmp_path):
    run_dir = tmp_path / "bc"
    out = subprocess.run(train_cmd(run_dir, "algo=bc", "collector.frames=400", "learner.utd=0.5",
                                   "eval.every_frames=400"), capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    rows = metrics(run_dir)
    error = [v for _, m, v in rows if m == "loss/loss_actor"]    # the heads' actions against the labels
    nll = [v for _, m, v in rows if m == "loss/loss_scale"]
    assert len(error) == 4 and error[-1] < 0.8 * error[0], error
    assert len(nll) == 4 and nll[-1] < nll[0] - 1.0, nll         # the labels' likelihood rises
    ran = {m.split("/")[1] for _, m, v in rows if m.startswith("samples/") and v > 0}
    assert {"reach", "close", "lift"} <= ran                      # heads learn from their own operator's frames
    state = torch.load(run_dir / ckpt.CHECKPOINT, weights_only=True)
    assert state["models"]["actor"]["head2.weight"].shape[0] == 7 and "critic" not in state["optim"]


def test_learned_scheduler_run_keeps_its_table_in_the_checkpoint(tmp_path):
    run_dir = tmp_path / "sacq"
    out = subprocess.run(train_cmd(run_dir, "scheduler=learned", "task.episode_steps=100", "collector.frames=300",
                                   "eval.every_frames=100000"), capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    table = torch.load(run_dir / ckpt.CHECKPOINT, weights_only=True)["scheduler"]
    assert table["episodes"] == 3 and table["q"].shape[1] == 7 and len(table["prefixes"]) >= 1
    refused = subprocess.run(train_cmd(tmp_path / "multi", "scheduler=learned", "collector.kind=multisync"),
                             capture_output=True, text=True, timeout=300)
    assert refused.returncode != 0 and "needs collector.kind=single" in refused.stderr


@pytest.mark.parametrize("kind, overrides", [("ray", ["collector.ray_init.num_cpus=2"]),
                                             ("async", ["learner.threads=1"])])
def test_a_multiprocess_collector_trains_and_checkpoints(tmp_path, kind, overrides):
    run_dir = tmp_path / kind
    out = subprocess.run(train_cmd(run_dir, f"collector.kind={kind}", "collector.workers=1", "collector.frames=300",
                                   "eval.every_frames=100000", *overrides),
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    state = torch.load(run_dir / ckpt.CHECKPOINT, weights_only=True)
    assert state["frames"] == 300 and state["updates"] == 50       # the batches ending at 200 and 300 x 100 x 0.25
    assert "auto_register_policy_transforms" not in out.stderr      # decided, not left to TorchRL's default


@pytest.mark.parametrize("kind, cls", [("single", "Collector"), ("multisync", "MultiSyncCollector"),
                                       ("async", "MultiAsyncCollector")])
def test_each_collector_kind_builds_its_torchrl_collector(kind, cls):
    from hydra import compose, initialize_config_dir
    from envs.factory import CONF_DIR
    from trainers.collectors import make_collector
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=[f"collector.kind={kind}", "collector.workers=1",
                                          "collector.frames_per_batch=4", "collector.warmup_frames=0"])
    collector = make_collector(cfg, None, 0, 4)
    try:
        assert type(collector).__name__ == cls
    finally:
        collector.shutdown()


def test_a_collector_steps_several_envs_in_one_maniskill_env():
    from hydra import compose, initialize_config_dir
    from envs.factory import CONF_DIR
    from trainers.collectors import make_collector
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["collector.envs=3", "collector.frames_per_batch=6", "collector.warmup_frames=0"])
    collector = make_collector(cfg, None, 0, 6)
    try:
        batch = next(iter(collector))
    finally:
        collector.shutdown()
    assert batch.shape == (3, 2)
    cubes = batch["state", "cube_pos"][:, 0]                       # each env's first state
    assert not torch.allclose(cubes[0], cubes[1]) and not torch.allclose(cubes[1], cubes[2])


def test_a_task_mix_trains_one_policy_on_both_tasks_and_evaluates_each(tmp_path):
    run_dir = tmp_path / "mix"
    out = subprocess.run(train_cmd(run_dir, "task=insert", "task_mix={insert: 1, stack: 1}", "task.episode_steps=100",
                                   "collector.frames=400", "eval.every_frames=400", "eval.operator_trials=0"),
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    names = {m for _, m, _ in metrics(run_dir)}
    assert {"eval/chained_success", "eval/stack/chained_success"} <= names
    seeds = [line for line in (run_dir / "run.txt").read_text().splitlines() if line.startswith("collector_seeds@")]
    assert seeds == ["collector_seeds@0=0,100000000"]                 # one env per task, seeded apart
    from envs.features import GOAL_COLUMNS
    from trainers.trained import Trained
    trained = Trained.open(run_dir)
    assert trained.tasks == ("insert", "stack")
    reads, ops = trained.actor.init_args["head_inputs"][:, GOAL_COLUMNS], trained.env()[1].operators
    assert reads[ops.index("stack")].all()                 # INSERT alone has no stack to target; STACK has
    refused = subprocess.run(train_cmd(tmp_path / "no", "task_mix={insert: 1}"), capture_output=True, text=True,
                             timeout=300)
    assert refused.returncode != 0 and "leaves out the run's task=stack" in refused.stderr


def test_a_mixed_collector_interleaves_its_tasks_by_their_shares():
    from tensordict import TensorDict
    from hydra import compose, initialize_config_dir
    from envs.factory import CONF_DIR
    from trainers.collectors import MixedCollector, training_collector
    batches = lambda name, n: [TensorDict({"task": torch.tensor([name] * 10)}, [10]) for _ in range(n)]
    mixed = MixedCollector({0: batches(0, 6), 1: batches(1, 2)}, {0: 0.75, 1: 0.25})
    assert [int(b["task"][0]) for b in mixed] == [0, 1, 0, 0, 0, 1, 0, 0]
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["task_mix={stack: 3, insert: 1}", "collector.frames_per_batch=4",
                                          "collector.warmup_frames=0"])
    collector = training_collector(cfg, None, 0, 8)
    try:
        assert {name: c.env.base_env.task for name, c in collector.collectors.items()} == {"stack": "stack",
                                                                                           "insert": "insert"}
        assert collector.shares == {"stack": 0.75, "insert": 0.25}
        assert sum(b.numel() for b in collector) == 12                 # 8 of stack, and insert's batch of 4
    finally:
        collector.shutdown()


def test_unknown_algorithm_is_named(tmp_path):
    out = subprocess.run(train_cmd(tmp_path, "algo=dqn"), capture_output=True, text=True, timeout=300)
    assert out.returncode != 0 and "algo='dqn' is unknown; choose one of sacx, sac, bc, dagger" in out.stderr


def test_runs_notebook_plots_the_short_run(short_run, monkeypatch):
    import nbformat
    from nbclient import NotebookClient
    monkeypatch.setenv("RLOPS_RUN_DIRS", str(short_run))
    path = Path(__file__).parents[1] / "notebooks" / "runs.ipynb"
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3").execute()
    assert sum(o.get("output_type") == "display_data" for c in nb.cells for o in c.get("outputs", [])) >= 2


def test_every_collector_worker_starts_from_its_own_seed():
    from hydra import compose, initialize_config_dir
    from envs.factory import CONF_DIR
    from trainers.collectors import make_collector, worker_seeds
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["collector.kind=multisync", "collector.workers=2",
                                          "collector.frames_per_batch=4", "collector.warmup_frames=0"])
    assert worker_seeds(cfg, 300) == [300, 300 + 10**7]

    def first_cubes():
        collector = make_collector(cfg, None, 0, 4)
        batch = next(iter(collector))
        collector.shutdown()
        return batch["state", "cube_pos"][:, 0]                    # each worker's first state

    first, again = first_cubes(), first_cubes()
    assert not torch.allclose(first[0], first[1])                  # the workers' starts differ
    assert torch.allclose(first, again)                            # and are reproducible


def test_a_run_may_resume_with_other_threads_device_or_frames_but_no_other_change():
    from hydra import compose, initialize_config_dir
    from envs.factory import CONF_DIR
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        saved = ckpt.comparable(compose("train", overrides=["learner.threads=1", "resume=auto"]))
        alone = compose("train", overrides=["learner.threads=2", "learner.device=cpu", "collector.frames=900000"])
        other = compose("train", overrides=["learner.threads=1", "learner.lr=1e-3"])
    assert ckpt.resume_diff(alone, saved) == []
    assert ckpt.resume_diff(other, saved) == ["learner.lr: checkpoint 0.0003, now 0.001"]


def test_evaluation_chains_with_the_planner_whatever_scheduler_trained_the_run(tmp_path, monkeypatch):
    from hydra import compose, initialize_config_dir
    from envs.factory import CONF_DIR
    from trainers import evaluate, trained
    state = ckpt.load(Path(__file__).parents[1] / "bench" / "policies" / "stack.pt")
    state["config"]["scheduler"] = {"name": "uniform", "period": None}          # as if SAC-U had trained it
    torch.save(state, tmp_path / "uniform.pt")
    used = []
    real = trained.make_env
    monkeypatch.setattr(trained, "make_env", lambda task, env, sched, ops, seed: used.append(sched.name) or
                        real(task, env, sched, ops, seed=seed))
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("evaluate", overrides=["episodes=1", "operator_trials=0"])
    cfg.checkpoint = str(tmp_path / "uniform.pt")    # set, not overridden: TorchRL's store has a `checkpoint` group
    evaluate.main(cfg)
    assert used == ["planner"]


@pytest.mark.parametrize("group,name,old,new", [("learner", "critic_layer_norm", False, "true"),
                                                ("learner", "crossq", False, "true"),
                                                ("learner", "policy_delay", 1, "3"),
                                                ("env", "scene_objects", 0, "2")])
def test_a_checkpoint_from_before_an_option_existed_resumes_as_its_old_behaviour(tmp_path, group, name, old, new):
    from hydra import compose, initialize_config_dir
    from envs.factory import CONF_DIR
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        now, with_option = compose("train"), compose("train", overrides=[f"{group}.{name}={new}"])
    older = OmegaConf.to_container(now, resolve=True)
    del older[group][name]                                           # written before the option
    ckpt.save(tmp_path, {"config": older, "models": {}, "obs_version": OPERATOR_OBS_VERSION})
    assert ckpt.load(tmp_path, now)["config"][group][name] == old
    with pytest.raises(ckpt.CheckpointError, match=f"{group}.{name}: checkpoint {old!r}, now {with_option[group][name]!r}"):
        ckpt.load(tmp_path, with_option)


def test_a_resumed_run_starts_from_its_checkpoint_not_from_scratch(short_run, tmp_path):
    """Before its first update a resumed run holds its checkpoint's networks, optimiser moments,
    temperatures, RNG, counters and wandb id (a learner restarted from scratch would pass every
    test that only counts frames and rows)."""
    import shutil
    from hydra import compose, initialize_config_dir
    from envs.factory import CONF_DIR
    from trainers.train import build
    run_dir = tmp_path / "run"
    shutil.copytree(short_run, run_dir)
    saved = torch.load(run_dir / ckpt.CHECKPOINT, weights_only=True)
    saved["nonfinite"] = 3                                  # as if three updates had been skipped
    ckpt.save(run_dir, saved)
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("train", overrides=[*SMALL, "collector.frames=800", "eval.every_frames=400", "resume=auto"])
    run = build(cfg, run_dir, ckpt.load(run_dir, cfg))
    try:
        now = run.learner.loss.state_dict()
        assert saved["models"]["loss"].keys() == now.keys()
        assert all(torch.equal(v, now[k]) for k, v in saved["models"]["loss"].items())    # networks, log_alpha
        for name, opt in run.learner.optim.items():
            moments = opt.state_dict()["state"]
            assert all(torch.equal(v, moments[i][m]) for i, s in saved["optim"][name]["state"].items()
                       for m, v in s.items())
        assert torch.equal(torch.get_rng_state(), saved["rng"]["torch"])
        assert (run.frames, run.learner.updates, run.learner.nonfinite) == (saved["frames"], saved["updates"], 3)
        assert run.logger.id == saved["wandb_id"] and len(run.buffer) == 400
    finally:
        run.collector.shutdown()
        run.logger.close()


def test_a_mix_trains_each_task_at_the_fraction_of_its_own_length_the_run_uses():
    from trainers.collectors import task_configs
    from trainers.runs import compose_run
    cfg, name = compose_run(["experiment=cubes_rl", "task.episode_steps=90"])       # a quarter of STACK's 360
    steps = {task: c.task.episode_steps for task, c in task_configs(cfg).items()}
    assert steps == {"stack": 90, "insert": 90, "stack_raised": 90, "stack_insert": 158}    # 630 / 4, rounded
    assert not {"tower3", "insert2"} & set(cfg.task_mix)      # the zero-shot tasks stay out of its mix


def test_wandb_groups_runs_by_recipe_seeds_together_and_tags_the_experiment(tmp_path, monkeypatch):
    import types
    import wandb
    from trainers.logs import RunLogger
    from trainers.runs import compose_run
    seen = []
    monkeypatch.setattr(wandb, "init", lambda **kw: seen.append(kw) or types.SimpleNamespace(id="x"))
    for args, tags in ((["experiment=stack_rl", "seed=2", "learner.utd=0.5"], ["learner.utd=0.5"]),
                       (["experiment=stack_rl", "seed=3", "learner.utd=0.5"], ["learner.utd=0.5"]),
                       (["task=insert", "seed=1"], [])):
        cfg, name = compose_run(args)
        RunLogger(tmp_path / name, cfg, None, tags)
    assert [kw["group"] for kw in seen] == ["stack_rl-planner-sacx_learner.utd=0.5"] * 2 + ["insert-planner-sacx"]
    assert seen[0]["tags"] == ["experiment=stack_rl", "task=stack", "scheduler=planner", "algo=sacx", "learner.utd=0.5"]
    assert seen[2]["tags"] == ["task=insert", "scheduler=planner", "algo=sacx"]
    assert seen[0]["name"] == "stack_rl-planner-sacx-s2_learner.utd=0.5"
