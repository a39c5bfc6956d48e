# @package _global_
# STACK from operator rewards alone, the sixth recipe (issue 37; experiment=stack_rl from 2026-12-23 17:00 to
# 2026-12-25): the fifth (stack_rl_v5: CrossQ, 60 k frames, stack paid for centring its cube on its base) with the
# actor and temperatures stepping on every third update (CrossQ's policy delay) and only the heads of the operators
# STACK's plans schedule trained (insert never runs in STACK; its head stays at its initial weights and is not tried in
# evaluation): the update 0.63x, the loop 1.12-1.22x. It trained bench/runs/stack_rl_v6-* and
# bench/policies/stack_rl_v6.pt; seeds 0-3 chain 0.98, 1.00, 1.00, 0.96 (stack alone 1.00 on each) and read 0.9 in
# training at 40-60 k, one run of eight not within 60 k (bench/RESULTS.md, "The new stack_rl on every seed",
# "stack_rl retimed"). No scripted operator, no demonstration, no state from a solved episode (demos: none, algo: sacx,
# from stack_rl_v1); sized for a 2-core CPU. experiment=stack_rl is its successor.
#   python -m trainers.train experiment=stack_rl_v6 seed=0
defaults:
  - stack_rl_v5
  - _self_
run_name: stack_rl_v6-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
learner:
  policy_delay: 3                                  # CrossQ's: the critic steps on every update, the actor on every third
  heads: [open, close, reach, lift, move, stack]   # what STACK's plans schedule (checked against the planner)
