"""The algorithms ``algo=`` chooses, each one small record of what it changes in the training loop:
what steps the envs, which loss the heads learn, when learning starts, whether labels replace the
actions. The loop, the learner and evaluation read the record; none of them tests ``cfg.algo``."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Algorithm:
    name: str
    per_operator: bool          # one head per operator, each on its own reward; else one head on the task reward
    loss: str                   # "sac" (critics and temperatures) or "bc" (behaviour cloning)
    scripted_acts: bool         # the scripted operators step the envs (behaviour cloning's demonstrations)
    scripted_labels: bool       # the scripted operators' actions replace the actions taken (DAgger)
    motion_inputs: bool         # the heads' default for ``learner.motion_inputs``: cloned heads go without

    def learning_starts(self, cfg) -> int:
        """Frames before the first update: the random warm-up, or one batch of demonstrations."""
        return cfg.learner.batch_size if self.scripted_acts else cfg.collector.warmup_frames

    def warmup_frames(self, cfg) -> int:
        """Random-action frames at the start of collection (none where the scripts act)."""
        return 0 if self.scripted_acts else cfg.collector.warmup_frames

    def head_names(self, operators: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(operators) if self.per_operator else ("task",)


ALGORITHMS = {a.name: a for a in (
    # SAC-X: one head per operator on its own reward, the scheduled head acting
    Algorithm("sacx", per_operator=True, loss="sac", scripted_acts=False, scripted_labels=False, motion_inputs=True),
    # flat SAC: one head on the task's sparse reward
    Algorithm("sac", per_operator=False, loss="sac", scripted_acts=False, scripted_labels=False, motion_inputs=True),
    # behaviour cloning: the scripted operators act, each head learns its operator's actions
    Algorithm("bc", per_operator=True, loss="bc", scripted_acts=True, scripted_labels=False, motion_inputs=False),
    # DAgger: the heads act and learn the scripted operators' actions on the states they visit
    Algorithm("dagger", per_operator=True, loss="bc", scripted_acts=False, scripted_labels=True, motion_inputs=False),
)}


def algorithm(name: str) -> Algorithm:
    if name not in ALGORITHMS:
        raise ValueError(f"algo={name!r} is unknown; choose one of {', '.join(ALGORITHMS)}")
    return ALGORITHMS[name]
