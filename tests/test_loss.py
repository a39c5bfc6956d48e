"""The multi-operator SAC loss equals K separate TorchRL SACLoss instances on one batch."""
import copy

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import NormalParamExtractor, ProbabilisticActor, TanhNormal
from torchrl.objectives import SACLoss

from rlops.objectives import MultiOperatorSACLoss
from rlops.modules import MultiHeadActor, MultiHeadCritic

B, D, A, K, H, GAMMA = 16, 12, 4, 3, 32, 0.9


class ActorHead(nn.Module):
    """Operator k's policy as a standalone network: a copy of the shared trunk and of head k."""

    def __init__(self, actor: MultiHeadActor, k: int):
        super().__init__()
        self.trunk = copy.deepcopy(actor.trunk)
        self.w1 = nn.Parameter(actor.head1.weight[k].detach().clone())
        self.b1 = nn.Parameter(actor.head1.bias[k].detach().clone())
        self.w2 = nn.Parameter(actor.head2.weight[k].detach().clone())
        self.b2 = nn.Parameter(actor.head2.bias[k].detach().clone())
        self.extract = NormalParamExtractor()

    def forward(self, obs):
        h = torch.relu(self.trunk(obs) @ self.w1 + self.b1)
        return self.extract(h @ self.w2 + self.b2)


class CriticHead(nn.Module):
    """Twin j of operator k's critic as a standalone network."""

    def __init__(self, critic: MultiHeadCritic, j: int, k: int):
        super().__init__()
        grab = lambda t: nn.Parameter(t.detach().clone())
        self.t1w, self.t1b = grab(critic.trunk1.weight[j]), grab(critic.trunk1.bias[j])
        self.t2w, self.t2b = grab(critic.trunk2.weight[j]), grab(critic.trunk2.bias[j])
        self.h1w, self.h1b = grab(critic.head1.weight[j, k]), grab(critic.head1.bias[j, k])
        self.h2w, self.h2b = grab(critic.head2.weight[j, k]), grab(critic.head2.bias[j, k])

    def forward(self, obs, action):
        z = torch.relu(torch.relu(obs @ self.t1w + self.t1b) @ self.t2w + self.t2b)
        return torch.relu(torch.cat([z, action], -1) @ self.h1w + self.h1b) @ self.h2w + self.h2b


@pytest.fixture
def fixed_noise(monkeypatch):
    """Both implementations draw the same reparameterisation noise: a fixed pattern over
    (batch row, action dim), so one [B, K, A] draw equals K draws of [B, A]."""
    def rsample(self, sample_shape=torch.Size()):
        shape = self._extended_shape(sample_shape)
        b = torch.arange(shape[0]).reshape(-1, *[1] * (len(shape) - 1))
        a = torch.arange(shape[-1])
        return self.loc + self.scale * torch.sin(1.3 * b + 0.7 * a)
    monkeypatch.setattr(torch.distributions.Normal, "rsample", rsample)


def batch():
    g = torch.Generator().manual_seed(0)
    return TensorDict({
        "operator_obs": torch.randn(B, D, generator=g),
        "action": torch.rand(B, A, generator=g) * 2 - 1,
        ("next", "operator_obs"): torch.randn(B, D, generator=g),
        ("next", "reward"): torch.randn(B, K, generator=g),
        ("next", "terminated"): torch.rand(B, 1, generator=g) < 0.2,
    }, [B])


def torchrl_losses(actor, critic):
    losses = []
    for k in range(K):
        policy = ProbabilisticActor(
            TensorDictModule(ActorHead(actor, k), in_keys=["operator_obs"], out_keys=["loc", "scale"]),
            in_keys=["loc", "scale"], distribution_class=TanhNormal,
            distribution_kwargs={"low": -1.0, "high": 1.0}, spec=Bounded(-1.0, 1.0, (A,)))
        qnets = [TensorDictModule(CriticHead(critic, j, k), in_keys=["operator_obs", "action"],
                                  out_keys=["state_action_value"]) for j in range(2)]
        loss = SACLoss(policy, qnets, num_qvalue_nets=2, loss_function="l2", alpha_init=0.2,
                       target_entropy=-float(A))
        loss.make_value_estimator(gamma=GAMMA)
        losses.append(loss)
    return losses


def move_targets(ours, theirs):
    """Target critics that differ from the online ones, the same in both implementations."""
    t = ours.target_critic
    with torch.no_grad():
        for p in t.parameters():
            p.add_(0.1 * torch.randn_like(p))
        for k, loss in enumerate(theirs):
            params = loss.target_qvalue_network_params["module"]
            for name, value in {"t1w": t.trunk1.weight, "t1b": t.trunk1.bias, "t2w": t.trunk2.weight,
                                "t2b": t.trunk2.bias, "h1w": t.head1.weight[:, k], "h1b": t.head1.bias[:, k],
                                "h2w": t.head2.weight[:, k], "h2b": t.head2.bias[:, k]}.items():
                params[name].data.copy_(value)


@pytest.mark.parametrize("moved_targets,n_step", [(False, False), (True, False), (True, True)])
def test_equals_k_torchrl_sac_losses(fixed_noise, moved_targets, n_step):
    torch.manual_seed(0)
    actor, critic = MultiHeadActor(D, A, K, hidden=H), MultiHeadCritic(D, A, K, hidden=H)
    ours = MultiOperatorSACLoss(actor, critic, gamma=GAMMA, bootstrap_through_task_end=False)   # as SACLoss
    theirs = torchrl_losses(actor, critic)
    if moved_targets:
        move_targets(ours, theirs)
    data = batch()
    if n_step:      # gamma ** m per transition, as TorchRL's TD0 estimator reads steps_to_next_obs
        data["steps_to_next_obs"] = torch.randint(1, 4, (B, 1), generator=torch.Generator().manual_seed(1))
    out = ours(data.clone())
    total = out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]
    total.backward()
    ref_total = 0
    for k, loss in enumerate(theirs):
        td = data.clone()
        td["next", "reward"] = data["next", "reward"][:, k:k + 1]
        td["next", "done"] = td["next", "terminated"]
        ref = loss(td)
        for name in ("actor", "qvalue", "alpha"):
            assert torch.allclose(out["per_operator", f"loss_{name}"][k], ref[f"loss_{name}"], atol=1e-5), (name, k)
        ref_total = ref_total + ref["loss_actor"] + ref["loss_qvalue"] + ref["loss_alpha"]
    ref_total.backward()
    assert torch.allclose(total, ref_total, atol=1e-5)
    # gradients: head k equals operator k's copy; shared trunks get the sum over operators
    for k, loss in enumerate(theirs):
        p = dict(loss.actor_network_params.flatten_keys(".").items())
        grad = lambda name: next(v.grad for key, v in p.items() if key.endswith(name))
        assert torch.allclose(actor.head1.weight.grad[k], grad("w1"), atol=1e-5)
        assert torch.allclose(actor.head2.bias.grad[k], grad("b2"), atol=1e-5)
        q = dict(loss.qvalue_network_params.flatten_keys(".").items())
        qgrad = lambda name: next(v.grad for key, v in q.items() if key.endswith(name))
        assert torch.allclose(critic.head1.weight.grad[:, k], qgrad("h1w"), atol=1e-5)
        assert torch.allclose(critic.head2.bias.grad[:, k], qgrad("h2b"), atol=1e-5)
        assert torch.allclose(ours.log_alpha.grad[k], loss.log_alpha.grad, atol=1e-5)
    trunk_sum = sum(dict(l.actor_network_params.flatten_keys(".").items())
                    [next(key for key in l.actor_network_params.flatten_keys(".").keys() if "trunk.0.weight" in key)].grad
                    for l in theirs)
    assert torch.allclose(actor.trunk[0].weight.grad, trunk_sum, atol=1e-5)
    critic_trunk_sum = sum(dict(l.qvalue_network_params.flatten_keys(".").items())["module.t1w"].grad for l in theirs)
    assert torch.allclose(critic.trunk1.weight.grad, critic_trunk_sum, atol=1e-5)   # the twins' shared trunks


def test_operator_heads_bootstrap_through_the_task_end(fixed_noise):
    """The task's success ends the episode; for an operator it is a time limit, not a terminal state."""
    torch.manual_seed(0)
    actor, critic = MultiHeadActor(D, A, K, hidden=H), MultiHeadCritic(D, A, K, hidden=H)
    data = batch()
    assert data["next", "terminated"].any()
    never_ends = data.clone()
    never_ends["next", "terminated"] = torch.zeros_like(data["next", "terminated"])
    operator = MultiOperatorSACLoss(actor, critic, gamma=GAMMA)
    task = MultiOperatorSACLoss(actor, critic, gamma=GAMMA, bootstrap_through_task_end=False)
    q = lambda loss, td: loss(td.clone())["per_operator", "loss_qvalue"]
    assert torch.allclose(q(operator, data), q(task, never_ends))
    assert not torch.allclose(q(task, data), q(task, never_ends))


def test_bootstrap_reads_the_next_state_under_the_step_binding(fixed_noise):
    torch.manual_seed(0)
    actor, critic = MultiHeadActor(D, A, K, hidden=H), MultiHeadCritic(D, A, K, hidden=H)
    loss = MultiOperatorSACLoss(actor, critic, gamma=GAMMA)
    data = batch()
    under_step_binding = torch.randn(B, D)
    with_key = data.clone()
    with_key["next", "operator_obs_bootstrap"] = under_step_binding
    swapped = data.clone()
    swapped["next", "operator_obs"] = under_step_binding
    q = lambda td: loss(td)["per_operator", "loss_qvalue"]
    assert torch.allclose(q(with_key), q(swapped)) and not torch.allclose(q(with_key), q(data.clone()))


def test_each_head_reads_only_its_columns():
    torch.manual_seed(0)
    mask = torch.ones(K, D, dtype=torch.bool)
    mask[0, -3:] = False                                     # head 0 does not read the last 3 columns
    actor = MultiHeadActor(D, A, K, hidden=H, head_inputs=mask)
    critic = MultiHeadCritic(D, A, K, hidden=H, head_inputs=mask)
    obs, other = torch.randn(B, D), torch.randn(B, D)
    other[:, :-3] = obs[:, :-3]                              # differs in the masked columns only
    act = torch.rand(B, K, A) * 2 - 1
    (loc, _), (loc2, _) = actor(obs), actor(other)
    q, q2 = critic(obs, act), critic(other, act)
    assert torch.allclose(loc[:, 0], loc2[:, 0]) and torch.allclose(q[..., 0], q2[..., 0])
    assert not torch.allclose(loc[:, 1], loc2[:, 1]) and not torch.allclose(q[..., 1], q2[..., 1])
    assert len(actor.inputs.masks) == 2                      # the trunk runs once per distinct mask


def test_soft_target_update_moves_by_tau():
    actor, critic = MultiHeadActor(D, A, K, hidden=H), MultiHeadCritic(D, A, K, hidden=H)
    loss = MultiOperatorSACLoss(actor, critic)
    with torch.no_grad():
        for p in critic.parameters():
            p.add_(1.0)
    before = [p.clone() for p in loss.target_critic.parameters()]
    loss.update_target(0.005)
    for b, t, p in zip(before, loss.target_critic.parameters(), critic.parameters()):
        assert torch.allclose(t, b + 0.005 * (p - b), atol=1e-6)


def test_n_step_returns_across_batches_and_episode_ends():
    from tensordict import TensorDict
    from rlops.nstep import NStep

    def rollout(T, t0):
        t = torch.arange(t0, t0 + T, dtype=torch.float32)
        done = torch.zeros(1, T, 1, dtype=torch.bool)
        done[0, (t == 4).nonzero().flatten()] = True                          # the episode ends at step 4
        return TensorDict({"operator_obs": t.view(1, T, 1), "next": {
            "operator_obs": (t + 1).view(1, T, 1), "reward": torch.stack([t, 2 * t], -1).view(1, T, 2),
            "task_reward": t.view(1, T, 1), "done": done, "terminated": done.clone()}}, [1, T])

    whole = NStep(3, 0.5)(rollout(10, 0))                                     # steps 0..7 ready
    nstep = NStep(3, 0.5)
    split = torch.cat([nstep(rollout(4, 0)), nstep(rollout(6, 4))])           # same steps, two batches
    assert whole.shape == split.shape == (8,)
    for key in (("next", "reward"), ("next", "operator_obs"), ("next", "terminated"), "steps_to_next_obs"):
        assert torch.equal(whole[key], split[key]), key
    r, steps = whole["next", "reward"][:, 0], whole["steps_to_next_obs"][:, 0]
    assert r[0] == 0 + 0.5 * 1 + 0.25 * 2 and steps[0] == 3 and whole["next", "operator_obs"][0, 0] == 3
    assert r[3] == 3 + 0.5 * 4 and steps[3] == 2 and whole["next", "terminated"][3]   # stops at the end
    assert r[4] == 4 and steps[4] == 1                                          # the last step alone
    assert torch.equal(whole["next", "task_reward"][:, 0], r)                  # every reward key
    assert torch.equal(whole["next", "reward"][:, 1], 2 * r)                   # every operator's column


def test_flat_sac_reads_the_task_reward_only(fixed_noise):
    torch.manual_seed(0)
    actor, critic = MultiHeadActor(D, A, 1, hidden=H), MultiHeadCritic(D, A, 1, hidden=H)
    flat = MultiOperatorSACLoss(actor, critic, gamma=GAMMA, bootstrap_through_task_end=False)
    flat.set_keys(reward="task_reward")
    data = batch()
    data["next", "task_reward"] = torch.randn(B, 1)
    q = lambda td: flat(td)["loss_qvalue"]
    perturbed_operators = data.clone()
    perturbed_operators["next", "reward"] += 5.0
    perturbed_task = data.clone()
    perturbed_task["next", "task_reward"] += 5.0
    assert torch.equal(q(data.clone()), q(perturbed_operators)) and not torch.allclose(q(data.clone()), q(perturbed_task))


def test_behaviour_cloning_leaves_a_head_without_rows_untouched():
    from rlops.objectives import OperatorBCLoss
    torch.manual_seed(0)
    actor = MultiHeadActor(D, A, K, hidden=H)
    data = batch()
    data["operator"] = torch.tensor([0, 2] * (B // 2)).unsqueeze(-1)            # no row of operator 1
    data["action"] = data["action"].clamp(-0.99, 0.99)
    OperatorBCLoss(actor)(data)["loss_actor"].backward()
    assert actor.head2.weight.grad[1].abs().max() == 0 and actor.head1.bias.grad[1].abs().max() == 0
    assert actor.head2.weight.grad[0].abs().max() > 0 and actor.head2.weight.grad[2].abs().max() > 0


def test_a_layer_norm_critic_normalises_its_layers_and_its_actor_term_moves_the_actor_only(fixed_noise):
    torch.manual_seed(0)
    actor, critic = MultiHeadActor(D, A, K, hidden=H), MultiHeadCritic(D, A, K, hidden=H, layer_norm=True)
    plain = MultiHeadCritic(D, A, K, hidden=H)
    plain.load_state_dict(critic.state_dict(), strict=False)          # the same linear layers
    obs, act = torch.randn(B, D), torch.rand(B, K, A) * 2 - 1
    q = critic(obs, act)
    with torch.no_grad():                                              # a layer's scale is normalised away
        for c in (critic, plain):
            c.trunk1.weight.mul_(10.0), c.trunk1.bias.mul_(10.0)
    assert torch.allclose(critic(obs, act), q, atol=1e-5) and not torch.allclose(plain(obs, act), q, atol=1e-2)
    loss = MultiOperatorSACLoss(actor, critic, gamma=GAMMA)
    loss(batch())["loss_actor"].backward()
    assert all(p.grad is None for p in critic.parameters())           # the norms' weights are detached too
    assert actor.head1.weight.grad.abs().sum() > 0


def test_behaviour_cloning_pulls_the_mean_to_the_labels_however_wide_the_head():
    """Finding 8: by likelihood alone a head that has grown a wide scale barely feels where its
    mean is (a DAgger stack head sat at mean 0, scale 3.4, where 79 % of its labels were -1); the
    mean is regressed onto the labels, so its pull is the same at any scale."""
    from rlops.objectives import OperatorBCLoss
    data = batch()
    data["operator"] = (torch.arange(B) % K).unsqueeze(-1)
    data["action"] = data["action"].clamp(-0.9, 0.9)
    pulls = []
    for scale_bias in (-2.0, 4.0):                  # scale about 0.1, then about 4
        torch.manual_seed(0)
        actor = MultiHeadActor(D, A, K, hidden=H)
        with torch.no_grad():
            actor.head2.bias[..., A:] = scale_bias
        out = OperatorBCLoss(actor)(data)
        sum(v for k, v in out.items() if k.startswith("loss_")).backward()      # as the learner steps
        pulls.append(actor.head2.bias.grad[..., :A].clone())
    assert pulls[0].abs().max() > 0 and torch.allclose(pulls[0], pulls[1]), (pulls[0], pulls[1])


def test_behaviour_cloning_moves_each_head_to_its_own_labels():
    """A few steps on fixed labels bring each scheduled head's deterministic action closer to its
    operator's labels (a flipped sign or another head's labels would move it away)."""
    from rlops.objectives import OperatorBCLoss
    torch.manual_seed(0)
    actor = MultiHeadActor(D, A, K, hidden=H)
    data = batch()
    data["operator"] = (torch.arange(B) % K).unsqueeze(-1)
    data["action"] = data["action"].clamp(-0.9, 0.9)
    rows, op = torch.arange(B), data["operator"].squeeze(-1)

    def error():
        with torch.no_grad():
            return (torch.tanh(actor(data["operator_obs"])[0][rows, op]) - data["action"]).abs().mean()

    loss, optim, before = OperatorBCLoss(actor), torch.optim.Adam(actor.parameters(), lr=1e-2), error()
    for _ in range(50):
        optim.zero_grad()
        sum(v for k, v in loss(data).items() if k.startswith("loss_")).backward()
        optim.step()
    assert error() < 0.5 * before, (before, error())


def test_an_actor_asked_for_some_heads_runs_those_on_their_own_inputs():
    torch.manual_seed(0)
    inputs = torch.ones(K, D, dtype=torch.bool)
    inputs[0, :3] = inputs[2, 5:] = False                  # three input groups
    actor, obs = MultiHeadActor(D, A, K, hidden=H, head_inputs=inputs), torch.randn(B, D)
    for got, want in zip(actor(obs, torch.tensor([2, 0])), actor(obs)):
        assert torch.allclose(got, want[:, [2, 0]])


def test_a_loss_over_some_heads_equals_the_full_loss_on_those_heads_and_leaves_the_others_untouched(fixed_noise):
    torch.manual_seed(0)
    heads = [0, 2]                                       # not a prefix: the reward columns are picked, not cut
    actor, full = MultiHeadActor(D, A, K, hidden=H), MultiHeadCritic(D, A, K, hidden=H)
    part = MultiHeadCritic(D, A, len(heads), hidden=H)
    with torch.no_grad():                                # the part's critic heads are the full one's heads 0 and 2
        for name, p in part.named_parameters():
            source = dict(full.named_parameters())[name]
            p.copy_(source[:, heads] if name.startswith("head") else source)
    with pytest.raises(ValueError, match="critic has 3 heads"):
        MultiOperatorSACLoss(actor, full, gamma=GAMMA, heads=heads)
    ours = MultiOperatorSACLoss(actor, part, gamma=GAMMA, heads=heads)
    out, everything = ours(batch()), MultiOperatorSACLoss(actor, full, gamma=GAMMA)(batch())
    for key in ("loss_qvalue", "loss_actor", "loss_alpha", "q", "entropy"):
        assert torch.allclose(out["per_operator", key], everything["per_operator", key][heads], rtol=1e-5), key
    (out["loss_qvalue"] + out["loss_actor"]).backward()
    assert actor.head1.weight.grad[1].abs().sum() == 0 and actor.head1.weight.grad[heads].abs().sum() > 0


def test_batch_renorm_normalises_by_the_batch_only_in_the_critics_update_and_tracks_running_statistics():
    from rlops.modules import BatchedRenorm
    torch.manual_seed(0)
    norm = BatchedRenorm((2,), 5, momentum=0.5, warmup_steps=1)
    x = torch.randn(2, 64, 5) * 3 + 1
    y = norm(x, batch_stats=True)                       # warm-up: plain batch normalisation, per group
    assert torch.allclose(y.mean(-2), torch.zeros(2, 5), atol=1e-5) and torch.allclose(y.std(-2, unbiased=False), torch.ones(2, 5), atol=1e-3)
    assert torch.allclose(norm.running_mean, 0.5 * x.mean(-2, keepdim=True))
    one = norm(x[:, :1])                               # running statistics: a row is normalised alone as in any batch
    assert torch.allclose(one, norm(x)[:, :1]) and norm.steps == 1
    shifted = norm(x + 10, batch_stats=True)            # past warm-up, renormalised: d carries the shift the running mean lacks
    assert (shifted.mean(-2) > 1).all()


@pytest.mark.parametrize("renorm", [False, True])
def test_batch_renorm_written_out_gradient_matches_autograd_of_its_formula(renorm):
    from rlops.modules import BatchedRenorm
    torch.manual_seed(0)
    norm = BatchedRenorm((2, 3), 5, warmup_steps=0 if renorm else 10).double()
    with torch.no_grad():
        norm.weight.uniform_(0.5, 1.5), norm.bias.normal_(), norm.running_mean.normal_(), norm.running_var.uniform_(0.2, 2)
    x = (torch.randn(2, 3, 16, 5, dtype=torch.float64) * 3 + 1).requires_grad_()
    mean, var = x.mean(-2, keepdim=True), x.var(-2, unbiased=False, keepdim=True)     # before the update moves them
    std, running_std = (var + norm.eps).sqrt(), (norm.running_var + norm.eps).sqrt()
    r = (std.detach() / running_std).clamp(1 / norm.max_r, norm.max_r) if renorm else 1.0   # r and d: constants
    d = ((mean.detach() - norm.running_mean) / running_std).clamp(-norm.max_d, norm.max_d) if renorm else 0.0
    expected = ((x - mean) / std * r + d) * norm.weight + norm.bias
    y, g = norm(x, batch_stats=True), torch.randn_like(x)
    assert torch.allclose(y, expected)
    params = (x, norm.weight, norm.bias)
    for ours, theirs in zip(torch.autograd.grad(y, params, g), torch.autograd.grad(expected, params, g)):
        assert torch.allclose(ours, theirs)


def test_crossq_scores_current_and_next_actions_in_one_normalised_pass_without_a_target_critic(fixed_noise):
    from rlops.crossq import MultiOperatorCrossQLoss
    torch.manual_seed(0)
    actor, critic = MultiHeadActor(D, A, K, hidden=H), MultiHeadCritic(D, A, K, hidden=H, batch_renorm=True)
    with pytest.raises(ValueError, match="batch_renorm=True"):
        MultiOperatorCrossQLoss(actor, MultiHeadCritic(D, A, K, hidden=H), gamma=GAMMA)
    loss = MultiOperatorCrossQLoss(actor, critic, gamma=GAMMA)
    assert not hasattr(loss, "target_critic")
    data, twin = batch(), copy.deepcopy(critic)
    out = loss(data)
    obs, nxt = data["operator_obs"], data["next", "operator_obs"]
    with torch.no_grad():                                # by hand, on a copy: one pass over [s; s'], its next half the target
        loc, scale = actor(nxt)
        next_action = TanhNormal(loc, scale, low=-1.0, high=1.0).rsample()
        next_log_prob = TanhNormal(loc, scale, low=-1.0, high=1.0).log_prob(next_action)
        q_both = twin(torch.cat([obs, nxt]), torch.cat([data["action"].unsqueeze(1).expand(-1, K, -1), next_action]),
                      batch_stats=True)
        target = data["next", "reward"] + GAMMA * (q_both[:, B:].min(0).values - 0.2 * next_log_prob)
        expected = (q_both[:, :B] - target).pow(2).sum(0).mean(0).sum()
    assert torch.allclose(out["loss_qvalue"], expected, rtol=1e-4)
    assert torch.allclose(critic.norms[0].running_mean, twin.norms[0].running_mean)    # the update moved them once
    out["loss_actor"].backward()
    assert all(p.grad is None for p in critic.parameters())        # the actor's term moves the actor only
