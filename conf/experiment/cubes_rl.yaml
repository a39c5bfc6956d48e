# @package _global_
# One set of operator heads for every goal of the cube world (issues 22, 40), from operator rewards alone: today's
# STACK learner (experiment=stack_rl: CrossQ, policy delay 3, stack paid for centring its cube) with insert's target
# entropy 0 as in experiment=insert_rl, over STACK and INSERT and two training tasks that put a tower beside the arm,
# STACK_RAISED (stack onto a base one cube up) and STACK_INSERT (a placement after a stack). Every head trains (the
# mix's plans schedule all seven). Its first version (cubes_rl_v1: stack_rl_v4's learner, no delay, no centring)
# chained INSERT 0.96 and STACK 0.86 at 120 k, still climbing; this one STACK 0.98 and INSERT 0.98, seed 0
# (bench/RESULTS.md). No scripted operator, no
# demonstration, no state from a solved episode (demos: none, algo: sacx, from stack_rl_v1). Each task's training
# episodes are stack_rl's half of its own length (trainers/collectors.py; INSERT 180 steps, as in cubes_demos).
# TOWER3 and INSERT2 are never in the mix; they are evaluated zero-shot:
#   python -m trainers.evaluate_tasks checkpoint=runs/<run> episodes=20
# Every operator pays env.undo_penalty for a placement it undoes (envs/rewards.py), which no STACK or INSERT
# episode teaches (their episodes end at the first placement).
#   python -m trainers.train experiment=cubes_rl seed=0
defaults:
  - stack_rl
  - _self_
run_name: cubes_rl-${scheduler.name}-${algo}-s${seed}
task_mix: {stack: 2, insert: 1, stack_raised: 1, stack_insert: 1}
env: {undo_penalty: 5.0}
learner:
  heads: null                     # all seven: stack_rl's six and insert
  target_entropy: {insert: 0.0}   # merged with stack_rl's {stack: 0.0}; the other heads keep SAC's -|A|
collector: {frames: 120000}       # cubes_rl_v1's budget, so the two compare at equal frames
eval: {every_frames: 30000}       # each point chains all four training tasks
