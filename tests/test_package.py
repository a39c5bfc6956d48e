"""rlops as a library: the wheel, installed outside the checkout, and its TorchRL config-store nodes."""
import email
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).parents[1]
CORE = {"torch", "torchrl", "tensordict", "numpy", "pddl"}
EXTRAS = {"configs", "maniskill", "train", "ray", "slurm", "all", "dev"}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    src = out / "src"           # a copy: building in place would leave build/ in the checkout
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".venv", ".git", "runs", "build", "*.egg-info", "outputs"))
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(src)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return next(out.glob("rlops-*.whl"))


def test_the_wheel_holds_the_library_with_its_data_and_needs_only_the_core(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert {n.split("/")[0] for n in names} == {"rlops", "rlops-0.1.0.dist-info"}     # no envs/, trainers/
    for part in ("objectives.py", "modules.py", "nstep.py", "configs.py", "transforms.py",
                 "examples/lamps_domain.pddl", "examples/lamps_problem.pddl"):
        assert f"rlops/{part}" in names
    meta = email.message_from_bytes(zipfile.ZipFile(wheel).read("rlops-0.1.0.dist-info/METADATA"))
    requires = meta.get_all("Requires-Dist")
    name = lambda r: r.split(";")[0].split("[")[0].split("<")[0].split(">")[0].split("=")[0].strip()
    assert {name(r) for r in requires if "extra ==" not in r} == CORE
    assert set(meta.get_all("Provides-Extra")) == EXTRAS


def test_the_installed_wheel_chains_the_lamp_world_and_trains_on_it_outside_the_checkout(wheel, tmp_path):
    site = tmp_path / "site"
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    script = textwrap.dedent(f'''
        import importlib.util, os, sys
        sys.path = [p for p in sys.path if os.path.realpath(p or ".") != {str(ROOT)!r}]   # the checkout off
        import torch
        import rlops
        assert rlops.__file__.startswith({str(site)!r}), rlops.__file__
        assert importlib.util.find_spec("envs") is None and importlib.util.find_spec("trainers") is None
        from rlops.examples.lamp_world import lamp_policy, operator_lamp_world
        from rlops.modules import MultiHeadActor, MultiHeadCritic
        from rlops.objectives import MultiOperatorSACLoss
        env, task = operator_lamp_world(num_envs=2)
        rollout = env.rollout(60, lamp_policy, break_when_any_done=False)
        assert rollout["next", "terminated"].any(1).all()                 # the planner chained both to the goal
        K = len(task.operators)
        loss = MultiOperatorSACLoss(MultiHeadActor(2, 2, K, hidden=16), MultiHeadCritic(2, 2, K, hidden=16))
        opt = torch.optim.Adam(loss.parameters(), lr=1e-3)
        out = loss(rollout.reshape(-1))
        (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
        opt.step()
        print("ok", K, rollout.shape[1])
    ''')
    ran = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=600,
                         env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"})
    assert ran.returncode == 0, ran.stderr[-3000:]
    assert ran.stdout.split()[:2] == ["ok", "2"]


CONFIG = """
defaults:
  - env@env: transformed_env
  - env@env.base_env: rlops_lamp_world
  - transform@env.transform: rlops_operators
  - rlops_scheduler@env.transform.scheduler: planner
  - network@actor: rlops_multi_head_actor
  - network@critic: rlops_multi_head_critic
  - loss@loss: rlops_multi_operator_sac
  - _self_

env:
  base_env: {num_envs: 4}
  transform:
    domain: ${lamps:lamps_domain.pddl}
    problem: ${lamps:lamps_problem.pddl}
    grounding: rlops.examples.lamp_world.lamp_predicates
    rewards: rlops.examples.lamp_world.lamp_rewards
    observation: rlops.examples.lamp_world.lamp_observation
    observation_dim: 2
    hold_steps: {approach: 1, switch: 1}
    scheduler: {timeout: 20}
actor: {obs_dim: 2, action_dim: 2, num_operators: 2, hidden: 16}
critic: {obs_dim: 2, action_dim: 2, num_operators: 2, hidden: 16}
loss:
  actor: ${actor}
  critic: ${critic}
  gamma: 0.9
"""


def test_torchrl_config_store_composes_rlops_nodes_into_an_env_and_a_loss(tmp_path):
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    import rlops.configs  # noqa: F401  (registers the nodes)
    import torchrl.trainers.algorithms.configs  # noqa: F401
    from rlops.examples.lamp_world import DATA, lamp_policy
    from rlops.modules import operator_policy
    OmegaConf.register_new_resolver("lamps", lambda name: str(DATA / name), replace=True)
    (tmp_path / "lamps.yaml").write_text(CONFIG)
    with initialize_config_dir(str(tmp_path), version_base="1.3"):
        cfg = compose("lamps", overrides=["loss.gamma=0.8", "env.transform.scheduler.seed=3"])
    assert cfg.loss.gamma == 0.8 and cfg.env.transform.scheduler.name == "planner"
    env = instantiate(cfg.env)
    loss = instantiate(cfg.loss)
    assert type(loss).__name__ == "MultiOperatorSACLoss" and loss.gamma == 0.8
    scripted = env.rollout(60, lamp_policy, break_when_any_done=False)
    assert scripted["next", "terminated"].any(1).all()
    learned = env.rollout(20, operator_policy(loss.actor), break_when_any_done=False)
    out = loss(torch.cat([scripted.reshape(-1), learned.reshape(-1).select(*scripted.keys(True, True))]))
    before = loss.critic.head2.weight.detach().clone()
    torch.optim.Adam(loss.parameters(), lr=1e-2).zero_grad()
    (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
    torch.optim.SGD(loss.critic.parameters(), lr=1e-2).step()
    assert not torch.equal(before, loss.critic.head2.weight)


def test_the_tray_env_node_builds_the_operator_env(tmp_path):
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    import envs.configs  # noqa: F401
    (tmp_path / "tray.yaml").write_text("defaults:\n  - env@env: rlops_tray\n  - _self_\n")
    with initialize_config_dir(str(tmp_path), version_base="1.3"):
        cfg = compose("tray", overrides=["env.task=insert", "env.seed=4"])
    env = instantiate(cfg.env)
    try:
        rollout = env.rollout(5)                                     # random actions
        assert rollout["operator_obs"].shape == (1, 5, 34) and rollout["next", "reward"].shape[-1] == 7
        assert env.base_env.task == "insert"
    finally:
        env.close()
