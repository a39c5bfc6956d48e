# @package _global_
# One set of operator heads for every goal of the cube world (issue 22), from operator rewards alone (the
# stack_rl recipe): STACK and INSERT, and two training tasks that put a tower beside the arm, STACK_RAISED
# (stack onto a base one cube up) and STACK_INSERT (a placement after a stack). TOWER3 and INSERT2 are never in
# the mix; they are evaluated zero-shot: python -m trainers.evaluate_tasks checkpoint=runs/<run> episodes=20
# Every operator pays env.undo_penalty for a placement it undoes (envs/rewards.py), which no STACK or INSERT
# episode teaches (their episodes end at the first placement).
#   python -m trainers.train experiment=cubes seed=0
defaults:
  - stack_rl
  - _self_
run_name: cubes-${scheduler.name}-${algo}-s${seed}
task_mix: {stack: 2, insert: 1, stack_raised: 1, stack_insert: 1}
env: {undo_penalty: 5.0}
collector: {frames: 300000}
