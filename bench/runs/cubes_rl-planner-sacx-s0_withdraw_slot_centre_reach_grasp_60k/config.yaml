task:
  name: stack
  num_cubes: 2
  episode_steps: 180
  domain: pddl/cubes_domain.pddl
  problem: pddl/stack.pddl
env:
  backend: cpu
  num_envs: 1
  yaw_range_deg: 15.0
  render: false
  rewards: rlops_graded_let_go_toward_centre_withdraw_slot_centre_reach_grasp
  undo_penalty: 5.0
  scene_objects: 0
scheduler:
  name: planner
  fallback: open
  disturbance_steps: 2
  disturbance_hold: 20
  dead_end_steps: 20
  period: null
operators:
  hold_steps:
    open: 4
    close: 4
    reach: 2
    lift: 6
    move: 4
    stack: 10
    insert: 10
  timeout:
    default: 45
    stack: 60
    insert: 90
demos:
  frames: 0
  ratio: 0.0
  path: null
  count_in_budget: true
algo: sacx
task_mix:
  stack: 2
  insert: 1
  stack_raised: 1
  stack_insert: 1
seed: 0
run_name: cubes_rl-planner-sacx-s0
resume: auto
learner:
  hidden: 128
  activation: relu
  critic_layer_norm: false
  crossq: true
  lr: 0.001
  batch_size: 256
  gamma: 0.89
  tau: 0.005
  alpha_init: 0.2
  target_entropy:
    stack: 0.0
    insert: 0.0
  grad_clip: 10.0
  utd: 1.0
  policy_delay: 3
  n_step: 1
  heads: null
  motion_inputs: null
  scene_inputs: null
  device: auto
  threads: null
  max_nonfinite: 100
collector:
  kind: single
  workers: 2
  envs: 1
  ray_init:
    address: null
    num_cpus: null
    include_dashboard: false
  frames: 60000
  frames_per_batch: 500
  warmup_frames: 5000
exploration:
  hold:
    operators: []
    dims:
    - 3
    prob: 0.05
    steps: 5
buffer:
  size: 1000000
  storage: memmap
eval:
  every_frames: 30000
  episodes: 10
  operator_trials: 5
  seed: 1000
checkpoint:
  every_frames: 10000
logging:
  wandb_mode: offline
  project: rlops
