"""Held exploration (rlops.exploration): what it changes of an action, when, and that a real
collector's recorded actions are the held ones."""
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from rlops.exploration import HeldActionNoise

A = 4


def step(noise, operator, action=None):
    n = len(operator)
    action = torch.zeros(n, A) if action is None else action
    td = TensorDict({"action": action.clone(), "operator": torch.tensor(operator).reshape(n, 1)}, batch_size=[n])
    return noise(td)["action"]


def test_a_hold_keeps_one_draw_on_its_dims_for_its_steps_then_lets_the_policy_act():
    torch.manual_seed(0)
    noise = HeldActionNoise(dims=[3], prob=1.0, steps=3, operators=[2])
    held = [step(noise, [2, 0]) for _ in range(3)]
    assert all(torch.equal(h[0, 3], held[0][0, 3]) for h in held) and held[0][0, 3] != 0
    assert all(torch.equal(h[0, :3], torch.zeros(3)) for h in held)      # other dims: the policy's
    assert all(torch.equal(h[1], torch.zeros(A)) for h in held)          # another operator: untouched
    after = step(noise, [2, 0])                                          # prob 1: a new hold, a new draw
    assert after[0, 3] != held[0][0, 3]


def test_no_hold_begins_at_probability_zero_and_an_operator_switch_ends_one():
    noise = HeldActionNoise(dims=[3], prob=0.0, steps=5, operators=[2])
    assert torch.equal(step(noise, [2]), torch.zeros(1, A))
    noise = HeldActionNoise(dims=[3], prob=1.0, steps=5, operators=[2])
    assert step(noise, [2])[0, 3] != 0
    noise.prob = 0.0
    assert torch.equal(step(noise, [1]), torch.zeros(1, A))             # switched: the hold is over
    assert torch.equal(step(noise, [2]), torch.zeros(1, A))             # and does not come back


def test_deterministic_acting_is_untouched():
    noise = HeldActionNoise(dims=[3], prob=1.0, steps=5)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        assert torch.equal(step(noise, [0, 1]), torch.zeros(2, A))


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match="prob"):
        HeldActionNoise(dims=[3], prob=1.5, steps=5)
    with pytest.raises(ValueError, match="steps"):
        HeldActionNoise(dims=[3], prob=0.1, steps=0)


def compose(*overrides):
    from hydra import compose as hydra_compose, initialize_config_dir
    from envs.factory import CONF_DIR
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return hydra_compose("train", overrides=["learner.hidden=32", *overrides])


def test_the_collector_records_the_held_gripper_command_of_the_operators_named():
    from envs.factory import load_task
    from envs.features import OPERATOR_OBS_DIM
    from rlops.modules import operator_policy
    from trainers.collectors import make_collector
    from trainers.learner import Learner
    from trainers.algorithms import algorithm
    from trainers.train import exploring, heads_of
    cfg = compose("exploration.hold.operators=[reach,open,close,lift,move,stack,insert]",
                  "exploration.hold.prob=1.0", "exploration.hold.steps=1000",
                  "collector.frames_per_batch=30", "collector.warmup_frames=0")
    task = load_task(cfg.task)
    learner = Learner(cfg.learner, algorithm("sacx"), OPERATOR_OBS_DIM, A, *heads_of(cfg, task))
    collector = make_collector(cfg, exploring(cfg, task, operator_policy(learner.acting)), 0, 30)
    try:
        batch = next(iter(collector))
    finally:
        collector.shutdown()
    grip = batch["action"][..., 3].reshape(-1)
    assert torch.allclose(grip, grip[0].expand_as(grip))                 # one draw, held through every step
    assert batch["action"][..., 0].reshape(-1).unique().numel() > 1       # the arm still follows the heads
    with pytest.raises(ValueError, match="not operators of task=stack"):
        exploring(compose("exploration.hold.operators=[push]"), task, None)
