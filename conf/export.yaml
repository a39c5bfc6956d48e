# python -m trainers.export checkpoint=<run_dir> out=bench/policies/<task>.pt
checkpoint: null
out: null

hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
