"""Ray collectors feeding one learner (``collector.kind=ray``) on a local Ray instance, through the
trainer's own loop: what the workers collect, with which weights, and what a dead worker does.
The scenario runs in a process of its own (``test_in_its_own_process``): a Ray driver changes its
process for the tests after it (in one pytest process, the kill-and-resume tests of test_runs.py
failed after it and pass without it)."""
from pathlib import Path

import ray
import torch
import pytest
from omegaconf import OmegaConf

from trainers import checkpoint as ckpt, train as train_module
from trainers.logs import RunLogger
from trainers.ray_workers import RayWorkerError
from tests.test_train import SMALL, metrics

WORKERS = 2


def compose(*overrides):
    from hydra import compose as hydra_compose, initialize_config_dir
    from envs.factory import CONF_DIR
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return hydra_compose("train", overrides=[*SMALL, "collector.kind=ray", f"collector.workers={WORKERS}",
                                                 "collector.ray_init.num_cpus=2", "eval.every_frames=100000",
                                                 *overrides])


def flat(module) -> torch.Tensor:
    return torch.cat([p.detach().reshape(-1) for p in module.parameters()])


def test_in_its_own_process(tmp_path):
    import subprocess
    import sys
    out = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", f"--basetemp={tmp_path}",
                          "-o", "python_functions=scenario_*", __file__],
                         capture_output=True, text=True, timeout=900, cwd=Path(__file__).parents[1])
    assert out.returncode == 0, out.stdout[-4000:]
    assert "1 passed" in out.stdout


def scenario_ray_workers_collect_with_their_seeds_and_the_learners_weights_and_a_dead_one_is_named_then_resumed(
        tmp_path, monkeypatch):
    from trainers.collectors import env_factory, worker_seeds
    cfg, run_dir, built, seen = compose("collector.frames=600"), tmp_path / "ray", [], {}
    real_build, real_log = train_module.build, RunLogger.log

    def build(*args, **kwargs):
        built.append(real_build(*args, **kwargs))
        built[-1].initial = flat(built[-1].learner.acting)
        return built[-1]

    def log(self, frames, row):          # after the batch's updates and the weight sync, before its checkpoint
        real_log(self, frames, row)
        run = built[-1]
        if len(built) == 1 and frames == 400:
            seen["remote"] = [flat(p) for p in run.collector.get_distant_attr("policy")]
            seen["acting"], seen["initial"] = flat(run.learner.acting), run.initial
            steps = cfg.collector.frames_per_batch // WORKERS       # a sync batch splits its frames over the workers
            seen["first"] = [run.buffer.storage[i * steps]["operator_obs"] for i in range(WORKERS)]
            ray.kill(run.collector.remote_collectors[1])

    monkeypatch.setattr(train_module, "build", build)
    monkeypatch.setattr(RunLogger, "log", log)
    try:
        with pytest.raises(RayWorkerError, match=rf"worker \[1\] of {WORKERS} died.*resume=auto"):
            train_module.train(cfg, run_dir)
        assert all(torch.equal(r, seen["acting"]) for r in seen["remote"])     # the learner's weights, remotely
        assert not torch.equal(seen["acting"], seen["initial"])                # after updates that changed them
        # the first batch: one rollout per worker, each from its own seed's first state
        for i, seed in enumerate(worker_seeds(cfg, 0)):
            env = env_factory(cfg, 1, seed)
            assert torch.equal(env.reset()["operator_obs"][0], seen["first"][i])
            env.close()
        assert not torch.equal(*seen["first"])
        assert torch.load(run_dir / ckpt.CHECKPOINT, weights_only=True)["frames"] == 400

        train_module.train(OmegaConf.merge(cfg, {"resume": "auto"}), run_dir)    # new workers, from the checkpoint
        assert torch.load(run_dir / ckpt.CHECKPOINT, weights_only=True)["frames"] == 600
        frames = [f for f, m, _ in metrics(run_dir) if m == "frames_per_s"]                  # none twice
        assert frames == list(range(cfg.collector.frames_per_batch, 601, cfg.collector.frames_per_batch))
    finally:
        for run in built:
            run.collector.shutdown()
        ray.shutdown()
