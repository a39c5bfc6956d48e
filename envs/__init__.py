"""ManiSkill 3 cube-tray world for rlops: tasks, controller, TorchRL adapter, grounding, rewards."""
from envs import tray  # noqa: F401  (registers the Tray*-v1 tasks and the panda_tray agent)
