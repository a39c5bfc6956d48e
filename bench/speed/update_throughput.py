"""Learner update cost: the K-operator SAC-X loss against the naive design, in one run.

    python bench/speed/update_throughput.py [batch=256] [hidden=256] [operators=7] [threads=2]
    git worktree add /tmp/before <rev> && python bench/speed/update_throughput.py against=/tmp/before

(a) one update (forward, backward, Adam step, soft target update) of MultiOperatorSACLoss with K
heads, with torch's default Adam, with the learner's fused one, with the fused one and
LayerNorm critics (``learner.critic_layer_norm``), CrossQ's (``learner.crossq``: batch-renormalised
critics scoring s and s' in one pass, no target), and CrossQ's with the actor stepping on every third
update (``learner.policy_delay=3``, per update), and that with K - 1 heads trained (the six timed in turn); (b) K TorchRL
SACLoss updates, one per operator (the naive design, same widths); (c) one TorchRL SACLoss update;
and this machine's float32 matmul rate. Prints the table, the achieved GFLOP/s of (a) as a share
of the matmul rate, and last: ratio_vs_naive=<(a)/(b)> (target <= 0.5)
fused_adam_ratio=<fused (a) / (a)> layer_norm_ratio=<with LayerNorm / fused (a)>
crossq_ratio=<CrossQ / fused (a)> policy_delay_ratio=<CrossQ, delay 3 / CrossQ>
heads_ratio=<the same with one head of K idle (``learner.heads``, STACK's insert) / with all K trained>.
``against=<checkout>`` also times that revision's fused (a) in a process of its own, in turn with
this one's over three rounds (a noisy machine's runs of the script disagree by more than a change
may gain), and prints ratio_vs_against=<this fused (a) / theirs>.
"""
from __future__ import annotations

import statistics
import subprocess
import sys

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, NormalParamExtractor, ProbabilisticActor, TanhNormal
from torchrl.objectives import SACLoss, SoftUpdate

from bench.common import median_seconds_in_turn, options
from rlops.crossq import MultiOperatorCrossQLoss
from rlops.objectives import MultiOperatorSACLoss
from rlops.modules import MultiHeadActor, MultiHeadCritic
from trainers.learner import adam

OBS, ACT = 48, 4
DELAY = 3                   # the policy delay timed (CrossQ's)


def data(B: int, K: int, reward_dims: int) -> TensorDict:
    return TensorDict({
        "operator_obs": torch.randn(B, OBS), "action": torch.rand(B, ACT) * 2 - 1,
        ("next", "operator_obs"): torch.randn(B, OBS), ("next", "reward"): torch.randn(B, reward_dims),
        ("next", "terminated"): torch.zeros(B, 1, dtype=torch.bool),
        ("next", "done"): torch.zeros(B, 1, dtype=torch.bool)}, [B])


def multi_operator_update(B, K, h, fused: bool = False, layer_norm: bool = False, crossq: bool = False,
                          policy_delay: int = 1, trained: int | None = None):
    """One update's step; with ``policy_delay`` d, d updates of which the first alone has the actor's terms;
    ``trained``: the first that many of the K heads trained (``learner.heads``), the others idle."""
    heads = None if trained is None else list(range(trained))
    critic = MultiHeadCritic(OBS, ACT, K if trained is None else trained, h, layer_norm=layer_norm, batch_renorm=crossq)
    loss = (MultiOperatorCrossQLoss if crossq else MultiOperatorSACLoss)(MultiHeadActor(OBS, ACT, K, h), critic,
                                                                          gamma=0.89, heads=heads)
    params = [p for p in loss.parameters() if p.requires_grad]
    opt = adam(params, 3e-4, loss.adam_betas) if fused else torch.optim.Adam(params, lr=3e-4)
    td = data(B, K, K)

    def step():
        for i in range(policy_delay):
            out = loss(td, actor=i == 0)
            opt.zero_grad()
            sum(v for k, v in out.items() if k.startswith("loss_")).backward()
            opt.step()
            loss.update_target(0.005)
    return step


def sac_update(B, h):
    actor_net = nn.Sequential(MLP(OBS, 2 * ACT, num_cells=[h, h, h]), NormalParamExtractor())
    actor = ProbabilisticActor(TensorDictModule(actor_net, ["operator_obs"], ["loc", "scale"]),
                               in_keys=["loc", "scale"], distribution_class=TanhNormal,
                               distribution_kwargs={"low": -1.0, "high": 1.0}, spec=Bounded(-1.0, 1.0, (ACT,)))

    class Q(nn.Module):
        def __init__(self):
            super().__init__()
            self.net = MLP(OBS + ACT, 1, num_cells=[h, h, h])

        def forward(self, obs, act):
            return self.net(torch.cat([obs, act], -1))
    loss = SACLoss(actor, TensorDictModule(Q(), ["operator_obs", "action"], ["state_action_value"]),
                   loss_function="l2", alpha_init=0.2)
    loss.make_value_estimator(gamma=0.89)
    updater = SoftUpdate(loss, eps=0.995)
    opt = torch.optim.Adam(loss.parameters(), lr=3e-4)
    td = data(B, 1, 1)

    def step():
        out = loss(td.clone(False))
        opt.zero_grad()
        (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
        opt.step()
        updater.step()
    return step


def multi_operator_flops(B, K, h) -> float:
    """Matmul FLOPs of one (a) update: forward passes count 1x, passes with weight and input
    gradients 3x; the actor term's Q reuses the observation's embedding (``MultiHeadCritic.embed``)
    and needs input gradients only (2x)."""
    actor = OBS * h + h * h + K * (h * h + h * 2 * ACT)
    critic = 2 * (OBS * h + h * h + K * ((h + ACT) * h + h))
    critic_pi = 2 * K * (ACT * h + h)                  # the action's share of the heads
    macs = actor * (1 + 3) + critic * (1 + 3) + critic_pi * 2   # next + current; target + q; q(pi)
    return 2 * B * macs


def matmul_rate(n=2048) -> float:
    a, b = torch.randn(n, n), torch.randn(n, n)
    t = median_seconds_in_turn([lambda: a @ b], 10)[0]
    return 2 * n ** 3 / t


THEIRS = """
import importlib, statistics, time, torch
torch.set_num_threads({threads}); torch.manual_seed(0)
for name in ("bench.speed.update_throughput", "bench.update_throughput"):   # the script's place then and now
    try:
        step = importlib.import_module(name).multi_operator_update({B}, {K}, {h}, fused=True)
        break
    except ModuleNotFoundError:
        pass
for _ in range(3):
    step()
times = []
for _ in range({repeats}):
    t0 = time.perf_counter(); step(); times.append(time.perf_counter() - t0)
print(statistics.median(times))
"""


def other_revision_seconds(root: str, threads: int, B, K, h, repeats: int) -> float:
    """The fused (a) step's median seconds as the checkout at ``root`` builds it, in a Python
    started in that checkout (its own modules first on the path)."""
    code = THEIRS.format(threads=threads, B=B, K=K, h=h, repeats=repeats)
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main():
    args = options(__doc__, {"batch": 256, "hidden": 256, "operators": 7, "threads": 2, "repeats": 20,
                             "against": None})      # against: a checkout of another revision
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    B, K, h = args.batch, args.operators, args.hidden
    a, a_fused, a_norm, a_crossq, a_delayed, a_planned = median_seconds_in_turn(
        [multi_operator_update(B, K, h), multi_operator_update(B, K, h, fused=True),
         multi_operator_update(B, K, h, fused=True, layer_norm=True), multi_operator_update(B, K, h, fused=True, crossq=True),
         multi_operator_update(B, K, h, fused=True, crossq=True, policy_delay=DELAY),
         multi_operator_update(B, K, h, fused=True, crossq=True, policy_delay=DELAY, trained=K - 1)],
        args.repeats)
    a_delayed, a_planned = a_delayed / DELAY, a_planned / DELAY        # per update
    if args.against:
        step, rounds = multi_operator_update(B, K, h, fused=True), ([], [])
        for _ in range(3):
            rounds[0].append(median_seconds_in_turn([step], args.repeats)[0])
            rounds[1].append(other_revision_seconds(args.against, args.threads, B, K, h, args.repeats))
        ours, theirs = statistics.median(rounds[0]), statistics.median(rounds[1])
        print(f"fused (a): this revision {ours * 1e3:.1f} ms, {args.against} {theirs * 1e3:.1f} ms")
    naive = [sac_update(B, h) for _ in range(K)]
    b, = median_seconds_in_turn([lambda: [s() for s in naive]], max(3, args.repeats // K))
    c, = median_seconds_in_turn([sac_update(B, h)], args.repeats)
    rate = matmul_rate()
    achieved = multi_operator_flops(B, K, h) / a
    print(f"batch={B} hidden={h} operators={K} threads={args.threads}")
    print(f"{'update':<48} {'ms':>8}")
    print(f"{'(a) MultiOperatorSACLoss, K heads in one pass':<48} {a * 1e3:>8.1f}")
    print(f"{'(a) with fused Adam (trainers.learner.adam)':<48} {a_fused * 1e3:>8.1f}")
    print(f"{'(a) fused Adam, LayerNorm critics':<48} {a_norm * 1e3:>8.1f}")
    print(f"{'(a) fused Adam, CrossQ (learner.crossq)':<48} {a_crossq * 1e3:>8.1f}")
    print(f"{f'(a) CrossQ, policy delay {DELAY} (learner.policy_delay)':<48} {a_delayed * 1e3:>8.1f}")
    print(f"{'(a) CrossQ, delay 3, K - 1 heads trained':<48} {a_planned * 1e3:>8.1f}")
    print(f"{'(b) K TorchRL SACLoss updates (naive)':<48} {b * 1e3:>8.1f}")
    print(f"{'(c) one TorchRL SACLoss update':<48} {c * 1e3:>8.1f}")
    print(f"matmul_gflops={rate / 1e9:.0f} achieved_gflops_a={achieved / 1e9:.0f} share={achieved / rate:.2f}")
    print(f"ratio_vs_naive={a / b:.2f} fused_adam_ratio={a_fused / a:.2f} layer_norm_ratio={a_norm / a_fused:.2f}"
          f" crossq_ratio={a_crossq / a_fused:.2f} policy_delay_ratio={a_delayed / a_crossq:.2f}"
          f" heads_ratio={a_planned / a_delayed:.2f}"
          + (f" ratio_vs_against={ours / theirs:.2f}" if args.against else ""))


if __name__ == "__main__":
    main()
