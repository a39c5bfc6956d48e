# @package _global_
# STACK from operator rewards alone, the fourth recipe (issue 37; experiment=stack_rl until 2026-12-23): the third
# (stack_rl_v3: the stack head at its own target entropy 0, 80 k frames) learned by CrossQ (learner.crossq:
# batch-renormalised critics, no target critic, rlops/crossq.py), in 60 k frames. It trained bench/runs/stack_rl_v4-*
# and bench/policies/stack_rl_v4.pt; seeds 0, 1, 2, 3 chain 0.90, 1.00, 0.94, 0.84 (seed 3's stack head lets go
# 13 mm off centre, past on_top's 20 mm on 2 of 19). cubes_rl composes it. No scripted operator, no demonstration,
# no state from a solved episode (demos: none, algo: sacx, from stack_rl_v1); sized for a 2-core CPU.
# experiment=stack_rl is its successor (bench/RESULTS.md, "CrossQ on the two slowest seeds", "Seed 3 of the CrossQ
# recipe").
#   python -m trainers.train experiment=stack_rl_v4 seed=0
defaults:
  - stack_rl_v3
  - _self_
run_name: stack_rl_v4-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
learner: {crossq: true}
collector: {frames: 60000}
