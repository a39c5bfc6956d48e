import pytest
import torch
from omegaconf import OmegaConf

from envs.factory import CONF_DIR, make_env


def conf(path: str):
    return OmegaConf.load(CONF_DIR / path)


@pytest.fixture
def make_operator_env():
    """Factory for the operator-conditioned tray env of a task (planner scheduler by default)."""
    made = []

    def _make(task: str, scheduler: str = "planner", num_envs: int = 1, seed: int = 0, **sched):
        sched_cfg = OmegaConf.merge(conf(f"scheduler/{scheduler}.yaml"), sched)
        env_cfg = OmegaConf.merge(conf("env/tray.yaml"), {"num_envs": num_envs})
        env, task_model = make_env(conf(f"task/{task}.yaml"), env_cfg, sched_cfg, conf("operators/paper.yaml"),
                                   seed=seed)
        made.append(env)
        return env, task_model

    yield _make
    for env in made:
        env.close()


def place_cube(env, i: int, xyz, yaw: float = 0.0, sim: int = 0, quat=None):
    """Put cube i of the (base) ManiSkillEnv at a known pose (``quat``, wxyz, overrides ``yaw``)."""
    from mani_skill.utils.structs import Pose
    import math
    task = env._sims[sim]
    q = torch.tensor([[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]] if quat is None else [quat])
    task.cubes[i].set_pose(Pose.create_from_pq(torch.tensor([xyz], dtype=torch.float32), q))
    task.cubes[i].set_linear_velocity(torch.zeros(1, 3))
    task.cubes[i].set_angular_velocity(torch.zeros(1, 3))
