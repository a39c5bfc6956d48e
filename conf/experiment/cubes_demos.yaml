# @package _global_
# The task mix of experiment=cubes_rl (STACK, INSERT, STACK_RAISED, STACK_INSERT; TOWER3 and INSERT2 kept out,
# evaluated zero-shot), demonstration-guided as stack_demos: each task's share of 40 k scripted frames
# (trainers/demos.py) makes half of every batch.
#   python -m trainers.train experiment=cubes_demos seed=0
defaults:
  - stack_demos
  - _self_
run_name: cubes_demos-${scheduler.name}-${algo}-s${seed}
task_mix: {stack: 2, insert: 1, stack_raised: 1, stack_insert: 1}
env: {undo_penalty: 5.0}
demos: {frames: 40000}
collector: {frames: 200000}     # 40 k scripted + 160 k own: about 95 min alone at 2 threads (seed 0: 140 k own in 4692 s)
eval: {every_frames: 50000}     # each point chains all four training tasks
