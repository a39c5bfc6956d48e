# SAC-U: every operator equally likely.
name: uniform
period: null
