"""PDDL domain and problem, grounded into fixed atom columns and boolean operator masks.

``SymbolicTask.load(domain_file, problem_file)`` parses both files with the ``pddl`` library,
checks every name the library lets through (an action or a goal that uses an undeclared predicate,
type or object parses without complaint there) and grounds:

- every atom over the problem's objects gets a fixed column (``atoms``);
- every operator schema and parameter binding becomes ground *variants*, one per disjunct of its
  precondition in disjunctive normal form, with ``pre_pos``/``pre_neg``/``add``/``delete`` masks
  ``[V, P]``; equality and ``forall`` are resolved while grounding;
- applicability over a batch of symbolic states ``[B, P]`` is one masked comparison.

Operators keep the order in which the domain file declares them (the library returns a set).
"""
from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from pathlib import Path

import torch
from pddl.logic.base import And, ExistsCondition, ForallCondition, Not, Or
from pddl.logic.predicates import EqualTo, Predicate
from pddl.logic.terms import Variable
from pddl.parser.domain import DomainParser
from pddl.parser.problem import ProblemParser

Literal = tuple[str, tuple[str, ...]]          # (predicate, objects)
Conj = tuple[frozenset, frozenset]             # (positive atoms, negative atoms)


class PDDLError(ValueError):
    """A PDDL file that cannot be used; the message names the file, the line and the fix."""


def _line_of(text: str, name: str) -> int | None:
    m = re.search(r"[(\s]" + re.escape(name) + r"[\s)]", text)
    return None if m is None else text.count("\n", 0, m.start()) + 1


def _error(path, text: str, what: str, name: str, fix: str) -> PDDLError:
    line = _line_of(text, name)
    where = f"{path}:{line}" if line else str(path)
    return PDDLError(f"{where}: {what} {name!r}; {fix}")


def _declared_twice(path, text: str, pattern: str, what: str, fix: str) -> None:
    """Names matched by ``pattern`` (group 1) must be unique: the ``pddl`` library keeps two
    declarations of one name without a word."""
    seen = {}
    for m in re.finditer(pattern, text):
        name, line = m.group(1), text.count("\n", 0, m.start()) + 1
        if name in seen:
            raise PDDLError(f"{path}:{line}: {what} {name!r} is declared twice (lines {seen[name]} and {line}); {fix}")
        seen[name] = line


def _predicates_block(text: str) -> str:
    """The domain's ``(:predicates ...)`` block, blanked elsewhere so offsets (and lines) stay the file's."""
    start = text.find("(:predicates")
    if start < 0:
        return ""
    depth = 0
    for i in range(start, len(text)):
        depth += {"(": 1, ")": -1}.get(text[i], 0)
        if depth == 0:
            return re.sub(r"[^\n]", " ", text[:start]) + text[start:i]
    return ""


def _parse(parser, path: Path, kind: str):
    text = path.read_text()
    try:
        return parser(text), text
    except Exception as exc:  # the library's syntax errors carry line and column
        raise PDDLError(f"{path}: cannot parse the PDDL {kind}: {exc}") from exc


@dataclass(frozen=True)
class GroundOperator:
    """One ground variant: operator schema ``op`` bound to ``args`` (object names)."""
    op: int
    name: str
    args: tuple[str, ...]
    pre: Conj
    add: frozenset
    delete: frozenset


class SymbolicTask:
    """Grounded cube-world (or any STRIPS-with-negation/or/forall) domain plus one problem."""

    def __init__(self, domain, problem, domain_text: str, problem_text: str, paths):
        self.domain, self.problem = domain, problem
        self._texts = {"domain": (paths[0], domain_text), "problem": (paths[1], problem_text)}
        self._check_names()
        self.type_parent = {str(k): (None if v is None else str(v)) for k, v in domain.types.items()}
        self.objects = tuple(sorted(str(c.name) for c in problem.objects))
        self.object_type = {str(c.name): str(next(iter(c.type_tags))) for c in problem.objects}
        self.operators = tuple(sorted((str(a.name) for a in domain.actions),
                                      key=lambda n: domain_text.find(f":action {n}")))
        self._actions = {str(a.name): a for a in domain.actions}
        self.atoms: tuple[Literal, ...] = tuple(
            (str(p.name), args) for p in sorted(domain.predicates, key=lambda p: domain_text.find(f"({p.name} "))
            for args in itertools.product(*[self.objects_of(str(next(iter(t.type_tags))) if t.type_tags else "object")
                                            for t in p.terms]))
        self.atom_index = {a: i for i, a in enumerate(self.atoms)}
        self.ground = [g for k, name in enumerate(self.operators) for g in self._ground_action(k, name)]
        self.init = self.mask({(str(p.name), tuple(str(t.name) for t in p.terms)) for p in problem.init})
        self.goal = self._dnf(problem.goal, {})
        if not self.goal:
            raise _error(*self._texts["problem"], "the goal can never hold:", "goal", "check its literals")
        P = len(self.atoms)
        self.pre_pos = torch.stack([self.mask(g.pre[0]) for g in self.ground]) if self.ground else torch.zeros(0, P, dtype=torch.bool)
        self.pre_neg = torch.stack([self.mask(g.pre[1]) for g in self.ground]) if self.ground else torch.zeros(0, P, dtype=torch.bool)
        self.add = torch.stack([self.mask(g.add) for g in self.ground]) if self.ground else torch.zeros(0, P, dtype=torch.bool)
        self.delete = torch.stack([self.mask(g.delete) for g in self.ground]) if self.ground else torch.zeros(0, P, dtype=torch.bool)
        self.variant_op = torch.tensor([g.op for g in self.ground], dtype=torch.long)
        self.arity = max((len(self._actions[n].parameters) for n in self.operators), default=0)
        self.variant_args = torch.full((len(self.ground), self.arity), -1, dtype=torch.long)
        for v, g in enumerate(self.ground):
            self.variant_args[v, :len(g.args)] = torch.tensor([self.objects.index(o) for o in g.args])

    # ---- loading -----------------------------------------------------------------------------
    @classmethod
    def load(cls, domain_file, problem_file) -> "SymbolicTask":
        dpath, ppath = Path(domain_file), Path(problem_file)
        for p in (dpath, ppath):
            if not p.is_file():
                raise PDDLError(f"{p}: no such PDDL file")
        domain, dtext = _parse(DomainParser(), dpath, "domain")
        problem, ptext = _parse(ProblemParser(), ppath, "problem")
        if problem.domain_name != domain.name:
            raise _error(ppath, ptext, "the problem is for domain", str(problem.domain_name),
                         f"this domain file defines {domain.name!r}")
        return cls(domain, problem, dtext, ptext, (dpath, ppath))

    def _check_names(self):
        d, p = self.domain, self.problem
        dpath, dtext = self._texts["domain"]
        ppath, ptext = self._texts["problem"]
        preds = {q.name: len(q.terms) for q in d.predicates}
        types = set(d.types) | {"object"}

        def walk(f, bound=frozenset()):
            """Predicates of a formula, each with the variables its quantifiers bind."""
            if isinstance(f, (And, Or)):
                for o in f.operands:
                    yield from walk(o, bound)
            elif isinstance(f, Not):
                yield from walk(f.argument, bound)
            elif isinstance(f, (ForallCondition, ExistsCondition)):
                yield from walk(f.condition, bound | {v.name for v in f.variables})
            elif isinstance(f, (Predicate, EqualTo)):
                yield f, bound

        _declared_twice(dpath, dtext, r"\(:action\s+([^\s()]+)", "action", "rename or remove one of them")
        for m in re.finditer(r"\(:action\s+([^\s()]+)\s+:parameters\s*\(([^)]*)\)", dtext):
            names = re.findall(r"\?([^\s()]+)", m.group(2))     # the library keeps one of two alike
            twice = next((n for i, n in enumerate(names) if n in names[:i]), None)
            if twice is not None:
                line = dtext.count("\n", 0, m.start(2)) + 1
                raise PDDLError(f"{dpath}:{line}: action {m.group(1)!r} declares ?{twice} twice in its "
                                ":parameters; give each parameter its own name")
        _declared_twice(dpath, _predicates_block(dtext), r"\(([^\s():?][^\s()]*)", "predicate",
                        "remove one of the declarations")
        if not d.actions:
            raise PDDLError(f"{dpath}: the domain declares no action; add at least one (:action ...)")

        for q in d.predicates:
            for t in q.terms:
                for tag in t.type_tags:
                    if tag not in types:
                        raise _error(dpath, dtext, "undefined type", tag, "declare it under :types")
        for a in d.actions:
            for v in a.parameters:
                for tag in v.type_tags:
                    if tag not in types:
                        raise _error(dpath, dtext, f"action {a.name!r} uses the undefined type", tag,
                                     "declare it under :types")
            params = {v.name for v in a.parameters}
            for f, bound in itertools.chain(walk(a.precondition), walk(a.effect)):
                terms = (f.left, f.right) if isinstance(f, EqualTo) else f.terms
                for t in terms:
                    if isinstance(t, Variable) and t.name not in params | bound:
                        raise _error(dpath, dtext, f"action {a.name!r} uses ?{t.name}, which is neither one of "
                                     f"its parameters ({', '.join('?' + str(p) for p in sorted(params))}) nor "
                                     "quantified:", f"?{t.name}", "add it to :parameters or bind it with forall")
                if isinstance(f, EqualTo):
                    continue
                if f.name not in preds:
                    raise _error(dpath, dtext, f"action {a.name!r} uses the undefined predicate", f.name,
                                 f"declare it under :predicates (declared: {', '.join(sorted(preds))})")
                if len(f.terms) != preds[f.name]:
                    raise _error(dpath, dtext, f"action {a.name!r} gives {len(f.terms)} arguments to", f.name,
                                 f"it takes {preds[f.name]}")
        objects = {c.name for c in p.objects}
        for c in p.objects:
            for tag in c.type_tags:
                if tag not in types:
                    raise _error(ppath, ptext, "object of the undefined type", tag, "use a type of the domain")
        for f in itertools.chain(p.init, (f for f, _ in walk(p.goal) if isinstance(f, Predicate))):
            if f.name not in preds:
                raise _error(ppath, ptext, "undefined predicate", f.name, "use a predicate of the domain")
            if len(f.terms) != preds[f.name]:
                raise _error(ppath, ptext, f"{len(f.terms)} arguments given to", f.name, f"it takes {preds[f.name]}")
            for t in f.terms:
                if t.name not in objects:
                    raise _error(ppath, ptext, "undefined object", t.name, "declare it under :objects")

    # ---- grounding ---------------------------------------------------------------------------
    def is_a(self, type_name: str, ancestor: str) -> bool:
        while type_name is not None:
            if type_name == ancestor or ancestor == "object":
                return True
            type_name = self.type_parent.get(type_name)
        return False

    def objects_of(self, type_name: str) -> tuple[str, ...]:
        return tuple(o for o in self.objects if self.is_a(self.object_type[o], type_name))

    def _ground_action(self, k: int, name: str):
        a = self._actions[name]
        names = [str(v.name) for v in a.parameters]
        domains = [self.objects_of(str(next(iter(v.type_tags))) if v.type_tags else "object") for v in a.parameters]
        for args in itertools.product(*domains):
            env = dict(zip(names, args))
            add, delete = self._effects(a, env)
            for pre in self._dnf(a.precondition, env):
                yield GroundOperator(k, name, args, pre, add, delete)

    def _term(self, t, env) -> str:
        return str(env.get(str(t.name), t.name))

    def _dnf(self, f, env) -> list[Conj]:
        """Disjunctive normal form of a ground formula: a list of consistent conjunctions."""
        if f is None:
            return [(frozenset(), frozenset())]
        if isinstance(f, Predicate):
            return [(frozenset({(str(f.name), tuple(self._term(t, env) for t in f.terms))}), frozenset())]
        if isinstance(f, EqualTo):
            return [(frozenset(), frozenset())] if self._term(f.left, env) == self._term(f.right, env) else []
        if isinstance(f, And):
            out = [(frozenset(), frozenset())]
            for o in f.operands:
                out = [(p1 | p2, n1 | n2) for p1, n1 in out for p2, n2 in self._dnf(o, env)
                       if not (p1 | p2) & (n1 | n2)]
            return out
        if isinstance(f, Or):
            return [c for o in f.operands for c in self._dnf(o, env)]
        if isinstance(f, (ForallCondition, ExistsCondition)):
            names = [str(v.name) for v in f.variables]
            doms = [self.objects_of(str(next(iter(v.type_tags))) if v.type_tags else "object") for v in f.variables]
            parts = [self._dnf(f.condition, {**env, **dict(zip(names, vals))}) for vals in itertools.product(*doms)]
            if isinstance(f, ExistsCondition):
                return [c for p in parts for c in p]
            out = [(frozenset(), frozenset())]
            for p in parts:
                out = [(p1 | p2, n1 | n2) for p1, n1 in out for p2, n2 in p if not (p1 | p2) & (n1 | n2)]
            return out
        if isinstance(f, Not):
            g = f.argument
            if isinstance(g, Predicate):
                return [(frozenset(), frozenset({(str(g.name), tuple(self._term(t, env) for t in g.terms))}))]
            if isinstance(g, EqualTo):
                return [] if self._dnf(g, env) else [(frozenset(), frozenset())]
            if isinstance(g, Not):
                return self._dnf(g.argument, env)
            if isinstance(g, And):
                return self._dnf(Or(*[Not(o) for o in g.operands]), env)
            if isinstance(g, Or):
                return self._dnf(And(*[Not(o) for o in g.operands]), env)
            if isinstance(g, ForallCondition):
                return self._dnf(ExistsCondition(Not(g.condition), list(g.variables)), env)
            if isinstance(g, ExistsCondition):
                return self._dnf(ForallCondition(Not(g.condition), list(g.variables)), env)
        raise _error(*self._texts["domain"], "unsupported formula", type(f).__name__,
                     "rlops supports and, or, not, =, forall, exists")

    def _effects(self, a, env) -> tuple[frozenset, frozenset]:
        lits = a.effect.operands if isinstance(a.effect, And) else [a.effect]
        add, delete = set(), set()
        for lit in lits:
            neg = isinstance(lit, Not)
            atom = lit.argument if neg else lit
            if not isinstance(atom, Predicate):
                raise _error(*self._texts["domain"], f"action {a.name!r} has an unsupported effect",
                             type(atom).__name__, "effects are (possibly negated) predicates")
            (delete if neg else add).add((str(atom.name), tuple(self._term(t, env) for t in atom.terms)))
        return frozenset(add), frozenset(delete - add)

    # ---- tensors -----------------------------------------------------------------------------
    def mask(self, atoms) -> torch.Tensor:
        m = torch.zeros(len(self.atoms), dtype=torch.bool)
        for a in atoms:
            m[self.atom_index[a]] = True
        return m

    def atom_names(self) -> list[str]:
        return [f"{p}({','.join(args)})" for p, args in self.atoms]

    def operator_index(self, name: str) -> int:
        if name not in self.operators:
            raise PDDLError(f"{self._texts['domain'][0]}: unknown operator {name!r}; "
                            f"the domain defines {', '.join(self.operators)}")
        return self.operators.index(name)

    def applicable(self, state: torch.Tensor) -> torch.Tensor:
        """``[B, P]`` bool states -> ``[B, V]`` bool: which ground variants may run."""
        s = state.float()
        violated = (1 - s) @ self.pre_pos.float().T + s @ self.pre_neg.float().T
        return violated == 0

    def achieved(self, state: torch.Tensor, variant: torch.Tensor) -> torch.Tensor:
        """Whether each env's ground variant ``variant`` [B] has its effect true in ``state``."""
        add, delete = self.add[variant], self.delete[variant]
        return ((state | ~add) & (~state | ~delete)).all(-1)

    def goal_reached(self, state: torch.Tensor) -> torch.Tensor:
        out = torch.zeros(state.shape[0], dtype=torch.bool)
        for pos, neg in self.goal:
            out |= (state | ~self.mask(pos)).all(-1) & (~state | ~self.mask(neg)).all(-1)
        return out
