# The paper's scheduler: first step of a shortest plan to the goal; re-plan on a disturbance.
name: planner
fallback: open          # run where no plan exists (the authors' code does the same)
period: null
