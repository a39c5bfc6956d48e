# @package _global_
# STACK from operator rewards alone, the first recipe (issue 20; experiment=stack_rl until 2026-12-20): SAC-X
# over planning operators, the planner scheduling, no scripted operator, no demonstration, no state from a
# solved episode (demos: none, algo: sacx); sized for a 2-core CPU. It trained bench/runs/stack_rl_v1-*,
# bench/policies/stack_rl_v1.pt and the scheduler figures; seeds 0, 1, 2 chain 1.00, 0.96, 0.40 at 200 k
# (bench/RESULTS.md, "STACK from rewards alone"). experiment=stack_rl is its successor.
#   python -m trainers.train experiment=stack_rl_v1 seed=0
defaults:
  - override /task: stack
  - override /scheduler: planner
  - override /demos: none
algo: sacx
run_name: stack_rl_v1-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
env:
  rewards: rlops_graded_let_go_toward   # stack scores its cube's speed toward the goal and letting go where it stacks (envs/rewards.py)
task:
  episode_steps: 180      # training episodes; evaluation runs the task's own 360
learner: {hidden: 128, batch_size: 256, lr: 1.0e-3, utd: 1.0}
collector: {frames: 200000, warmup_frames: 5000, frames_per_batch: 500}
eval: {every_frames: 25000, episodes: 10, operator_trials: 5}
checkpoint: {every_frames: 10000}
