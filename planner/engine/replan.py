"""Rescheduling from an execution state (001 section 5: Tercio reschedules when execution leaves the
bounds of the flexible schedule): the problem that remains at ``now``, and its solution."""
from __future__ import annotations

import math

from .model import Authority, Deadline, Duration, Problem, Subtask
from .tercio import EngineResult, solve


def remaining_problem(p: Problem, started: dict[str, tuple[str, float]], finished: dict[str, float], now: float,
                      release: float, expect_finish: dict[str, float] | None = None,
                      drop_member: str | None = None, pinned: dict[str, str] | None = None,
                      pessimistic: bool = False) -> Problem:
    """The problem from ``now``: done subtasks fixed; running ones keep member and start and last at
    least until now (``expect_finish`` gives when one that overran is now expected to end); the rest
    start at ``release`` at the earliest; ``pinned`` ones (dispatched, not started) keep their member.
    ``drop_member`` can do none of the rest (SAGAT question 17: the team re-allocates without it).
    ``pessimistic``: what is not finished lasts its upper bound (the dispatcher's network: the windows it
    gives then hold whatever the members take within their bounds)."""
    expect_finish = expect_finish or {}
    pinned = pinned or {}
    subs, dls = [], list(p.deadlines)
    for t in p.subtasks:
        if t.id in started:
            m, s0 = started[t.id]
            d = t.durations[m]
            if t.id in finished:
                dur = finished[t.id] - s0
                dd = Duration(dur, dur, dur)
            else:
                el = now - s0
                proj = max(d.expected, el, expect_finish.get(t.id, -math.inf) - s0)
                dd = Duration(max(d.lb, el), max(d.ub, proj), proj)
                if pessimistic:
                    dd = Duration(dd.ub, dd.ub, dd.ub)
            subs.append(Subtask(t.id, {m: dd}, t.resource, t.kind, s0))
            dls.append(Deadline(t.id, s0 + dd.ub))
        else:
            durs = {m: d for m, d in t.durations.items() if m != drop_member} if drop_member else t.durations
            if t.id in pinned and pinned[t.id] in durs:
                durs = {pinned[t.id]: durs[pinned[t.id]]}
            if pessimistic:
                durs = {m: Duration(d.ub, d.ub, d.ub) for m, d in durs.items()}
            subs.append(Subtask(t.id, durs, t.resource, t.kind, max(t.release, release)))
    a = p.authority
    prefs = p.preferences
    if drop_member:
        a, prefs = Authority("autonomous"), None
    elif a.mode == "manual":
        a = Authority("manual", a.participant, {**a.assignments, **{k: v[0] for k, v in started.items()}})
    elif a.mode == "semi":
        a = Authority("semi", a.participant,
                      {k: v for k, v in a.assignments.items() if k not in started or started[k][0] == a.participant}
                      | {k: v[0] for k, v in started.items() if v[0] == a.participant})
    return Problem(members=p.members, subtasks=subs, precedence=p.precedence, windows=p.windows, deadlines=dls,
                   objective=p.objective, authority=a, preferences=prefs, name=p.name, note=p.note)


def reschedule(problem: Problem, started: dict[str, tuple[str, float]], finished: dict[str, float],
               now: float, time_limit: float = 2.0, **kw) -> EngineResult:
    """Solve again from time `now`: `started` maps subtask -> (member, start time); `finished` maps a
    started subtask -> finish time. Done and running subtasks keep their member and start; the rest
    may start at `now` at the earliest (section 5: Tercio reschedules when execution leaves the bounds)."""
    return solve(remaining_problem(problem, started, finished, now, now), time_limit=time_limit, **kw)


__all__ = ["remaining_problem", "reschedule"]
