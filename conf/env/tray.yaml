# The tray world (envs.maniskill_env.ManiSkillEnv).
backend: cpu            # cpu | gpu (ManiSkill's GPU backend, needs CUDA)
num_envs: 1
yaw_range_deg: 15.0     # cube spawn yaw range (+-); see docs/architecture.md, "Slots and insertion"
render: false
rewards: rlops           # a table of envs/rewards.py: REWARDS (paper: Table III as published; README, "Options")
undo_penalty: 0.0       # every operator's loss per other cube it moves off a cube or out of a slot (envs/rewards.py)
scene_objects: 0        # operator inputs also show this many nearest other cubes and slots (envs/features.py); 0: none
