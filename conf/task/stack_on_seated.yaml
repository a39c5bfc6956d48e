# STACK_ON_SEATED: ManiSkill task TrayStackOnSeated-v1, PDDL problem conf/pddl/stack_on_seated.pddl: cube1 into
# slot1, then cube0 on it. A goal no training task contains (issue 41), for zero-shot composition.
name: stack_on_seated
num_cubes: 2
episode_steps: 630        # two placements, as TOWER3 and INSERT2
domain: pddl/cubes_domain.pddl
problem: pddl/stack_on_seated.pddl
