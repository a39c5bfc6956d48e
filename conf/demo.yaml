# Scripted operators chained by a scheduler: python -m envs.demo task=stack episodes=20 seed=0
defaults:
  - task: stack
  - env: tray
  - scheduler: planner
  - operators: paper
  - _self_

episodes: 20
seed: 0
video: false            # true: write an mp4 of the first episode into the run directory
video_fps: 20

hydra:
  run:
    dir: outputs/demo/${task.name}/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
