# STACK: ManiSkill task TrayStack-v1, PDDL problem conf/pddl/stack.pddl.
name: stack
num_cubes: 2
episode_steps: 360        # (operators x (cubes - 1) + 2) x 45 steps, as in the authors' code
domain: pddl/cubes_domain.pddl
problem: pddl/stack.pddl
