# @package _global_
# One set of operator heads for every goal of the cube world (issues 22, 40), from operator rewards alone, the first
# recipe (experiment=cubes_rl until 2026-12-23; bench/runs/cubes_rl_v1-*, bench/policies/cubes_rl_v1.pt): the
# fourth STACK recipe (experiment=stack_rl_v4, CrossQ, before the centring term) with insert's target entropy 0
# as in experiment=insert_rl, over STACK and INSERT and two training tasks that put a tower beside the arm,
# STACK_RAISED (stack onto a base one cube up) and STACK_INSERT (a placement after a stack). No scripted operator, no demonstration, no state from a solved
# episode (demos: none, algo: sacx, from stack_rl_v1). Each task's training episodes are stack_rl's half of its
# own length (trainers/collectors.py; INSERT 180 steps, as in cubes_demos, where insert_rl runs 270). TOWER3 and INSERT2 are never in the mix; they are evaluated
# zero-shot: python -m trainers.evaluate_tasks checkpoint=runs/<run> episodes=20
# Every operator pays env.undo_penalty for a placement it undoes (envs/rewards.py), which no STACK or INSERT
# episode teaches (their episodes end at the first placement).
#   python -m trainers.train experiment=cubes_rl_v1 seed=0
defaults:
  - stack_rl_v4
  - _self_
run_name: cubes_rl_v1-${scheduler.name}-${algo}-s${seed}
task_mix: {stack: 2, insert: 1, stack_raised: 1, stack_insert: 1}
env: {undo_penalty: 5.0}
learner:
  target_entropy: {insert: 0.0}   # merged with stack_rl_v4's {stack: 0.0}; the other heads keep SAC's -|A|
collector: {frames: 120000}       # STACK needed 60 k under CrossQ where v3 needed 80 k; seed 0: 7243 s paired, INSERT 0.96, STACK 0.86
eval: {every_frames: 30000}       # each point chains all four training tasks
