# INSERT: ManiSkill task TrayInsert-v1, PDDL problem conf/pddl/insert.pddl.
name: insert
num_cubes: 1
episode_steps: 360        # (operators x (cubes - 1) + 2) x 45 steps, as in the authors' code
domain: pddl/cubes_domain.pddl
problem: pddl/insert.pddl
