# @package _global_
# STACK from operator rewards alone (issue 37): the fifth recipe (stack_rl_v5: CrossQ, 60 k frames, stack paid for
# centring its cube on its base) with the actor and temperatures stepping on every third update (CrossQ's policy
# delay) and only the heads of the operators STACK's plans schedule trained (insert never runs in STACK; its head
# stays at its initial weights and is not tried in evaluation): the update 0.63x, the loop 1.12-1.22x. Seeds 0-3
# chain 0.98, 1.00, 1.00, 0.96 (stack alone 1.00 on each) and read 0.9 in training at 50 / 50 / 40 / 50 k, 27-31
# minutes alone (bench/RESULTS.md, "The new stack_rl on every seed"). No scripted operator, no demonstration, no
# state from a solved episode (demos: none, algo: sacx, from stack_rl_v1); sized for a 2-core CPU.
#   python -m trainers.train experiment=stack_rl seed=0
defaults:
  - stack_rl_v5
  - _self_
run_name: stack_rl-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
learner:
  policy_delay: 3                                  # CrossQ's: the critic steps on every update, the actor on every third
  heads: [open, close, reach, lift, move, stack]   # what STACK's plans schedule (checked against the planner)
