"""Per-operator statistics of scheduled execution: how often each operator ran, how often its
success test held (for its hold time) while it ran, how long it ran, and (given the time-outs)
how often the scheduler moved on before the success test held or the time-out came."""
from __future__ import annotations

import torch


class OperatorStats:
    """Feed every step with ``update``; a *run* of an operator starts when the scheduler chooses
    it (``sched_steps == 0``) and ends at the next choice or at ``close()``.

    With ``timeouts`` (steps, per operator) a run the scheduler ended by a new choice before its
    time-out without its success test having held is *superseded*, not failed: the planner moved
    on because the operator's symbolic effect held first (lift's effect, lifted, holds at 1 cm;
    its success test asks 4 cm) or a later operator's preconditions did. ``success_rate`` is then
    over the runs that were not superseded."""

    def __init__(self, operators, timeouts=None):
        self.operators = tuple(operators)
        K = len(self.operators)
        self.runs, self.successes, self.steps = torch.zeros(K), torch.zeros(K), torch.zeros(K)
        self.superseded = torch.zeros(K)
        self.timeouts = None if timeouts is None else torch.as_tensor(timeouts, dtype=torch.float32)
        self._op = self._ok = self._len = None

    def update(self, operator: torch.Tensor, new_choice: torch.Tensor, success: torch.Tensor):
        """``operator`` long [B], ``new_choice`` bool [B], ``success`` bool [B, K] (this step)."""
        operator, new_choice = operator.reshape(-1).cpu(), new_choice.reshape(-1).cpu()
        if self._op is None:
            B = operator.shape[0]
            self._op, self._ok, self._len = operator.clone(), torch.zeros(B, dtype=torch.bool), torch.zeros(B)
            new_choice = torch.zeros_like(new_choice)
        self._finish(new_choice, by_choice=True)
        self._op = torch.where(new_choice, operator, self._op)
        self._ok = self._ok & ~new_choice
        self._len = torch.where(new_choice, torch.zeros_like(self._len), self._len) + 1
        self._ok |= success.cpu().gather(-1, self._op.unsqueeze(-1)).squeeze(-1)

    def _finish(self, mask: torch.Tensor, by_choice: bool = False):
        if mask.any():
            ops = self._op[mask]
            self.runs.index_add_(0, ops, torch.ones(len(ops)))
            self.successes.index_add_(0, ops, self._ok[mask].float())
            self.steps.index_add_(0, ops, self._len[mask])
            if by_choice and self.timeouts is not None:
                early = ~self._ok[mask] & (self._len[mask] < self.timeouts[ops])
                self.superseded.index_add_(0, ops, early.float())

    def close(self):
        """End every env's current run (episode ends)."""
        if self._op is not None:
            self._finish(torch.ones_like(self._ok))
            self._op = self._ok = self._len = None

    def summary(self) -> dict[str, dict[str, float]]:
        out = {}
        for k, name in enumerate(self.operators):
            n, decided = float(self.runs[k]), float(self.runs[k] - self.superseded[k])
            out[name] = {"runs": n, "success_rate": float(self.successes[k]) / decided if decided else float("nan"),
                         "mean_steps": float(self.steps[k]) / n if n else float("nan"),
                         "superseded": float(self.superseded[k])}
        return out
