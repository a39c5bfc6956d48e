# @package _global_
# One set of operator heads for every goal of the cube world (issues 22, 40), from operator rewards alone: its first
# version (cubes_rl_v1: the mix of STACK, INSERT, STACK_RAISED and STACK_INSERT on stack_rl_v4's learner) with the
# two changes stack_rl made since, stack paid for centring its cube (stack_rl_v5) and CrossQ's policy delay 3. Every
# head trains (the mix's plans schedule all seven), and the budget stays 120 k, so the two compare at equal frames.
# cubes_rl_v1 chained INSERT 0.96 and STACK 0.86, still climbing; this one STACK 0.98 and INSERT 0.98, seed 0
# (bench/RESULTS.md). No scripted operator, no demonstration, no state from a solved episode (demos: none, algo:
# sacx, from stack_rl_v1). TOWER3 and INSERT2 are never in the mix; they are evaluated zero-shot:
#   python -m trainers.evaluate_tasks checkpoint=runs/<run> episodes=20
#   python -m trainers.train experiment=cubes_rl seed=0
defaults:
  - cubes_rl_v1
  - _self_
run_name: cubes_rl-${scheduler.name}-${algo}-s${seed}
env: {rewards: rlops_graded_let_go_toward_centre}   # stack_rl_v5's: stack_rl_v4's table plus e14, centring on the base
learner: {policy_delay: 3}                           # stack_rl's: the actor and temperatures step on every third update
