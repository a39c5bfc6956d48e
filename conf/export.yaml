# python -m trainers.export checkpoint=<run_dir> out=bench/policies/<task>.pt
defaults:
  - override hydra/job_logging: none   # no export.log beside the policy
  - _self_

checkpoint: null
out: null

hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
