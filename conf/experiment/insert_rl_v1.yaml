# @package _global_
# INSERT from operator rewards alone (issue 40), its first version (experiment=insert_rl until 2026-12-23; seeds
# 0 / 1 / 2 chained 0.90 / 0.92 / 0.82, bench/policies/insert_rl_v1.pt): the third STACK recipe
# (experiment=stack_rl_v3, before CrossQ) on INSERT, with the insert head at its own target entropy 0 as stack's
# is there. No scripted operator, no demonstration, no state from a solved episode (demos: none, algo: sacx, from
# stack_rl_v1); sized for a 2-core CPU. Training episodes of 270 steps, as experiment=insert_demos (insert's
# time-out is 90 steps to stack's 60).
#   python -m trainers.train experiment=insert_rl_v1 seed=0
defaults:
  - stack_rl_v3
  - override /task: insert
  - _self_
run_name: insert_rl_v1-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
task:
  episode_steps: 270
learner:
  target_entropy: {insert: 0.0}   # merged with stack_rl_v3's {stack: 0.0}; the other heads keep SAC's -|A|
