# INSERT2: ManiSkill task TrayInsert2-v1, PDDL problem conf/pddl/insert2.pddl.
name: insert2
num_cubes: 2
episode_steps: 630        # (operators x (cubes - 1) + 2) x 45 steps, as in the authors' code
domain: pddl/cubes_domain.pddl
problem: pddl/insert2.pddl
