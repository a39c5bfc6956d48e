# The paper's scheduler: first step of a shortest plan to the goal; re-plan on a disturbance.
name: planner
fallback: open          # run where no plan exists (the authors' code does the same)
disturbance_steps: 2     # a disturbance: the plan grew by this many steps (a dropped cube) ...
disturbance_hold: 20     # ... for this many steps in a row
dead_end_steps: 20       # no plan for this many steps in a row: truncate the episode (null: never)
period: null
