# No demonstrations: the paper's SAC-X learns from its own data only.
frames: 0
ratio: 0.0
path: null
count_in_budget: true
