# Sweep jobs side by side on this machine (Hydra's joblib launcher), one process per job:
#   python -m trainers.train -m seed=0,1 resume=auto hydra/launcher=local_parallel learner.threads=1
# learner.threads=1 keeps n_jobs jobs on n_jobs cores from fighting over them.
defaults:
  - joblib

n_jobs: 2
