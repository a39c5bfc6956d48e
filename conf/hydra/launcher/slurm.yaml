# Sweep jobs on a SLURM cluster (Hydra's submitit launcher; pip install -e '.[slurm]'):
#   python -m trainers.train -m seed=0,1,2 resume=auto hydra/launcher=slurm hydra.launcher.partition=<name>
# A preempted or crashed job continues from its checkpoint when the same command runs again (resume=auto).
defaults:
  - submitit_slurm

timeout_min: 720
nodes: 1
tasks_per_node: 1
cpus_per_task: 2
gpus_per_node: 0          # the learner uses a GPU where there is one (learner.device=auto): set 1 to ask for it
mem_gb: 16
partition: null
