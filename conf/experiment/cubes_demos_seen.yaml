# @package _global_
# experiment=cubes_demos with TOWER3 and INSERT2 in its task mix: issue 22's labelled fallback, which says
# how far zero-shot stands from training on those goals. Its TOWER3 / INSERT2 numbers are trained, not zero-shot
# (evaluate_tasks marks them "trained"); its policy is bench/policies/cubes_seen.pt, never cubes.pt.
#   python -m trainers.train experiment=cubes_demos_seen seed=0 env.rewards=rlops_withdraw_centre
defaults:
  - cubes_demos
  - _self_
run_name: cubes_demos_seen-${scheduler.name}-${algo}-s${seed}
task_mix: {tower3: 1, insert2: 1}    # added to cubes_demos's mix
