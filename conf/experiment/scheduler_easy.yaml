# @package _global_
# The paper's easy figure (issue 21): the stack_rl_v1 recipe's reach, lift and move against frames, for each
# scheduler, at a short budget; evaluated often, 20 Algorithm 2 trials per operator (the chained episodes,
# always with the planner, only show whether the task ever comes within reach).
#   python -m trainers.train -m experiment=scheduler_easy scheduler=planner,weighted,uniform,learned seed=0,1,2 resume=auto
#   python -m trainers.train -m experiment=scheduler_easy algo=sac seed=0,1,2 resume=auto        # flat SAC
defaults:
  - stack_rl_v1
  - _self_
run_name: scheduler_easy-${scheduler.name}-${algo}-s${seed}
collector: {frames: 50000}
eval: {every_frames: 5000, episodes: 5, operator_trials: 20}
