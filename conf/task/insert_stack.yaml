# INSERT_STACK: ManiSkill task TrayInsertStack-v1, PDDL problem conf/pddl/insert_stack.pddl: cube0 into slot0,
# cube1 on cube2. A goal no training task contains (issue 41), for zero-shot composition.
name: insert_stack
num_cubes: 3
episode_steps: 630        # two placements, as TOWER3 and INSERT2
domain: pddl/cubes_domain.pddl
problem: pddl/insert_stack.pddl
