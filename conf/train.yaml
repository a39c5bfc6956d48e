# SAC-X over planning operators: python -m trainers.train task=stack scheduler=planner seed=0
defaults:
  - task: stack
  - env: tray
  - scheduler: planner
  - operators: paper
  - demos: none          # demos=scripted: demonstration-guided SAC-X (trainers/demos.py)
  - _self_

algo: sacx              # sacx: one head per operator, each on its own reward; sac: flat SAC on the task
                        # reward; bc: behaviour cloning of the scripted operators (frames = demonstrations);
                        # dagger: the heads act, the scripted operators label what they visit
seed: 0
resume: null            # a run directory: continue it from its last checkpoint, same config

learner:
  hidden: 256
  activation: relu
  lr: 3.0e-4
  batch_size: 256
  gamma: 0.89           # the authors' code (LfGP: 0.99)
  tau: 0.005
  alpha_init: 0.2
  grad_clip: 10.0
  utd: 1.0              # gradient updates per env frame
  n_step: 1             # n-step returns (1: the authors' one-step targets)

collector:
  kind: single          # single | multisync (env processes) | ray (Ray actors, one machine or a cluster)
  workers: 2            # multisync and ray
  ray_init:             # ray only: arguments of ray.init (null: Ray's default)
    address: null       # auto: join a running cluster; null: start one on this machine
    num_cpus: null
    include_dashboard: false
  frames: 200000
  frames_per_batch: 200
  warmup_frames: 10000  # random actions first

buffer:
  size: 1000000
  storage: memory       # memory | memmap (under the run directory)

eval:
  every_frames: 20000
  episodes: 10          # chained task episodes (planner, deterministic actions)
  operator_trials: 5    # per operator (Algorithm 2)
  seed: 1000

checkpoint:
  every_frames: 20000
  replay_buffer: false  # also save the replay buffer

logging:
  wandb_mode: offline   # offline | online | disabled
  project: rlops

hydra:
  run:
    dir: runs/${task.name}/${scheduler.name}/seed${seed}_${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
