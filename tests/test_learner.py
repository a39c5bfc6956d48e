"""The learner: its device, and updates that skip what is not finite."""
import pytest
import torch
from hydra import compose, initialize_config_dir
from tensordict import TensorDict

from envs.factory import CONF_DIR, load_task
from envs.features import OPERATOR_OBS_DIM
from trainers.algorithms import algorithm
from rlops.planner import Planner
from trainers.learner import Learner, NonFiniteError, resolve_device
from trainers.train import check_config, heads_of

B = 32


def config(*overrides):
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return compose("train", overrides=["learner.hidden=16", "learner.max_nonfinite=3", *overrides])


def batch(K: int, nan: bool = False):
    td = TensorDict({"operator_obs": torch.randn(B, OPERATOR_OBS_DIM), "action": torch.rand(B, 4) * 2 - 1,
                     "next": {"operator_obs": torch.randn(B, OPERATOR_OBS_DIM), "reward": torch.randn(B, K),
                              "terminated": torch.zeros(B, 1, dtype=torch.bool)}}, [B])
    if nan:
        td["next", "reward"][3, 1] = float("nan")
    return td


def make(*overrides):
    cfg = config(*overrides)
    task = load_task(cfg.task)
    return Learner(cfg.learner, algorithm(cfg.algo), OPERATOR_OBS_DIM, 4, *heads_of(cfg, task)), len(task.operators)


def test_a_non_finite_update_changes_nothing_and_is_counted():
    learner, K = make()
    assert learner.update(batch(K)) is not None
    before = {k: v.clone() for k, v in learner.loss.state_dict().items()}
    adam = learner.optim["critic"].state_dict()["state"][0]["step"].clone()
    assert learner.update(batch(K, nan=True)) is None
    assert all(torch.equal(v, learner.loss.state_dict()[k]) for k, v in before.items())
    assert torch.equal(learner.optim["critic"].state_dict()["state"][0]["step"], adam)
    assert learner.nonfinite == 1
    assert learner.update(batch(K)) is not None                      # a good update resets the run of them
    learner.update(batch(K, nan=True))
    learner.update(batch(K, nan=True))
    with pytest.raises(NonFiniteError, match="3 updates in a row"):
        learner.update(batch(K, nan=True))
    assert learner.nonfinite == 4


def test_a_finite_loss_with_a_non_finite_gradient_changes_nothing():
    learner, K = make()
    learner.update(batch(K))
    before = {k: v.clone() for k, v in learner.loss.state_dict().items()}
    learner.actor.head2.weight.register_hook(lambda grad: grad * float("inf"))
    assert learner.update(batch(K)) is None
    assert all(torch.equal(v, learner.loss.state_dict()[k]) for k, v in before.items())
    assert learner.nonfinite == 1


def test_the_learner_runs_on_the_device_asked_for_and_refuses_a_missing_one(monkeypatch):
    learner, K = make("learner.device=cpu")
    assert learner.device == torch.device("cpu") and learner.acting is learner.actor
    assert all(p.device.type == "cpu" for p in learner.loss.parameters())
    again, _ = make("learner.device=auto")
    again.load_state_dict(learner.state_dict())               # a checkpoint loads on either
    assert torch.equal(again.actor.head2.weight.cpu(), learner.actor.head2.weight)
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    assert resolve_device("auto") == torch.device("cuda")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert resolve_device("auto") == torch.device("cpu")
    with pytest.raises(ValueError, match="learner.device=cuda but this machine has no CUDA device"):
        make("learner.device=cuda")
    with pytest.raises(ValueError, match="learner.device='tpu' is unknown"):
        resolve_device("tpu")


@pytest.mark.parametrize("algo, hidden_by_default", [("bc", True), ("dagger", True), ("sacx", False)])
def test_motion_inputs_false_hides_what_reveals_the_previous_action(algo, hidden_by_default):
    """A cloned policy copies the previous action these columns reveal (the copycat problem), so
    cloning hides them unless told otherwise; SAC-X reads them unless told otherwise."""
    from envs.features import MOTION_COLUMNS
    obs = torch.randn(B, OPERATOR_OBS_DIM)
    moved = obs.clone()
    moved[:, MOTION_COLUMNS] = torch.randn(B, len(MOTION_COLUMNS))

    def ignores_motion(learner):
        return torch.equal(learner.actor(obs)[0], learner.actor(moved)[0])

    learner, K = make(f"algo={algo}", "learner.motion_inputs=false")
    assert ignores_motion(learner)
    kept = obs.clone()
    kept[:, 0] += 1.0                                                  # the TCP's position is still read
    assert not torch.allclose(learner.actor(obs)[0], learner.actor(kept)[0])
    assert not ignores_motion(make(f"algo={algo}", "learner.motion_inputs=true")[0])
    assert ignores_motion(make(f"algo={algo}")[0]) == hidden_by_default


def test_scene_objects_widen_the_env_input_and_every_head_reads_them():
    """``env.scene_objects=M`` appends M scene rows to the env's operator input, and the heads are
    built for that width and read those columns (the reach that sweeps a tower must see it)."""
    from omegaconf import OmegaConf
    from envs.factory import make_env
    from envs.features import SCENE_OBJECT_DIM
    cfg = config("env.scene_objects=3")
    width = OPERATOR_OBS_DIM + 3 * SCENE_OBJECT_DIM
    env, task = make_env(cfg.task, OmegaConf.merge(cfg.env, {"num_envs": 1}), cfg.scheduler, cfg.operators)
    td = env.rand_step(env.reset())
    env.close()
    assert env.observation_spec["operator_obs"].shape[-1] == td["next", "operator_obs"].shape[-1] == width
    heads, masks, _ = heads_of(cfg, task)
    assert masks.shape == (len(heads), width) and masks[:, OPERATOR_OBS_DIM:].all()
    learner = Learner(cfg.learner, algorithm(cfg.algo), width, 4, heads, masks)
    obs = torch.randn(B, width)
    moved = obs.clone()
    moved[:, -SCENE_OBJECT_DIM:] += 1.0                               # the farthest scene row
    assert not torch.allclose(learner.actor(obs)[0][:, task.operators.index("reach")],
                              learner.actor(moved)[0][:, task.operators.index("reach")])


def test_scene_inputs_name_the_heads_that_read_the_scene():
    """``learner.scene_inputs=[reach]``: only reach's head moves with the scene rows, the placing
    heads read what they read without the scene; an operator the task lacks is refused by name."""
    from envs.features import SCENE_OBJECT_DIM
    cfg = config("env.scene_objects=3", "learner.scene_inputs=[reach]")
    width = OPERATOR_OBS_DIM + 3 * SCENE_OBJECT_DIM
    task = load_task(cfg.task)
    heads, masks, _ = heads_of(cfg, task)
    reads = dict(zip(heads, masks[:, OPERATOR_OBS_DIM:].any(-1).tolist()))
    assert reads == {name: name == "reach" for name in heads}
    learner = Learner(cfg.learner, algorithm(cfg.algo), width, 4, heads, masks)
    obs = torch.randn(B, width)
    moved = obs.clone()
    moved[:, OPERATOR_OBS_DIM:] += 1.0
    changed = (learner.actor(obs)[0] - learner.actor(moved)[0]).abs().amax((0, 2)) > 0
    assert dict(zip(heads, changed.tolist())) == reads
    with pytest.raises(ValueError, match=r"learner.scene_inputs names \['reech'\], not operators of domain"):
        heads_of(config("env.scene_objects=3", "learner.scene_inputs=[reech]"), task)
    with pytest.raises(ValueError, match=r"learner.scene_inputs=\['reach'\] needs a scene to read: set env.scene_objects"):
        check_config(config("learner.scene_inputs=[reach]"))


def test_the_learner_does_not_import_the_cube_world():
    """The learner gets its heads' inputs from the caller; another TorchRL project's world can use it."""
    import subprocess
    import sys
    out = subprocess.run([sys.executable, "-c", "import sys, trainers.learner; "
                          "print(sorted(m for m in sys.modules if m.split('.')[0] in ('envs', 'mani_skill', 'sapien')))"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "[]"


def test_a_head_of_its_own_target_entropy_moves_its_temperature_the_other_way():
    """``learner.target_entropy={stack: ...}``: the stack head's temperature rises toward an entropy
    above its own while every other head's falls toward SAC's -|A| below theirs."""
    learner, K = make("learner.target_entropy={stack:50.0}")
    stack = load_task(config().task).operators.index("stack")
    before = learner.loss.log_alpha.detach().clone()
    assert learner.update(batch(K)) is not None
    rose = learner.loss.log_alpha.detach() > before
    assert rose[stack] and not rose[torch.arange(K) != stack].any()
    with pytest.raises(ValueError, match=r"learner.target_entropy names \['stak'\], which this run does not train"):
        make("learner.target_entropy={stak:-1.0}")
    flat, _ = make("algo=sac", "learner.target_entropy={stack:-1.0}")      # a recipe's baseline stays SAC
    assert flat.loss.target_entropy.tolist() == [-4.0]


@pytest.mark.parametrize("crossq", ["false", "true"])
def test_with_a_policy_delay_the_actor_and_temperatures_step_on_every_dth_update_the_critic_on_each(crossq):
    learner, K = make("learner.policy_delay=3", f"learner.crossq={crossq}")
    snapshot = lambda: ([p.clone() for p in learner.actor.parameters()], learner.loss.log_alpha.clone(),
                        [p.clone() for p in learner.loss.critic.parameters()])
    changed = lambda a, b: any(not torch.equal(x, y) for x, y in zip(a, b))
    moved = []
    for _ in range(4):
        actor, alpha, critic = snapshot()
        out = learner.update(batch(K))
        now = snapshot()
        moved.append((changed(actor, now[0]), not torch.equal(alpha, now[1]), changed(critic, now[2]), "loss_actor" in out.keys()))
    assert moved == [(True, True, True, True), (False, False, True, False), (False, False, True, False), (True, True, True, True)]
    assert make("learner.policy_delay=3")[0].state_dict()["updates"] == 0 and learner.state_dict()["updates"] == 4
    with pytest.raises(ValueError, match="policy_delay=0"):
        make("learner.policy_delay=0")


def test_learner_heads_trains_those_heads_only_and_refuses_a_list_without_a_planned_operator():
    assert [load_task(config().task).operators[k] for k in Planner(load_task(config().task)).scheduled_operators()] \
        == ["open", "close", "reach", "lift", "move", "stack"]              # STACK's plans never insert
    learner, K = make("learner.heads=[open,close,reach,lift,move,stack]", "learner.crossq=true")
    assert learner.trained_heads == ("open", "close", "reach", "lift", "move", "stack")
    assert learner.loss.critic.num_operators == 6 and learner.actor.num_operators == K == 7
    insert_head = learner.actor.head1.weight[6].clone()
    out = learner.update(batch(K))
    assert out["per_operator", "loss_qvalue"].shape == (6,)
    assert torch.equal(learner.actor.head1.weight[6], insert_head)      # untrained, and still there to act
    with pytest.raises(ValueError, match=r"leaves out \['reach'\], which the planner schedules"):
        make("learner.heads=[open,close,lift,move,stack]")
    with pytest.raises(ValueError, match=r"names \['grasp'\], not operators"):
        make("learner.heads=[open,close,reach,lift,move,stack,grasp]")
    with pytest.raises(ValueError, match="set learner.heads=null"):
        make("learner.heads=[open,close,reach,lift,move,stack]", "algo=bc")
