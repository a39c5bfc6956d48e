# @package _global_
# STACK from operator rewards alone, the fifth recipe (issue 37; experiment=stack_rl on 2026-12-23 from 13:30 to 15:30):
# the fourth (stack_rl_v4: stack_rl_v3 learned by CrossQ in 60 k frames) with stack also paid for centring its cube
# over its base (e14, env.rewards rlops_graded_let_go_toward_centre, envs/rewards.py). It trained
# bench/runs/stack_rl_v5-* and bench/policies/stack_rl_v5.pt: seeds 0-3 chain 0.96, 1.00, 0.94, 0.98 (v4: 0.90, 1.00,
# 0.94, 0.84), stack alone 1.00 on each, and read 0.9 in training at 40, 50, 40, 40 k (v4: never, 40, 50, 30 k)
# (bench/RESULTS.md, "The centring term on every seed"). No scripted operator, no demonstration, no state from a
# solved episode (demos: none, algo: sacx, from stack_rl_v1); sized for a 2-core CPU. experiment=stack_rl is its
# successor.
#   python -m trainers.train experiment=stack_rl_v5 seed=0
defaults:
  - stack_rl_v4
  - _self_
run_name: stack_rl_v5-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
env:
  rewards: rlops_graded_let_go_toward_centre   # stack_rl_v4's table plus e14, centring on the base
