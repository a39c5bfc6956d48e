# @package _global_
# STACK from operator rewards alone, the second recipe (issue 37; experiment=stack_rl until 2026-12-20 07:00):
# the first recipe (stack_rl_v1) with the stack head exploring at its own target entropy -1, at 80 k frames.
# It trained bench/runs/stack_rl_v2-* and bench/policies/stack_rl_v2.pt; seeds 2 and 3 chain 1.00 and 0.30.
# No scripted operator, no demonstration, no state from a solved episode (demos: none, algo: sacx, from
# stack_rl_v1); sized for a 2-core CPU. experiment=stack_rl is its successor.
# Why the entropy: with SAC's -|A| = -4 the stack head held its gripper saturated closed (-0.97, which
# alone takes -3.8 nats), explored it by +-0.005 and never let go over the base on one seed of three
# until 180 k frames (bench/RESULTS.md, "STACK from rewards alone on every seed").
#   python -m trainers.train experiment=stack_rl_v2 seed=0
defaults:
  - stack_rl_v1
  - _self_
run_name: stack_rl_v2-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
learner:
  target_entropy: {stack: -1.0}   # the other heads keep SAC's -|A|
collector: {frames: 80000}
eval: {every_frames: 10000}        # the first chained >= 0.9 to 10 k frames
