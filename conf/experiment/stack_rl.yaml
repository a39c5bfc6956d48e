# @package _global_
# STACK from operator rewards alone (issue 37): the fifth recipe (stack_rl_v5: CrossQ, 60 k frames, stack paid for
# centring its cube on its base) with the actor and temperatures stepping on every third update (CrossQ's policy
# delay) and only the heads of the operators STACK's plans schedule trained (insert never runs in STACK; its head
# stays at its initial weights and is not tried in evaluation): the update 0.63x, the loop 1.12x. The delay alone
# brought v5's first in-training 0.9 from 40 / 50 k to 30 / 40 k on seeds 0 / 1; this recipe's seed 1, timed alone,
# chains 1.00 and read 0.9 at 50 k, 28 minutes (bench/RESULTS.md, "The policy delay on the centring recipe, and
# the plan's heads"). No scripted operator, no demonstration, no state from a solved episode (demos: none, algo:
# sacx, from stack_rl_v1); sized for a 2-core CPU.
#   python -m trainers.train experiment=stack_rl seed=0
defaults:
  - stack_rl_v5
  - _self_
run_name: stack_rl-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
learner:
  policy_delay: 3                                  # CrossQ's: the critic steps on every update, the actor on every third
  heads: [open, close, reach, lift, move, stack]   # what STACK's plans schedule (checked against the planner)
