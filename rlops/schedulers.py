"""High-level schedulers: which operator runs, bound to which objects, at every step.

A scheduler is a ``TensorDictModuleBase`` that reads ``predicates`` (bool ``[B, P]``) and
``is_init`` (bool ``[B, 1]``, an episode's first step) and writes ``operator`` (long ``[B, 1]``, index into
``task.operators``) and ``binding`` (long ``[B, A]``, indices into ``task.objects`` of the
operator's arguments, -1 padded). Its memory lives in the tensordict under ``sched_*`` keys
(``state_spec()``), so it carries between steps like any recurrent TorchRL state and partial resets
need nothing special. ``rlops.transforms.Schedule`` runs it inside the env.

All schedulers choose again at an episode's first step, once the running operator's effect has
held for its hold time, after ``timeout`` steps, and every ``period`` steps if set; subclasses add
their own reasons (the planner: a disturbance) and their own choice.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import Composite, Unbounded

from rlops.planner import NO_PLAN, Planner
from rlops.symbolic import SymbolicTask

STATE_KEYS = ("sched_variant", "sched_steps", "sched_held", "sched_plan_len", "sched_disturbed")
BINDING_KEY = "sched_binding"


class Scheduler(TensorDictModuleBase):
    disturbance_hold = 1      # steps a disturbance must last to force a new choice (see _disturbed)

    def __init__(self, task: SymbolicTask, hold_steps: dict[str, int], timeout: int | dict[str, int] = 45,
                 period: int | None = None, seed: int = 0):
        super().__init__()
        missing = [o for o in task.operators if o not in hold_steps]
        if missing:
            raise ValueError(f"hold_steps has no entry for operator(s) {missing}")
        self.task, self.period = task, period
        self.timeout = self._per_operator(timeout, "timeout")
        self.hold = torch.tensor([int(hold_steps[o]) for o in task.operators])
        self.generator = torch.Generator().manual_seed(seed)
        self.in_keys = ["predicates", "is_init", *STATE_KEYS, BINDING_KEY]
        self.out_keys = ["operator", "binding", *STATE_KEYS, BINDING_KEY]

    def _per_operator(self, value, what: str) -> torch.Tensor:
        """An int for all operators, or a mapping with a ``default`` and per-operator entries."""
        if isinstance(value, int):
            return torch.full((len(self.task.operators),), value)
        value = dict(value)
        unknown = set(value) - set(self.task.operators) - {"default"}
        if unknown or ("default" not in value and set(value) != set(self.task.operators)):
            raise ValueError(f"{what} {value} must name operators of the domain "
                             f"({', '.join(self.task.operators)}) and give a 'default'")
        return torch.tensor([int(value.get(o, value.get("default"))) for o in self.task.operators])

    def state_spec(self, batch_size) -> Composite:
        """Specs of the memory keys (``Schedule`` adds them to the env's observation spec)."""
        spec = lambda n: Unbounded((*batch_size, n), dtype=torch.long)
        return Composite({**{k: spec(1) for k in STATE_KEYS}, BINDING_KEY: spec(self.task.arity)},
                         shape=batch_size)

    # ---- the step ----------------------------------------------------------------------------
    def forward(self, td: TensorDictBase) -> TensorDictBase:
        preds = td.get("predicates")
        B, dev = preds.shape[0], preds.device
        zeros = lambda: torch.zeros(B, 1, dtype=torch.long, device=dev)
        variant = td.get("sched_variant", None)
        init = td.get("is_init", torch.ones(B, 1, dtype=torch.bool, device=dev)).reshape(B)
        if variant is None:
            variant, steps, held, plan_len, disturbed = zeros(), zeros(), zeros(), zeros(), zeros()
            binding = torch.full((B, self.task.arity), -1, dtype=torch.long, device=dev)
            init = torch.ones(B, dtype=torch.bool, device=dev)
        else:
            steps, held, plan_len, disturbed = (td.get(k) for k in STATE_KEYS[1:])
            binding = td.get(BINDING_KEY).clone()
        variant, steps, held, plan_len, disturbed = (
            x.reshape(B).clone() for x in (variant, steps, held, plan_len, disturbed))
        valid = variant >= 0
        achieved = valid & self.task.achieved(preds, variant.clamp(min=0).cpu()).to(dev)
        held = torch.where(achieved, held + 1, torch.zeros_like(held))
        steps = steps + 1
        op = self.task.variant_op.to(dev)[variant.clamp(min=0)]
        choose = init | (held >= self.hold.to(dev)[op]) | (steps >= self.timeout.to(dev)[op]) | ~valid
        if self.period:
            choose |= steps >= self.period
        disturbed = torch.where(self._disturbed(preds, plan_len), disturbed + 1, torch.zeros_like(disturbed))
        choose |= disturbed >= self.disturbance_hold
        idx = choose.nonzero().flatten()
        if len(idx):
            new_variant, new_len = self._choose(preds[idx], td[idx])
            variant[idx], plan_len[idx] = new_variant, new_len
            steps[idx], held[idx], disturbed[idx] = 0, 0, 0
            binding[idx] = self._binding(preds[idx], new_variant)
        op = self.task.variant_op.to(dev)[variant.clamp(min=0)]
        td.set("operator", op.unsqueeze(-1))
        td.set("binding", binding)
        for k, v in zip(STATE_KEYS, (variant, steps, held, plan_len, disturbed)):
            td.set(k, v.unsqueeze(-1))
        td.set(BINDING_KEY, binding)
        return td

    def _binding(self, preds: torch.Tensor, variant: torch.Tensor) -> torch.Tensor:
        """Binding of newly chosen variants: their arguments' object indices."""
        return self.task.variant_args.to(variant.device)[variant]

    def _disturbed(self, preds, plan_len) -> torch.Tensor:
        """Whether each env is disturbed now; ``disturbance_hold`` steps in a row force a new choice."""
        return torch.zeros_like(plan_len, dtype=torch.bool)

    def _choose(self, preds, td) -> tuple[torch.Tensor, torch.Tensor]:
        """New ground variant and its plan length (or -1) for each of these envs."""
        raise NotImplementedError

    def dead_end(self, td: TensorDictBase) -> torch.Tensor | None:
        """bool ``[B]`` (or None: never): the envs whose episode should end here, truncated."""
        return None

    def end_episodes(self, memory: TensorDictBase) -> None:
        """Called by ``Schedule`` with the memory of the envs whose episode has just ended (done);
        schedulers that learn from whole episodes (``LearnedScheduler``) update here."""

    def learned_state(self) -> dict:
        """What the scheduler has learned, as tensors and plain values (kept in checkpoints)."""
        return {}

    def load_learned_state(self, state: dict) -> None:
        """Restore ``learned_state()``."""


def _applicable_or_any(task: SymbolicTask, preds, ops: torch.Tensor, generator) -> torch.Tensor:
    """For each env, a random ground variant of ``ops[i]``, preferring applicable ones."""
    of_op = task.variant_op[None] == ops[:, None].cpu()                    # [B, V]
    app = task.applicable(preds.cpu()) & of_op
    pool = torch.where(app.any(-1, keepdim=True), app, of_op).float()
    return torch.multinomial(pool, 1, generator=generator).flatten().to(preds.device)


class PlannerScheduler(Scheduler):
    """The paper's scheduler: run the first step of a shortest plan to the problem's goal.

    Chooses again, besides the common reasons, after a disturbance: when the plan from the current
    state has been at least ``disturbance_steps`` longer than when the operator was chosen for
    ``disturbance_hold`` steps in a row (a dropped cube undoes several steps for good; an operator
    passing through states where its preconditions briefly fail, such as insert lowering a cube
    below the lifted height or a released cube falling into its slot, does not). Where no plan
    exists (a transient physical state) or the goal holds it runs ``fallback`` (any operator if
    unset; the cube world uses ``open``, as the authors' code does). A binding position the
    operator lacks (reach has no target) is filled from the plan's next step on the same objects,
    so policies know where the block goes. With ``dead_end_steps`` set, a state without a plan for
    that many steps in a row (``sched_no_plan``) is a dead end: ``dead_end`` says so and the
    ``Schedule`` transform truncates the episode.
    """

    MEMORY = ("sched_no_plan",)

    def __init__(self, task: SymbolicTask, hold_steps, fallback: str | None = None, disturbance_steps: int = 2,
                 disturbance_hold: int = 20, dead_end_steps: int | None = None, **kw):
        super().__init__(task, hold_steps, **kw)
        self.disturbance_steps, self.disturbance_hold = int(disturbance_steps), int(disturbance_hold)
        self.dead_end_steps = None if dead_end_steps is None else int(dead_end_steps)
        self.planner = Planner(task)
        ops = [task.operator_index(fallback)] if fallback else list(range(len(task.operators)))
        self._fallback_ops = torch.tensor(ops)
        self.in_keys = [*self.in_keys, *self.MEMORY]
        self.out_keys = [*self.out_keys, *self.MEMORY]

    def state_spec(self, batch_size) -> Composite:
        spec = super().state_spec(batch_size)
        spec["sched_no_plan"] = Unbounded((*batch_size, 1), dtype=torch.long)
        return spec

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        preds = td.get("predicates")
        B, dev = preds.shape[0], preds.device
        count = td.get("sched_no_plan", None)
        count = torch.zeros(B, 1, dtype=torch.long, device=dev) if count is None else count
        init = td.get("is_init", torch.ones(B, 1, dtype=torch.bool, device=dev)).reshape(B, 1)
        td = super().forward(td)                 # calls _disturbed on these predicates once
        no_plan = (self._plan_len_now == NO_PLAN).to(dev).reshape(B, 1)
        td.set("sched_no_plan", torch.where(no_plan, torch.where(init, 0, count) + 1, 0))
        return td

    def dead_end(self, td: TensorDictBase) -> torch.Tensor | None:
        if self.dead_end_steps is None:
            return None
        return td.get("sched_no_plan").reshape(-1) >= self.dead_end_steps

    def _disturbed(self, preds, plan_len):
        _, now = self.planner.first_steps(preds)
        self._plan_len_now = now                  # forward counts steps without a plan from it
        return (now >= plan_len + self.disturbance_steps) & (plan_len >= 0) & (now != NO_PLAN)

    def _choose(self, preds, td):
        variant, length = self.planner.first_steps(preds)
        stuck = (length <= 0).nonzero().flatten()
        if len(stuck):   # goal reached or no plan: the fallback operator (or any operator) on these objects
            ops = self._fallback_ops[torch.randint(len(self._fallback_ops), (len(stuck),), generator=self.generator)]
            variant[stuck] = _applicable_or_any(self.task, preds[stuck], ops.to(preds.device), self.generator)
        return variant, length

    def _binding(self, preds, variant):
        args = self.task.variant_args[variant.cpu()].clone()
        for i in (args < 0).any(-1).nonzero().flatten().tolist():
            known = args[i] >= 0
            for v in self.planner.plan(self._applied(preds[i].cpu(), int(variant[i]))) or []:
                later = self.task.variant_args[v]
                if (later[known] == args[i][known]).all() and (later[~known] >= 0).all():
                    args[i] = later
                    break
        return args.to(variant.device)

    def _applied(self, state: torch.Tensor, v: int) -> torch.Tensor:
        return (state & ~self.task.delete[v]) | self.task.add[v]


class UniformScheduler(Scheduler):
    """SAC-U: every operator equally likely, bound at random (applicable bindings first)."""

    def _choose(self, preds, td):
        K = len(self.task.operators)
        ops = torch.randint(K, (preds.shape[0],), generator=self.generator)
        return _applicable_or_any(self.task, preds, ops, self.generator), torch.full_like(ops, NO_PLAN).to(preds.device)


class WeightedScheduler(Scheduler):
    """LfGP's weighted scheduler: the main operator with probability ``main_prob``, the others
    sharing the rest equally; bound at random (applicable bindings first)."""

    def __init__(self, task: SymbolicTask, hold_steps, main: str, main_prob: float = 0.5, **kw):
        super().__init__(task, hold_steps, **kw)
        if not 0.0 <= main_prob <= 1.0:
            raise ValueError(f"main_prob={main_prob} must lie in [0, 1]")
        K, k = len(task.operators), task.operator_index(main)
        self.probs = torch.full((K,), (1.0 - main_prob) / max(K - 1, 1))
        self.probs[k] = main_prob

    def _choose(self, preds, td):
        ops = torch.multinomial(self.probs, preds.shape[0], replacement=True, generator=self.generator)
        return _applicable_or_any(self.task, preds, ops, self.generator), torch.full_like(ops, NO_PLAN).to(preds.device)


class FixedScheduler(Scheduler):
    """One operator throughout (single-operator training and evaluation), bound to an
    applicable binding where one exists."""

    def __init__(self, task: SymbolicTask, hold_steps, operator: str, **kw):
        super().__init__(task, hold_steps, **kw)
        self.operator = task.operator_index(operator)

    def _choose(self, preds, td):
        ops = torch.full((preds.shape[0],), self.operator, dtype=torch.long)
        return _applicable_or_any(self.task, preds, ops, self.generator), torch.full_like(ops, NO_PLAN).to(preds.device)


class LearnedScheduler(Scheduler):
    """SAC-Q (LfGP's learned scheduler): a Q-table over schedule prefixes, learned from the task's
    own sparse reward (1 for every step the problem's goal holds).

    An episode's choices form its schedule; choice j is drawn from a Boltzmann distribution over
    ``Q[schedule[:j]]`` with temperature ``max(temperature * decay ** n, min_temperature)``, n the
    episodes learned from so far. When an episode ends, each choice j < ``horizon`` moves its entry
    toward the Monte-Carlo return G_j (undiscounted task reward from its slot to the episode's
    end) at ``rate``. Choices past the horizon are uniform and their reward counts to the last
    slot. The table lives in the scheduler, i.e. in the env: one per collector process, kept in
    checkpoints through ``learned_state`` / ``load_learned_state``."""

    MEMORY = ("sched_schedule", "sched_slot", "sched_returns")

    def __init__(self, task: SymbolicTask, hold_steps, horizon: int = 8, rate: float = 0.6,
                 temperature: float = 360.0, decay: float = 0.9995, min_temperature: float = 0.1, **kw):
        super().__init__(task, hold_steps, **kw)
        if horizon < 1 or not 0 < rate <= 1 or min_temperature <= 0:
            raise ValueError(f"learned scheduler needs horizon >= 1, 0 < rate <= 1 and min_temperature > 0 "
                             f"(got horizon={horizon}, rate={rate}, min_temperature={min_temperature})")
        self.horizon, self.rate = int(horizon), float(rate)
        self.temperature0, self.decay, self.min_temperature = float(temperature), float(decay), float(min_temperature)
        self.table: dict[tuple[int, ...], torch.Tensor] = {}
        self.episodes = 0
        self.in_keys = [*self.in_keys, *self.MEMORY]
        self.out_keys = [*self.out_keys, *self.MEMORY]

    @property
    def temperature(self) -> float:
        return max(self.temperature0 * self.decay ** self.episodes, self.min_temperature)

    def state_spec(self, batch_size) -> Composite:
        spec = super().state_spec(batch_size)
        H = self.horizon
        spec["sched_schedule"] = Unbounded((*batch_size, H), dtype=torch.long)
        spec["sched_slot"] = Unbounded((*batch_size, 1), dtype=torch.long)
        spec["sched_returns"] = Unbounded((*batch_size, H))
        return spec

    def q_values(self, prefix: tuple[int, ...]) -> torch.Tensor:
        return self.table.get(prefix, torch.zeros(len(self.task.operators)))

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        preds = td.get("predicates")
        B, dev, H = preds.shape[0], preds.device, self.horizon
        init = td.get("is_init", torch.ones(B, 1, dtype=torch.bool, device=dev)).reshape(B)
        if "sched_schedule" not in td.keys():
            init = torch.ones(B, dtype=torch.bool, device=dev)
            schedule, slot, returns = (torch.full((B, H), -1, dtype=torch.long, device=dev),
                                       torch.zeros(B, 1, dtype=torch.long, device=dev), torch.zeros(B, H, device=dev))
        else:
            schedule, slot, returns = (td.get(k).clone() for k in self.MEMORY)
        schedule[init], slot[init], returns[init] = -1, 0, 0.0
        running = (slot.reshape(B) - 1).clamp(min=0, max=H - 1)           # the slot this step's reward belongs to
        reward = self.task.goal_reached(preds.cpu()).to(dev).float() * ~init
        returns[torch.arange(B, device=dev), running] += reward
        td.set("sched_schedule", schedule)
        td.set("sched_slot", slot)
        td = super().forward(td)
        chosen = td.get("sched_steps").reshape(B) == 0                   # record this step's choices
        record = chosen & (slot.reshape(B) < H)
        schedule[record, slot.reshape(B)[record]] = td.get("operator").reshape(B)[record]
        slot[chosen] += 1
        for k, v in zip(self.MEMORY, (schedule, slot, returns)):
            td.set(k, v)
        return td

    def _choose(self, preds, td):
        T, K = self.temperature, len(self.task.operators)
        ops = []
        for schedule, slot in zip(td.get("sched_schedule").tolist(), td.get("sched_slot").reshape(-1).tolist()):
            q = self.q_values(tuple(schedule[:slot])) if slot < self.horizon else torch.zeros(K)
            ops.append(int(torch.multinomial(torch.softmax(q / T, 0), 1, generator=self.generator)))
        ops = torch.tensor(ops, dtype=torch.long)
        return _applicable_or_any(self.task, preds, ops, self.generator), torch.full_like(ops, NO_PLAN).to(preds.device)

    def end_episodes(self, memory: TensorDictBase) -> None:
        for schedule, slot, returns in zip(*(memory.get(k).cpu() for k in self.MEMORY)):
            n = min(int(slot), self.horizon)
            if n == 0:
                continue
            G = returns[:n].flip(0).cumsum(0).flip(0)                       # return from each slot on
            for j in range(n):
                prefix, a = tuple(schedule[:j].tolist()), int(schedule[j])
                q = self.q_values(prefix).clone()
                q[a] += self.rate * (float(G[j]) - q[a])
                self.table[prefix] = q
            self.episodes += 1

    def learned_state(self) -> dict:
        H = self.horizon
        prefixes = torch.full((len(self.table), H), -1, dtype=torch.long)
        for r, p in enumerate(self.table):
            prefixes[r, :len(p)] = torch.tensor(p, dtype=torch.long)
        q = torch.stack(list(self.table.values())) if self.table else torch.zeros(0, len(self.task.operators))
        lengths = torch.tensor([len(p) for p in self.table], dtype=torch.long)
        return {"prefixes": prefixes, "lengths": lengths, "q": q, "episodes": self.episodes}

    def load_learned_state(self, state: dict) -> None:
        self.table = {tuple(p[:n].tolist()): q.clone()
                      for p, n, q in zip(state["prefixes"], state["lengths"].tolist(), state["q"])}
        self.episodes = int(state["episodes"])


SCHEDULERS = {"planner": PlannerScheduler, "uniform": UniformScheduler, "weighted": WeightedScheduler,
              "learned": LearnedScheduler, "fixed": FixedScheduler}


def make_scheduler(name: str, task: SymbolicTask, hold_steps, timeout: int = 45, seed: int = 0, **options):
    """Scheduler by config name (``scheduler=planner|uniform|weighted|learned|fixed``)."""
    if name not in SCHEDULERS:
        raise ValueError(f"unknown scheduler {name!r}; choose one of: {', '.join(SCHEDULERS)}")
    timeout = timeout if isinstance(timeout, int) else dict(timeout)
    return SCHEDULERS[name](task, dict(hold_steps), timeout=timeout, seed=seed, **options)
