"""A tiny non-ManiSkill world that shows rlops' transforms on any TorchRL env."""
