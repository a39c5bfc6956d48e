# Hold times (paper, "holding time" table; steps at 20 Hz) and the scheduler's time-out.
hold_steps: {open: 4, close: 4, reach: 2, lift: 6, move: 4, stack: 10, insert: 10}
timeout: 45
