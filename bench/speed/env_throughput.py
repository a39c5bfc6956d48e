"""Env steps per second, single process, random actions, on this machine.

    python bench/speed/env_throughput.py [steps=600] [rounds=3] [batch=8]

(a) ManiSkill's stock StackCube-v1 with pd_ee_delta_pos through plain gymnasium (the baseline);
(b) the rlops tray task (TrayStack-v1) through plain gymnasium;
(c) ManiSkillEnv through TorchRL, plain, and with the operator transforms (predicates, 7 operator
rewards, planner scheduler), with one env and with ``batch`` envs stepped in one ManiSkillEnv
(the transforms' cost is per batch, not per env). Steps are env steps (frames). Configurations
alternate over rounds and each reports its median, so machine noise hits all alike.
Last line: ratio_vs_stock=<(c with transforms, batched) / (a)>.
"""
from __future__ import annotations

import statistics

import gymnasium as gym
import mani_skill.envs  # noqa: F401
import torch
from omegaconf import OmegaConf

import envs  # noqa: F401
from bench.common import Stopwatch, options
from envs.factory import CONF_DIR, make_env
from envs.maniskill_env import ManiSkillEnv


def gym_rate(env_id: str, steps: int, **kw) -> float:
    env = gym.make(env_id, obs_mode="state", sim_backend="cpu", **kw)
    env.reset(seed=0)
    env.action_space.seed(0)
    with Stopwatch() as t:
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            if bool(term.any() or trunc.any()):
                env.reset()
    env.close()
    return steps / t.s


@torch.inference_mode()  # as TorchRL collectors run their envs
def torchrl_rate(env, steps: int) -> float:
    td = env.reset()
    gen = torch.Generator().manual_seed(0)
    with Stopwatch() as t:
        for _ in range(steps):
            td["action"] = torch.rand(*env.batch_size, 4, generator=gen) * 2 - 1
            td = env.step_mdp(env.step(td))
            if td["done"].any():
                td = env.reset()
    return steps * env.batch_size.numel() / t.s


def main():
    args = options(__doc__, {"steps": 600, "rounds": 3, "batch": 8})      # batch: envs in one ManiSkillEnv
    torch.set_num_threads(1)
    cfg = lambda p: OmegaConf.load(CONF_DIR / p)
    plain = ManiSkillEnv("stack", num_envs=1, seed=0)
    operator_env = lambda n: make_env(cfg("task/stack.yaml"), OmegaConf.merge(cfg("env/tray.yaml"), {"num_envs": n}),
                                      cfg("scheduler/planner.yaml"), cfg("operators/paper.yaml"), seed=0)[0]
    operator, batched = operator_env(1), operator_env(args.batch)
    configs = {
        "(a) StackCube-v1 pd_ee_delta_pos, gymnasium": lambda: gym_rate(
            "StackCube-v1", args.steps, control_mode="pd_ee_delta_pos", robot_uids="panda"),
        "(b) TrayStack-v1 (rlops), gymnasium": lambda: gym_rate("TrayStack-v1", args.steps),
        "(c) ManiSkillEnv, TorchRL": lambda: torchrl_rate(plain, args.steps),
        "(c) ManiSkillEnv + operator transforms, TorchRL": lambda: torchrl_rate(operator, args.steps),
        f"(c) same, {args.batch} envs in one ManiSkillEnv": lambda: torchrl_rate(batched, args.steps // args.batch),
    }
    rates = {name: [] for name in configs}
    for _ in range(args.rounds):
        for name, run in configs.items():
            rates[name].append(run())
    med = {name: statistics.median(r) for name, r in rates.items()}
    base = med["(a) StackCube-v1 pd_ee_delta_pos, gymnasium"]
    print(f"{'configuration':<50} {'steps/s':>9} {'vs (a)':>7}")
    for name, rate in med.items():
        print(f"{name:<50} {rate:>9.0f} {rate / base:>7.2f}")
    print(f"ratio_vs_stock={med[f'(c) same, {args.batch} envs in one ManiSkillEnv'] / base:.2f}")


if __name__ == "__main__":
    main()
