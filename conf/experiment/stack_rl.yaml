# @package _global_
# STACK from operator rewards alone (issue 37): the sixth recipe (stack_rl_v6: CrossQ at policy delay 3, the plan's six
# heads, stack paid for centring its cube, 60 k frames) with reach also paid while its cube is graspable (e16,
# env.rewards rlops_graded_let_go_toward_centre_reach_grasp, envs/rewards.py): the planner moves on to close only
# then, and under v6 the chain's failing episodes looped on reaches that ended within Table III's 2 cm but not
# graspable (bench/RESULTS.md, "The reach loop"). Seeds 0-3 chain 0.98, 1.00, 0.94, 0.96 (stack alone 1.00, 1.00,
# 1.00, 0.90) and read 0.9 in training at 40 / 30 / 40 / 40 k (v6: 40-60 k), 16.7 and 22.2 minutes alone for seeds 0
# and 2; bench/policies/stack_rl.pt is seed 0's. No scripted operator, no demonstration, no state from a solved
# episode (demos: none, algo: sacx, from stack_rl_v1); sized for a 2-core CPU.
#   python -m trainers.train experiment=stack_rl seed=0
defaults:
  - stack_rl_v6
  - _self_
run_name: stack_rl-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
env:
  rewards: rlops_graded_let_go_toward_centre_reach_grasp   # stack_rl_v6's table plus e16, reach paid where graspable
