"""rlops learners: networks, multi-operator SAC loss, collectors, train and evaluate entry points."""
