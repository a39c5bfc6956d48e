# Demonstration-guided SAC-X (trainers/demos.py): scripted-operator episodes under the run's
# scheduler in a buffer of their own, sampled into every batch.
frames: 20000           # demonstration frames collected before training (or found in path)
ratio: 0.5              # share of each batch drawn from the demonstrations (RLPD: 0.5)
path: null              # a demos/ folder of an earlier run to reuse; null: collect into <run>/demos
count_in_budget: true   # the demonstration frames count in collector.frames (env frames spent)
