# @package _global_
# Demonstration-guided SAC-X on STACK (bench/RESULTS.md, "Learned operators chained"): 20 k scripted
# frames (counted in the 150 k) make half of every batch; planner scheduler; sized for a 2-core CPU.
#   python -m trainers.train experiment=stack_demos seed=0
defaults:
  - override /task: stack
  - override /scheduler: planner
  - override /demos: scripted
algo: sacx
run_name: stack_demos-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
task:
  episode_steps: 180      # training episodes; evaluation runs the task's own 360
learner: {hidden: 128, batch_size: 256, lr: 1.0e-3, utd: 1.0}
collector: {frames: 150000, warmup_frames: 5000, frames_per_batch: 500}
eval: {every_frames: 25000, episodes: 10, operator_trials: 5}
checkpoint: {every_frames: 10000}
