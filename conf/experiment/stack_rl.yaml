# @package _global_
# STACK from operator rewards alone (issue 37): the third recipe (stack_rl_v3: the stack head at its own target
# entropy 0, 80 k frames) learned by CrossQ (learner.crossq: batch-renormalised critics, no target critic,
# rlops/crossq.py), in 60 k frames. No scripted operator, no demonstration, no state from a solved episode
# (demos: none, algo: sacx, from stack_rl_v1); sized for a 2-core CPU. Why CrossQ: on the slow seed 1 the
# stack head first succeeded at 24.5 k frames (v3: 53 k) and the chain passed 0.9 at 40 k (v3: 90 k); seeds 0-2
# meet the final bars at 60 k, seed 3 does not (0.84: its stack head lets go 13 mm off centre); the update
# costs 2x, the loop 0.70x v3's frames/s (bench/RESULTS.md, "CrossQ on the two slowest seeds").
#   python -m trainers.train experiment=stack_rl seed=0
defaults:
  - stack_rl_v3
  - _self_
run_name: stack_rl-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
learner: {crossq: true}
collector: {frames: 60000}
