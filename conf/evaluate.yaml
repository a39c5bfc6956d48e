# python -m trainers.evaluate checkpoint=<run_dir> episodes=20
defaults:
  - task: null          # default: the task the checkpoint was trained on; task=insert reuses its operators there
  - _self_

checkpoint: null
episodes: 20
operator_trials: 10
seed: 5000              # the benchmarks' final evaluation (bench/RESULTS.md); never a training env's start or
                        # the in-training evaluation's (train.yaml: eval.seed=1000)
video: false
wandb_mode: offline

hydra:
  run:
    dir: outputs/evaluate/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
