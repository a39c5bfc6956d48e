# @package _global_
# STACK from operator rewards alone (issue 37): the fifth recipe (stack_rl_v5: CrossQ, 60 k frames, stack paid for
# centring its cube on its base) at about 1.6x the update's speed for the same frames: the actor and temperatures
# step on every third update (CrossQ's policy delay), and only the heads of the operators STACK's plans schedule
# train (insert's never runs in STACK; its head stays at its initial weights). No scripted operator, no
# demonstration, no state from a solved episode (demos: none, algo: sacx, from stack_rl_v1); sized for a 2-core CPU
# (bench/RESULTS.md, "The plan's heads and the policy delay").
#   python -m trainers.train experiment=stack_rl seed=0
defaults:
  - stack_rl_v5
  - _self_
run_name: stack_rl-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
learner:
  policy_delay: 3                                  # CrossQ's: the critic steps on every update, the actor on every third
  heads: [open, close, reach, lift, move, stack]   # what STACK's plans schedule (checked against the planner)
