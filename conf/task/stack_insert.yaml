# STACK_INSERT: ManiSkill task TrayStackInsert-v1, PDDL problem conf/pddl/stack_insert.pddl: cube0 on cube1,
# cube2 into slot1 (the slot INSERT never fills). A training task of the task mix (experiment=cubes_rl).
name: stack_insert
num_cubes: 3
episode_steps: 630        # two placements, as TOWER3 and INSERT2
domain: pddl/cubes_domain.pddl
problem: pddl/stack_insert.pddl
