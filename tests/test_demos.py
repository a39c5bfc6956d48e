"""Demonstration-guided SAC-X and DAgger: the demonstration buffer, its reuse, the mixed batches."""
import json
import shutil
import subprocess

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from envs.features import OPERATOR_OBS_VERSION
from test_train import metrics, train_cmd
from trainers import checkpoint as ckpt
from trainers.demos import MixedSampler


def filled(source: float, n: int, extra: bool = False) -> TensorDictReplayBuffer:
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(n))
    td = TensorDict({"source": torch.full((n, 1), source), ("next", "reward"): torch.zeros(n, 2)}, [n])
    if extra:
        td["loc"] = torch.zeros(n, 4)                        # a key only the acting policy writes
    rb.extend(td)
    return rb


def test_mixed_batches_hold_the_demo_ratio():
    sampler = MixedSampler(filled(0.0, 100, extra=True), filled(1.0, 100), batch_size=64, ratio=0.25)
    batch = sampler.sample()
    assert batch.shape == (64,) and int(batch["source"].sum()) == 16 and "loc" not in batch.keys()
    assert MixedSampler(filled(0.0, 100), None, 64, 0.5).sample()["source"].sum() == 0
    with pytest.raises(ValueError, match="demos.ratio=1.5"):
        MixedSampler(filled(0.0, 10), filled(1.0, 10), 8, 1.5)


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("runs") / "demos"
    out = subprocess.run(train_cmd(run_dir, "demos=scripted", "demos.frames=200", "collector.frames=500",
                                   "eval.every_frames=100000"), capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    return run_dir


def test_demonstrations_count_in_the_frame_budget(demo_run):
    meta = json.loads((demo_run / "demos" / "demos.json").read_text())
    assert meta["frames"] == 200 and meta["task"] == "stack" and meta["episodes"] >= 1
    saved = TensorDictReplayBuffer(storage=LazyTensorStorage(200))
    saved.loads(demo_run / "demos")                  # saved whole, for runs whose loss reads other keys
    assert {"operator", ("next", "operator_success"), ("next", "reward")} <= set(saved[:2].keys(True, True))
    logged = sorted({f for f, m, _ in metrics(demo_run) if m == "frames_per_s"})
    assert logged[0] == 200 + 100 and logged[-1] == 500             # 300 online frames after the 200 demos
    state = torch.load(demo_run / ckpt.CHECKPOINT, weights_only=True)
    assert state["frames"] == 500 and state["updates"] > 0


def test_demonstrations_are_reused_by_path_and_refused_elsewhere(demo_run, tmp_path):
    reuse = tmp_path / "reuse"
    out = subprocess.run(train_cmd(reuse, "demos=scripted", "demos.frames=200", f"demos.path={demo_run / 'demos'}",
                                   "collector.frames=300", "eval.every_frames=100000"),
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    assert not (reuse / "demos").exists() and "demonstrations:" not in out.stderr
    other = subprocess.run(train_cmd(tmp_path / "insert", "task=insert", "demos=scripted",
                                     f"demos.path={demo_run / 'demos'}"), capture_output=True, text=True, timeout=600)
    assert other.returncode != 0 and "collected for another setting task: theirs 'stack', this run 'insert'" in other.stderr
    empty = subprocess.run(train_cmd(tmp_path / "empty", "demos=scripted", f"demos.path={tmp_path}"),
                           capture_output=True, text=True, timeout=600)
    assert empty.returncode != 0 and "holds no demonstrations" in empty.stderr


def test_demonstrations_of_an_older_observation_are_refused(demo_run, tmp_path):
    """Same size, other meaning (raw cube quaternions before version 2): read, they would mislead."""
    old = tmp_path / "old_demos"
    shutil.copytree(demo_run / "demos", old)
    meta = json.loads((old / "demos.json").read_text())
    (old / "demos.json").write_text(json.dumps({**meta, "obs_version": 1}))
    out = subprocess.run(train_cmd(tmp_path / "run", "demos=scripted", "demos.frames=200", f"demos.path={old}"),
                         capture_output=True, text=True, timeout=600)
    assert out.returncode != 0 and f"obs_version: theirs 1, this run {OPERATOR_OBS_VERSION}" in out.stderr


def test_dagger_clones_the_scripted_labels_of_its_own_states(tmp_path):
    run_dir = tmp_path / "dagger"
    out = subprocess.run(train_cmd(run_dir, "algo=dagger", "collector.frames=400", "eval.every_frames=100000"),
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    state = torch.load(run_dir / ckpt.CHECKPOINT, weights_only=True)
    assert "critic" not in state["optim"] and state["updates"] > 0
    assert "loss/loss_actor" in {m for _, m, _ in metrics(run_dir)}
    from torchrl.data import LazyMemmapStorage, TensorDictReplayBuffer
    replay = TensorDictReplayBuffer(storage=LazyMemmapStorage(10_000, scratch_dir=run_dir / "buffer" / "storage"))
    replay.loads(run_dir / "buffer")
    grip = replay[:len(replay)]["action"][:, 3]
    assert len(replay) == 400 and set(grip.unique().tolist()) <= {-1.0, 1.0}    # the scripts' commands, not its own


def test_scripted_labels_replace_the_acted_actions(make_operator_env):
    from trainers.dagger import ScriptedLabels
    from envs.scripted import ScriptedOperators
    env, task = make_operator_env("stack")
    rollout = env.rollout(5)                                         # random actions
    rollout = torch.cat([rollout, rollout], 1)                       # more than one row ...
    rollout["operator"][..., 0] = task.operators.index("stack")      # ... with the placing operator
    labels = ScriptedLabels(task, 2)(rollout.clone())["action"]
    expert = ScriptedOperators(task, 2)(rollout.reshape(-1).clone())["action"].reshape(labels.shape)
    assert torch.equal(labels, expert) and not torch.equal(labels, rollout["action"])


def test_a_task_mix_demonstrates_each_task_in_its_share(tmp_path):
    from trainers.demos import load_or_collect
    from trainers.runs import compose_run
    cfg, _ = compose_run(["demos=scripted", "demos.frames=40", "task_mix={stack: 3, insert: 1}",
                          "collector.frames_per_batch=10", "task.episode_steps=20"])
    demos = load_or_collect(cfg, 34, tmp_path, ["action", "operator"])
    meta = {t: json.loads((tmp_path / "demos" / t / "demos.json").read_text()) for t in ("stack", "insert")}
    assert {t: (m["task"], m["frames"]) for t, m in meta.items()} == {"stack": ("stack", 30), "insert": ("insert", 10)}
    assert len(demos) == 40 and {"action", "operator"} <= set(demos[:40].keys())
