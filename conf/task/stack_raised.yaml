# STACK_RAISED: ManiSkill task TrayStackRaised-v1, PDDL problem conf/pddl/stack_raised.pddl: cube0 onto
# cube1, which the reset builds on cube2. A training task of the task mix (experiment=cubes_rl).
name: stack_raised
num_cubes: 3
episode_steps: 360        # one placement, as STACK
domain: pddl/cubes_domain.pddl
problem: pddl/stack_raised.pddl
