"""rlops: environment-agnostic core (PDDL model, planner, schedulers, operator transforms)."""
