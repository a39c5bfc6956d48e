# TOWER3: ManiSkill task TrayTower3-v1, PDDL problem conf/pddl/tower3.pddl.
name: tower3
num_cubes: 3
episode_steps: 630        # (operators x (cubes - 1) + 2) x 45 steps, as in the authors' code
domain: pddl/cubes_domain.pddl
problem: pddl/tower3.pddl
