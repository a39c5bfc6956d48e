"""The experiment pipeline, run from a checkout: training loop, learner, replay, logs, run names, evaluation, export, demonstrations, DAgger labels."""
