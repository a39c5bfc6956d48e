# Hold times (paper, "holding time" table; steps at 20 Hz) and the scheduler's time-out per operator.
hold_steps: {open: 4, close: 4, reach: 2, lift: 6, move: 4, stack: 10, insert: 10}
timeout:
  default: 45           # the paper: an operator runs until its effect holds or for at most 45 steps
  stack: 60            # rlops: scripted stack phases take 39-45 steps, so 45 left no slack
  insert: 90            # rlops: sub-millimetre placement in a 4.1 cm throat takes longer (see docs)
