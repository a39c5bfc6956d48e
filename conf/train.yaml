# SAC-X over planning operators: python -m trainers.train experiment=stack_rl seed=0 (a measured recipe; these
# defaults are a generic starting point no measured result uses)
defaults:
  - task: stack
  - env: tray
  - scheduler: planner
  - operators: paper
  - demos: none          # demos=scripted: demonstration-guided SAC-X (trainers/demos.py)
  - _self_
  - experiment: null   # a whole recipe, conf/experiment/<name>.yaml (README, "Options", lists them)

algo: sacx              # sacx: one head per operator, each on its own reward; sac: flat SAC on the task
                        # reward; bc: behaviour cloning of the scripted operators (frames = demonstrations);
                        # dagger: the heads act, the scripted operators label what they visit
task_mix: null          # {stack: 1, insert: 1}: train one set of heads on several tasks of the world, each
                        # task's share of the frames (the run's task among them; trainers/collectors.py)
seed: 0
run_name: ${task.name}-${scheduler.name}-${algo}-s${seed}   # runs/<run_name>[_<other overrides>]
resume: null            # null: a new run (refused where one is); auto: continue the run's checkpoint,
                        # skip it if finished, else start; <run dir>: continue that run (trainers/runs.py)

learner:
  hidden: 256
  activation: relu
  critic_layer_norm: false  # LayerNorm before each critic activation (RLPD's, ManiSkill's SAC); see bench/RESULTS.md
  crossq: false         # CrossQ (rlops/crossq.py): batch-renormalised critics, no target network, Adam betas (0.5, 0.999)
  lr: 3.0e-4
  batch_size: 256
  gamma: 0.89           # the authors' code (LfGP: 0.99)
  tau: 0.005
  alpha_init: 0.2
  target_entropy: null  # SAC's -|A| for every head; a number for all; {stack: -1.0}: a head's own (its exploration)
  grad_clip: 10.0
  utd: 1.0              # gradient updates per env frame
  policy_delay: 1       # the actor and temperatures step on every d-th update, the critic on each (CrossQ's: 3)
  n_step: 1             # n-step returns (1: the authors' one-step targets)
  heads: null           # null: every operator's head trains; [open, close, ...]: only these (SAC-X), the others
                        # kept at their initial weights, a list that must hold every operator the planner can
                        # schedule on the way to the goal (rlops.planner.Planner.scheduled_operators)
  motion_inputs: null   # operator heads read the TCP's and cube's velocities, the controller's lead and the
                        # last gripper command (true) or not (false); null: true for sacx, false for bc/dagger,
                        # which copy the previous action they reveal (envs/features.py). Flat SAC reads all
  scene_inputs: null    # with env.scene_objects: the heads that read the scene's columns ([reach]); null: every head
  device: auto          # auto | cpu | cuda[:i]: networks, loss, optimisers and batches (envs stay on CPU)
  threads: null         # torch CPU threads of this process (null: torch's default); 1 per job for parallel sweeps
  max_nonfinite: 100    # non-finite updates in a row that stop the run (each one is skipped and counted)

collector:
  kind: single          # single | multisync (env processes) | async (env processes stepping while the learner
                        # updates; 0.69x single on 2 cores, bench/RESULTS.md) | ray (Ray actors, one machine or a cluster)
  workers: 2            # multisync, async and ray
  envs: 1               # task instances in each worker's ManiSkillEnv, stepped in turn (the operator
                        # transforms run once per batch of them; bench/speed/env_throughput.py)
  ray_init:             # ray only: arguments of ray.init (null: Ray's default)
    address: null       # auto: join a running cluster; null: start one on this machine
    num_cpus: null
    include_dashboard: false
  frames: 200000
  frames_per_batch: 200
  warmup_frames: 10000  # random actions first

exploration:            # collection only: evaluation acts deterministically (rlops/exploration.py)
  hold:                 # sometimes hold action dims at one uniform draw for a few steps, while these operators run
    operators: []       # [stack]: its gripper let go only held open (bench/RESULTS.md); []: off
    dims: [3]           # the cube world's gripper command (x, y, z, gripper)
    prob: 0.05          # per step, of a hold beginning
    steps: 5

buffer:
  size: 1000000
  storage: memmap       # memmap: in <run>/buffer, restored on resume (trainers/replay.py); memory: in RAM, not kept

eval:
  every_frames: 20000
  episodes: 10          # chained task episodes (planner, deterministic actions)
  operator_trials: 5    # per operator (Algorithm 2)
  seed: 1000

checkpoint:
  every_frames: 20000

logging:
  wandb_mode: offline   # offline | online | disabled
  project: rlops

hydra:
  run:
    dir: runs/${run_name}${rlops.suffix:${hydra.job.override_dirname}}
  sweep:                # a sweep's jobs live where the same single runs would: re-running it resumes them
    dir: runs
    subdir: ${run_name}${rlops.suffix:${hydra.job.override_dirname}}
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [experiment, task, scheduler, algo, seed, resume, run_name, logging.wandb_mode, learner.threads,
                       learner.device]
