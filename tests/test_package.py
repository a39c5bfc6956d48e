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


@pytest.fixture(scope="module", autouse=True)
def config_store_restored():
    """This module fills Hydra's process-wide ConfigStore with TorchRL's and rlops' nodes (a ``checkpoint``
    group among them), which no rlops entry point loads: later tests compose as the entry points do."""
    from hydra.core.config_store import ConfigStore
    repo = ConfigStore.instance().repo
    before = set(repo)
    yield
    for group in set(repo) - before - {"hydra", "_dummy_empty_config_.yaml"}:   # Hydra's own, filled on first use
        del repo[group]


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


# the lamp world's operator env, which every config below composes
LAMP_ENV = """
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
"""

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

""" + LAMP_ENV + """actor: {obs_dim: 2, action_dim: 2, num_operators: 2, hidden: 16}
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


def compose_lamps(tmp_path, config: str, overrides: list[str]):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    import rlops.configs  # noqa: F401  (registers the nodes)
    import torchrl.trainers.algorithms.configs  # noqa: F401
    from rlops.examples.lamp_world import DATA
    OmegaConf.register_new_resolver("lamps", lambda name: str(DATA / name), replace=True)
    (tmp_path / "lamps.yaml").write_text(config)
    with initialize_config_dir(str(tmp_path), version_base="1.3"):
        return compose("lamps", overrides=overrides)


@pytest.mark.parametrize("name, options", [("planner", []), ("uniform", []), ("learned", []),
                                           ("weighted", ["env.transform.scheduler.main=switch"]),
                                           ("fixed", ["env.transform.scheduler.operator=approach"])])
def test_every_scheduler_node_builds_its_scheduler(tmp_path, name, options):
    from hydra.utils import instantiate
    from rlops.schedulers import SCHEDULERS
    from rlops.transforms import schedule_of
    cfg = compose_lamps(tmp_path, CONFIG, [f"rlops_scheduler@env.transform.scheduler={name}", *options])
    env = instantiate(cfg.env)
    scheduler = schedule_of(env).scheduler
    assert type(scheduler) is SCHEDULERS[name]
    assert env.rollout(5)["operator"].shape == (4, 5, 1)
    if name == "fixed":
        assert (env.rollout(5)["operator"] == 0).all()              # approach, whatever holds


BC_CONFIG = """
defaults:
  - env@env: transformed_env
  - env@env.base_env: rlops_lamp_world
  - transform@env.transform: rlops_operators
  - rlops_scheduler@env.transform.scheduler: planner
  - network@actor: rlops_multi_head_actor
  - loss@loss: rlops_operator_bc
  - _self_

""" + LAMP_ENV + """actor: {obs_dim: 2, action_dim: 2, num_operators: 2, hidden: 16}
loss:
  actor: ${actor}
  margin: 0.01
"""


def test_the_behaviour_cloning_loss_node_clones_the_scripted_lamp_operators(tmp_path):
    from hydra.utils import instantiate
    from rlops.examples.lamp_world import lamp_policy
    cfg = compose_lamps(tmp_path, BC_CONFIG, [])
    env, loss = instantiate(cfg.env), instantiate(cfg.loss)
    assert type(loss).__name__ == "OperatorBCLoss" and loss.margin == 0.01
    demos = env.rollout(40, lamp_policy, break_when_any_done=False).reshape(-1)
    optim = torch.optim.Adam(loss.parameters(), lr=1e-2)
    first = None
    for _ in range(30):
        out = loss(demos)
        total = out["loss_actor"] + out["loss_scale"]
        first = total.item() if first is None else first
        optim.zero_grad()
        total.backward()
        optim.step()
    assert total.item() < first


SCALED_REWARDS = '''
from rlops.examples.lamp_world import lamp_rewards


class ScaledLampRewards:
    """lamp_rewards times ``scale``: a callable given as a class, built with callable_kwargs."""

    def __init__(self, task, scale):
        self.scale = scale

    def __call__(self, td, next_td):
        rewards, success = lamp_rewards(td, next_td)
        return rewards * self.scale, success
'''


def test_callable_kwargs_build_a_callable_given_as_a_class(tmp_path, monkeypatch):
    from hydra.utils import instantiate
    from rlops.examples.lamp_world import lamp_policy
    (tmp_path / "scaled_lamp_rewards.py").write_text(SCALED_REWARDS)
    monkeypatch.syspath_prepend(str(tmp_path))
    rollouts = []
    for rewards in ("rlops.examples.lamp_world.lamp_rewards", "scaled_lamp_rewards.ScaledLampRewards"):
        cfg = compose_lamps(tmp_path, CONFIG, [f"env.transform.rewards={rewards}",
                                               "+env.transform.callable_kwargs.scale=3.0"])
        rollouts.append(instantiate(cfg.env).rollout(10, lamp_policy, break_when_any_done=False))
    plain, scaled = (r["next", "reward"] for r in rollouts)
    assert plain.abs().sum() > 0 and torch.allclose(scaled, 3.0 * plain)


def test_every_python_block_of_the_readme_runs(tmp_path):
    """As a reader pastes it, in a fresh interpreter outside the checkout."""
    import re
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, flags=re.S)
    assert blocks
    for block in blocks:
        out = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]


@pytest.mark.parametrize("name", ["runs", "transforms_quickstart", "scheduler_comparison"])
def test_every_notebook_is_committed_with_its_figures(name):
    """A reader on a fresh clone sees the figures without running anything."""
    import nbformat
    nb = nbformat.read(Path(__file__).parents[1] / "notebooks" / f"{name}.ipynb", as_version=4)
    assert any(o.get("output_type") == "display_data" for c in nb.cells for o in c.get("outputs", []))
