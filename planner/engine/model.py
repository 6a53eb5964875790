"""Problem model of the scheduling engine: 001 eqs. 3-13
and the fetch/build team's eqs. 1-12 (003).

`Problem` and its parts are frozen msgspec Structs (the documented user-facing form); `compile_problem`
turns one into `Compiled`, plain integer-indexed lists that the solver's inner loops read.
"""
from __future__ import annotations

import math
from typing import Literal

import msgspec

from protocols.messages import AuthorityMode

from ..bounds import topological_order

INF = math.inf


class ProblemError(ValueError):
    """A malformed or infeasible problem; `where` names the subtask or constraint at fault."""

    def __init__(self, message: str, where: str | None = None) -> None:
        super().__init__(message if where is None else f"{where}: {message}")
        self.where = where


class Duration(msgspec.Struct, frozen=True):
    """Duration of one subtask for one member: lb <= f - s <= ub (eq. 5); `expected` (C in eq. 14)
    is what the planner sequences with. Defaults: expected = ub (003 III.E sets the lower bound 25%
    below the measured, i.e. expected, time)."""

    lb: float
    ub: float
    expected: float


class Subtask(msgspec.Struct, frozen=True):
    id: str
    durations: dict[str, Duration]  # members absent cannot do the subtask
    resource: str | None = None  # unary shared resource R (eqs. 12-13), e.g. a fetch station
    kind: str | None = None  # task type, e.g. "fetch" / "build", used by preferences
    release: float = 0.0  # earliest absolute start


class Precedence(msgspec.Struct, frozen=True):
    before: str
    after: str
    min_lag: float = 0.0  # eq. 7: s_after - f_before >= W


class Window(msgspec.Struct, frozen=True):
    from_start: str
    to_finish: str
    max: float  # eq. 8: f_to - s_from <= D_rel


class Deadline(msgspec.Struct, frozen=True):
    subtask: str
    finish_by: float  # eq. 9: f <= D_abs


class Preferences(msgspec.Struct, frozen=True):
    """Participant preferences of 001 section 5.2/5.3.

    Constraints (eqs. 16-17): k_pref_lb <= #preferred assigned to participant <= k_pref_ub, and the
    same for the non-preferred (complement) subtasks. None = no bound.
    Objective term (eq. 15): alpha * makespan - (1 - alpha) * #preferred assigned (alpha None = off).
    Utilization (eqs. 18-19): + utilization_weight * |U_target - sum A_participant * lb|.
    """

    participant: str
    preferred: list[str] = []
    k_pref_lb: float = 0
    k_pref_ub: float | None = None
    k_nonpref_lb: float = 0
    k_nonpref_ub: float | None = None
    alpha: float | None = None
    utilization_target: float | None = None
    utilization_weight: float = 1.0


class Authority(msgspec.Struct, frozen=True):
    """Decision authority (001 section 3.1 / 5.1, 003 III.A). The planner always sequences.

    manual: `assignments` gives a member for every subtask.
    semi: `participant` picks their own subtasks (`assignments` values must be the participant);
          the participant does nothing else; the planner allocates the rest.
    autonomous: the planner allocates everything (`assignments` ignored).
    """

    mode: AuthorityMode = "autonomous"
    participant: str | None = None
    assignments: dict[str, str] = {}


class Problem(msgspec.Struct, frozen=True):
    members: list[str]
    subtasks: list[Subtask]
    precedence: list[Precedence] = []
    windows: list[Window] = []
    deadlines: list[Deadline] = []
    # "makespan" (001), or "max_workload": the largest amount of work (expected durations) given to any one
    # member, subject to the constraints (003 eq. 12; with the terms of eqs. 15, 18-19 where given); or
    # "tercio_workload": Tercio as 003 IV.E ran it, 25 allocations in eq. 12's order, the least makespan kept
    objective: Literal["makespan", "max_workload", "tercio_workload"] = "makespan"
    authority: Authority = Authority()
    preferences: Preferences | None = None
    name: str = "problem"
    note: str = ""


# ---------------------------------------------------------------------------------------------
class Compiled:
    """Integer-indexed form. Machines 0..m-1 are members, m..m+R-1 the unary resources."""

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self.members = list(problem.members)
        self.ids = [t.id for t in problem.subtasks]
        self.n = n = len(self.ids)
        self.m = m = len(self.members)
        midx = {a: k for k, a in enumerate(self.members)}
        self.idx = {t: i for i, t in enumerate(self.ids)}
        self.resources: list[str] = []
        ridx: dict[str, int] = {}
        self.res = [-1] * n
        self.dur: list[list[float | None]] = [[None] * m for _ in range(n)]
        self.lb: list[list[float | None]] = [[None] * m for _ in range(n)]
        self.ub: list[list[float | None]] = [[None] * m for _ in range(n)]
        self.release = [0.0] * n
        self.kind = [None] * n
        for i, t in enumerate(problem.subtasks):
            for a, d in t.durations.items():
                k = midx[a]
                self.dur[i][k] = float(d.expected)
                self.lb[i][k] = float(d.lb)
                self.ub[i][k] = float(d.ub)
            if t.resource is not None:
                if t.resource not in ridx:
                    ridx[t.resource] = len(self.resources)
                    self.resources.append(t.resource)
                self.res[i] = m + ridx[t.resource]
            self.release[i] = float(t.release)
            self.kind[i] = t.kind
        self.nmach = m + len(self.resources)
        # allowed members (capabilities restricted by decision authority)
        cap = [[k for k in range(m) if self.dur[i][k] is not None] for i in range(n)]
        auth = problem.authority
        if auth.mode == "manual":
            for t, a in auth.assignments.items():
                cap[self.idx[t]] = [midx[a]]
        elif auth.mode == "semi" and auth.participant is not None:
            p = midx[auth.participant]
            chosen = {self.idx[t] for t in auth.assignments}
            for i in range(n):
                cap[i] = [p] if i in chosen else [k for k in cap[i] if k != p]
        self.cap = cap
        # precedence edges (u, v, c): s_v >= s_u + p_u + c
        self.prec = [(self.idx[e.before], self.idx[e.after], float(e.min_lag)) for e in problem.precedence]
        # windows (i, j, D): f_j - s_i <= D   <=>  s_i >= s_j + p_j - D
        self.win = [(self.idx[w.from_start], self.idx[w.to_finish], float(w.max)) for w in problem.windows]
        self.deadline = [INF] * n
        for d in problem.deadlines:
            i = self.idx[d.subtask]
            self.deadline[i] = min(self.deadline[i], float(d.finish_by))
        self.psucc: list[list[tuple[int, float]]] = [[] for _ in range(n)]
        self.ppred: list[list[tuple[int, float]]] = [[] for _ in range(n)]
        for u, v, c in self.prec:
            self.psucc[u].append((v, c))
            self.ppred[v].append((u, c))
        self.wout: list[list[tuple[int, float]]] = [[] for _ in range(n)]  # j -> [(i, -D)]
        for i, j, D in self.win:
            self.wout[j].append((i, -D))
        self.has_windows = bool(self.win)
        self.has_deadlines = any(d < INF for d in self.deadline)
        maxd = [max(d for d in row if d is not None) for row in self.dur]
        self.horizon = (sum(maxd) + sum(max(c, 0.0) for _, _, c in self.prec)
                        + max(self.release, default=0.0) + 1.0)
        self.mind = [min(self.dur[i][k] for k in cap[i]) for i in range(n)]
        pref = problem.preferences
        self.pref = None
        if pref is not None:
            self.pref = (midx[pref.participant], {self.idx[t] for t in pref.preferred})

    def p(self, i: int, a: int) -> float:
        return self.dur[i][a]  # type: ignore[return-value]


def compile_problem(problem: Problem) -> Compiled:
    return Compiled(problem)


def precedence_order(cp: "Compiled") -> list[int]:
    """The subtasks in a topological order of the precedence graph (Kahn's algorithm)."""
    return topological_order([[v for v, _ in out] for out in cp.psucc])


def is_integral(cp: Compiled) -> bool:
    """Every duration, lag and release a whole number (then so is every start and the makespan)."""
    vals = [d for row in cp.dur for d in row if d is not None]
    vals += [c for _, _, c in cp.prec] + list(cp.release)
    return all(abs(x - round(x)) < 1e-9 for x in vals)
