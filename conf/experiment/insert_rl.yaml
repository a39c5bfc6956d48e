# @package _global_
# INSERT from operator rewards alone (issue 40): today's STACK learner (experiment=stack_rl: CrossQ, policy delay 3,
# only the heads the task's plans schedule) on insert_rl_v1's task settings and rewards (stack_rl_v1's table, the
# insert head at its own target entropy 0, 270-step training episodes). insert_rl_v1 (SAC with a target critic,
# 80 k) chained 0.90 / 0.92 / 0.82 on seeds 0-2, seed 2 short on its reach; this recipe chains 0.98 / 0.90 / 1.00,
# insert alone 1.00 on each, 0.9 in training at 30 / 20 / 30 k (bench/RESULTS.md). INSERT's training
# ran open after failed grasps but never move or stack, so those two heads stay at their initial weights. No
# scripted operator, no demonstration, no state from a solved episode (demos: none, algo: sacx, from stack_rl_v1);
# sized for a 2-core CPU.
#   python -m trainers.train experiment=insert_rl seed=0
defaults:
  - stack_rl_v1
  - override /task: insert
  - _self_
run_name: insert_rl-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
task:
  episode_steps: 270
learner:
  crossq: true
  policy_delay: 3
  heads: [open, close, reach, lift, insert]   # what INSERT's training ran (checked against the planner)
  target_entropy: {insert: 0.0}               # the other heads keep SAC's -|A|
collector: {frames: 60000}
eval: {every_frames: 10000}
