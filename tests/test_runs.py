"""Runs that survive SIGKILL at any moment, and sweeps that finish after a crash (real training
processes on the real simulator), and the sweep launchers."""
import os
import random
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
import torch
import yaml
from tensordict import TensorDict

from test_train import SMALL, metrics
from trainers import checkpoint as ckpt

# A training process whose n-th checkpoint write is cut by SIGKILL: the new checkpoint is written
# to its temporary file, not yet moved in place (the replay buffer's metadata already flushed).
DRIVER = '''
import os, signal, sys, torch
from trainers import checkpoint
kill_at, saves, save = int(os.environ.get("KILL_AT_SAVE", "0")), [0], checkpoint.save
def cut_save(run_dir, state):
    saves[0] += 1
    if saves[0] == kill_at:
        torch.save(state, (run_dir / checkpoint.CHECKPOINT).with_suffix(".tmp"))
        os.kill(os.getpid(), signal.SIGKILL)
    save(run_dir, state)
checkpoint.save = cut_save
from trainers.train import main
main()
'''
TARGET, BATCH = 1200, 100          # SMALL: 100 frames a batch, a checkpoint every 200, 200 warm-up frames
ARGS = [*SMALL, f"collector.frames={TARGET}", "eval.every_frames=100000", "learner.n_step=3", "resume=auto"]


def saved(run_dir: Path):
    """The checkpoint's frames and buffer rows as the killed process left them."""
    state = torch.load(run_dir / ckpt.CHECKPOINT, weights_only=True)
    n = state["replay"]["len"]
    rows = TensorDict.load_memmap(run_dir / "buffer" / "storage")[:n]
    return state, rows["operator_obs"].clone(), rows["action"].clone()


def test_a_run_killed_three_times_resumes_as_the_same_run(tmp_path):
    run_dir = tmp_path / "killed"
    driver = tmp_path / "driver.py"
    driver.write_text(DRIVER)
    cmd = [sys.executable, str(driver), *ARGS, f"hydra.run.dir={run_dir}"]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])}
    rng = random.Random(12)
    kept = []
    for kill in ("while collecting", "during a checkpoint write", "while collecting"):
        done = kept[-1][0]["frames"] if kept else 0
        cut = {"KILL_AT_SAVE": str(rng.randint(1, 2))} if kill == "during a checkpoint write" else {}
        proc = subprocess.Popen(cmd, env={**env, **cut}, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if not cut:
            wait_for = done + 200 * rng.randint(1, 2 if done == 0 else 1)
            deadline = time.time() + 600
            while time.time() < deadline and proc.poll() is None:
                try:
                    if torch.load(run_dir / ckpt.CHECKPOINT, weights_only=True)["frames"] >= wait_for:
                        break
                except Exception:                          # not there yet, or being replaced
                    pass
                time.sleep(0.05)
            time.sleep(rng.uniform(0.0, 0.5))             # anywhere in the next batches
            proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=600)
        assert proc.returncode == -signal.SIGKILL, f"the run was not killed {kill}"
        if cut:
            assert (run_dir / "checkpoint.tmp").exists()
        kept.append(saved(run_dir))
        assert done <= kept[-1][0]["frames"] < TARGET

    config = (run_dir / "config.yaml").read_text()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    state = torch.load(run_dir / ckpt.CHECKPOINT, weights_only=True)
    assert state["frames"] == TARGET
    assert state["updates"] == (TARGET - 200 + BATCH) // BATCH * int(BATCH * 0.25)   # as if never stopped
    assert (run_dir / "config.yaml").read_text() == config and state["config"] == kept[0][0]["config"]
    buffer = TensorDict.load_memmap(run_dir / "buffer" / "storage")[: state["replay"]["len"]]
    assert state["replay"]["len"] + sum(state["n_step"].get("shape", [0, 0])[1:]) == TARGET
    for old, obs, action in kept:              # every frame up to each checkpoint is still there
        assert torch.equal(buffer["operator_obs"][: len(obs)], obs) and torch.equal(buffer["action"][: len(action)], action)
    rows = metrics(run_dir)
    assert max(Counter((f, m) for f, m, _ in rows).values()) == 1                  # no duplicate rows
    assert sorted(f for f, m, _ in rows if m == "frames_per_s") == list(range(BATCH, TARGET + 1, BATCH))


def test_a_killed_sweep_finishes_its_unfinished_job(tmp_path):
    sweep = [sys.executable, "-m", "trainers.train", "-m", *SMALL, "collector.frames=400", "eval.every_frames=100000",
             "seed=0,1", "resume=auto", f"hydra.sweep.dir={tmp_path}"]
    names = ["stack-planner-sacx-s0_", "stack-planner-sacx-s1_"]

    def dirs():
        found = sorted(p for p in tmp_path.iterdir() if p.is_dir() and not p.name.startswith("."))
        assert [p.name[:len(n)] for p, n in zip(found, names)] == names[:len(found)] and len(found) <= 2, found
        return found

    proc = subprocess.Popen(sweep, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 600
    while time.time() < deadline and proc.poll() is None and not (
            len(dirs()) == 2 and (dirs()[1] / ckpt.CHECKPOINT).exists()):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    jobs = dirs()
    first = torch.load(jobs[0] / ckpt.CHECKPOINT, weights_only=True)
    killed_at = torch.load(jobs[1] / ckpt.CHECKPOINT, weights_only=True)["frames"]
    assert first["frames"] == 400 and 0 < killed_at < 400
    finished_at = (jobs[0] / ckpt.CHECKPOINT).stat().st_mtime_ns

    out = subprocess.run(sweep, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    assert f"{jobs[0]} has reached collector.frames=400: skipped" in out.stdout + out.stderr
    assert (jobs[0] / ckpt.CHECKPOINT).stat().st_mtime_ns == finished_at
    assert torch.load(jobs[1] / ckpt.CHECKPOINT, weights_only=True)["frames"] == 400
    starts = [line.split("=")[0] for line in (jobs[1] / "run.txt").read_text().splitlines() if "collector_seeds@" in line]
    assert starts == ["collector_seeds@0", f"collector_seeds@{killed_at}"]      # continued, not started again
    assert dirs() == jobs and all(len(p.name) < 130 for p in jobs)        # the long override list is hashed


def test_a_two_job_sweep_runs_side_by_side_with_joblib(tmp_path):
    out = subprocess.run([sys.executable, "-m", "trainers.train", "-m", *SMALL, "collector.frames=200",
                          "eval.every_frames=100000", "seed=0,1", "hydra/launcher=local_parallel", "learner.threads=1",
                          f"hydra.sweep.dir={tmp_path}"], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "Joblib.Parallel(n_jobs=2" in out.stdout + out.stderr
    jobs = sorted(p for p in tmp_path.iterdir() if p.is_dir() and not p.name.startswith("."))
    assert [p.name.split("_")[0] for p in jobs] == ["stack-planner-sacx-s0", "stack-planner-sacx-s1"]
    assert [torch.load(p / ckpt.CHECKPOINT, weights_only=True)["frames"] for p in jobs] == [200, 200]


def test_the_slurm_launcher_config_composes():
    out = subprocess.run([sys.executable, "-m", "trainers.train", "hydra/launcher=slurm",
                          "hydra.launcher.partition=gpu", "--cfg", "hydra"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    launcher = yaml.safe_load(out.stdout)["hydra"]["launcher"]
    assert launcher["_target_"] == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert launcher["partition"] == "gpu" and launcher["cpus_per_task"] == 2 and launcher["timeout_min"] == 720


def test_the_learned_schedulers_table_survives_a_kill(tmp_path):
    run_dir = tmp_path / "sacq"
    driver = tmp_path / "driver.py"
    driver.write_text(DRIVER)
    cmd = [sys.executable, str(driver), *SMALL, "scheduler=learned", "task.episode_steps=100", "collector.frames=300",
           "eval.every_frames=100000", "resume=auto", f"hydra.run.dir={run_dir}"]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])}
    killed = subprocess.run(cmd, env={**env, "KILL_AT_SAVE": "2"}, capture_output=True, timeout=600)
    assert killed.returncode == -signal.SIGKILL                    # cut while writing the final checkpoint
    assert torch.load(run_dir / ckpt.CHECKPOINT, weights_only=True)["scheduler"]["episodes"] == 2
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert torch.load(run_dir / ckpt.CHECKPOINT, weights_only=True)["scheduler"]["episodes"] == 3   # 2 + 1, not 1


def compose_train(*overrides):
    from hydra import compose, initialize_config_dir
    from envs.factory import CONF_DIR
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return compose("train", overrides=list(overrides))


def test_an_experiment_is_the_whole_recipe_and_overrides_go_on_top():
    demos = compose_train("experiment=stack_demos", "seed=3")
    assert demos.run_name == "stack_demos-planner-sacx-s3"
    assert (demos.task.name, demos.task.episode_steps, demos.demos.frames, demos.collector.frames) == ("stack", 180, 20000, 150000)
    swept = compose_train("experiment=stack_demos", "scheduler=weighted", "learner.lr=3e-4")
    assert swept.run_name == "stack_demos-weighted-sacx-s0" and swept.learner.lr == 3e-4 and swept.demos.frames == 20000
    assert compose_train("experiment=insert_demos").task.name == compose_train("experiment=insert_rl").task.name == "insert"


@pytest.mark.parametrize("experiment", sorted(p.stem for p in (Path(__file__).parents[1] / "conf/experiment").glob("*.yaml")))
def test_every_recipe_builds_its_learner(experiment):
    """A recipe's learner settings are checked against its tasks when a run starts (learner.heads against
    the plans of every task it trains on, target entropies only for heads it trains): check every recipe now."""
    from envs.factory import load_task
    from trainers.algorithms import algorithm
    from trainers.collectors import task_configs
    from trainers.learner import Learner
    from trainers.train import heads_of
    cfg = compose_train(f"experiment={experiment}")
    heads, masks, trained = heads_of(cfg, *(load_task(c.task) for c in task_configs(cfg).values()))
    learner = Learner(cfg.learner, algorithm(cfg.algo), masks.shape[-1], 4, heads, masks, trained)
    assert set(learner.trained_heads) == set(cfg.learner.heads or heads)


@pytest.mark.parametrize("experiment", ["stack_rl", "stack_rl_v6", "stack_rl_v5", "stack_rl_v4", "stack_rl_v3", "stack_rl_v2", "stack_rl_v1", "insert_rl", "insert_rl_v1", "cubes_rl", "cubes_rl_v1"])
def test_the_rewards_alone_recipes_have_no_teacher_in_their_config(experiment):
    cfg = compose_train(f"experiment={experiment}")
    assert cfg.algo == "sacx" and cfg.demos.frames == 0 and cfg.demos.ratio == 0 and cfg.demos.path is None
    assert cfg.scheduler.name == "planner" and cfg.run_name == f"{experiment}-planner-sacx-s0"


def test_an_unknown_experiment_is_refused_with_the_known_ones():
    out = subprocess.run([sys.executable, "-m", "trainers.train", "experiment=stak_rl", "--cfg", "job"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode != 0
    assert "Could not find 'experiment/stak_rl'" in out.stderr
    assert all(name in out.stderr for name in ("stack_rl", "stack_demos", "insert_demos"))


def test_a_benchmark_names_its_run_as_trainers_train_would():
    from trainers.runs import compose_run
    cfg, name = compose_run(["experiment=stack_rl", "seed=2", "learner.threads=1"])
    assert (name, cfg.seed, cfg.learner.threads) == ("stack_rl-planner-sacx-s2", 2, 1)
    assert "hydra" not in cfg
    _, name = compose_run(["experiment=stack_rl", "collector.frames=100"])
    assert name == "stack_rl-planner-sacx-s0_collector.frames=100"


def test_evaluation_defaults_to_a_seed_no_training_env_or_in_training_evaluation_starts_from():
    """Training envs start at ``seed + frames`` of each collector start (``trainers.collectors.worker_seeds``:
    0 and the checkpoints' frames, for training seeds 0-9), the in-training evaluation at ``eval.seed``."""
    from hydra import compose, initialize_config_dir
    from envs.factory import CONF_DIR
    from trainers.collectors import worker_seeds
    train = compose_train("experiment=stack_rl")
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        seeds = {compose(name).seed for name in ("evaluate", "evaluate_tasks")}
    starts = {s for seed in range(10) for frames in range(0, train.collector.frames + 1, train.checkpoint.every_frames)
              for s in worker_seeds(compose_train("experiment=stack_rl", f"seed={seed}"), frames)}
    assert len(seeds) == 1 and not seeds & (starts | {train.eval.seed})
    bench, (seed,) = Path(__file__).parents[1] / "bench" / "learning", seeds
    assert all(f'"eval_seed": {seed}' in (bench / f).read_text() for f in ("learning_chained.py", "reach_from_scratch.py"))


def test_readme_lists_every_option_that_exists_and_none_that_does_not():
    import re
    from envs.rewards import REWARDS
    from trainers.algorithms import ALGORITHMS
    from trainers.collectors import COLLECTORS
    conf = Path(__file__).parents[1] / "conf"
    stems = lambda group: {p.stem for p in (conf / group).glob("*.yaml")}
    exists = {"experiment": stems("experiment"), "task": stems("task"), "scheduler": stems("scheduler"),
              "algo": set(ALGORITHMS), "env.rewards": set(REWARDS), "collector.kind": set(COLLECTORS)}
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    for option, names in exists.items():
        row = next(line for line in readme.splitlines() if line.startswith(f"| `{option}=`"))
        listed = set(re.findall(r"`([a-z0-9_]+)`", row.split("|")[2]))
        assert listed == names, option


def readme_commands(module_prefix: str = "trainers.") -> list[tuple[str, list[str]]]:
    """``(module, args)`` of every ``python -m trainers.<x>`` line of README's bash blocks (continued
    lines joined, comments dropped)."""
    import re
    import shlex
    readme = (Path(__file__).parents[1] / "README.md").read_text().replace("\\\n", " ")
    found = []
    for m in re.finditer(rf"^(?:\.venv/bin/)?python -m ({re.escape(module_prefix)}\w+)([^\n]*)", readme, flags=re.M):
        found.append((m.group(1), shlex.split(m.group(2), comments=True)))
    return found


def test_every_trainers_command_of_the_readme_composes():
    """Each as its entry point composes it (a sweep's first job; ``<placeholders>`` filled in)."""
    import re
    from hydra import compose, initialize_config_dir
    from envs.factory import CONF_DIR
    commands = readme_commands()
    assert len(commands) > 20
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        for module, args in commands:
            sweep = "-m" in args
            overrides = [re.sub(r"<[^>]+>", "placeholder", a.split(",")[0] if sweep and "," in a and "{" not in a
                                and "[" not in a else a) for a in args if a != "-m"]
            try:
                compose(module.split(".")[1], overrides=overrides, return_hydra_config=True)
            except Exception as exc:
                raise AssertionError(f"README: python -m {module} {' '.join(args)}: {exc}") from exc
