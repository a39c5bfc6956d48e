# @package _global_
# STACK from operator rewards alone, the third recipe (issue 37; experiment=stack_rl until 2026-12-22): the second
# (stack_rl_v2: stack_rl_v1 with the stack head at its own target entropy, 80 k frames) with that target at 0
# instead of -1. It trained bench/runs/stack_rl_v3-* and bench/policies/stack_rl_v3.pt; seeds 0, 1, 2, 3 chain
# 1.00, 0.62, 0.94, 0.94 at 80 k. insert_rl composes it. No scripted operator, no demonstration, no state from
# a solved episode (demos: none, algo: sacx, from stack_rl_v1); sized for a 2-core CPU. experiment=stack_rl is
# its successor. Why 0: at -1 seed 3's stack head placed its cube and held it, gripper -0.49 +- 0.23, never
# past the +0.2 where the fingers let go, and chained 0.30 at 80 k; at 0 the same seed chains 0.94
# (bench/RESULTS.md, "STACK from operator rewards alone on every seed").
#   python -m trainers.train experiment=stack_rl_v3 seed=0
defaults:
  - stack_rl_v2
  - _self_
run_name: stack_rl_v3-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
learner:
  target_entropy: {stack: 0.0}   # the other heads keep SAC's -|A|
