# SAC-Q (LfGP's learned scheduler): a Q-table over schedule prefixes, learned from the task's own reward.
name: learned
horizon: 8               # choices learned per episode (LfGP: 8 slots of 45 steps)
rate: 0.6                # Monte-Carlo update rate
temperature: 360.0       # Boltzmann temperature, decayed per episode ...
decay: 0.9995
min_temperature: 0.1     # ... down to this
period: null
