"""Schedules built with the allocation decided on the way (a serial schedule-generation scheme): subtasks
are taken one at a time among those whose precedence predecessors are scheduled, each put on the
capable member where it finishes first, at the earliest time its member, its unary resource (eqs.
10-13), its predecessors with their lags (eq. 7) and its release allow. Three priority rules: earliest
finish first; earliest deadline first (the latest start that the deadlines of eq. 9 allow along
precedence, with every subtask at its shortest duration); and "bottleneck": a station's subtask on its
fastest member only, as soon as it can start, ahead of the rest, the longest tail first among those
(Schrage's rule for the station as one machine), unless a station subtask's window (eq. 8) would close
while that one runs (that one goes first), the others earliest finish first. With ``noise`` the
first two are drawn at random around them. The result is checked on the full temporal network
(graph.evaluate: windows, eq. 8, and deadlines), so it is a schedule or nothing. ``repaired_schedule`` repeats the scheme with
the subtasks before a missed deadline moved up the priorities by how late it was (iterative repair).
The Tercio loop falls back on these when the sequencer finds no order for the MILP's allocations
(tight deadlines)."""
from __future__ import annotations

import random
import time

from .allocation import static_heads_tails
from .graph import Eval, evaluate
from .model import INF, Compiled, precedence_order


def latest_starts_shortest(cp: Compiled) -> list[float]:
    lst = [cp.deadline[i] - cp.mind[i] for i in range(cp.n)]
    for u in reversed(precedence_order(cp)):
        for v, c in cp.psucc[u]:
            x = lst[v] - c - cp.mind[u]
            if x < lst[u]:
                lst[u] = x
    return lst


def serial_schedule(cp: Compiled, rule: str = "finish", rng: random.Random | None = None,
                    noise: float = 0.0, bonus: list[float] | None = None,
                    late: list[tuple[int, float]] | None = None,
                    alloc: list[int] | None = None) -> tuple[list[int], list[list[int]], Eval] | None:
    """(assign, seqs, evaluation) of the serial scheme with priority ``rule`` ("finish", "deadline" or
    "bottleneck"), or None when its schedule breaks a window or a deadline. ``bonus``: subtracted from
    each subtask's priority (not with "bottleneck"); ``late`` gets (subtask, how late) for every deadline
    the schedule misses, ``alloc`` the allocation (also when the schedule fails)."""
    n = cp.n
    lst = latest_starts_shortest(cp) if rule == "deadline" else None
    bottleneck = rule == "bottleneck"
    if bottleneck:
        tail = static_heads_tails(cp)[1]
        fastest = [min(cp.cap[i], key=lambda a: (cp.dur[i][a], a)) for i in range(n)]
        closes: list[list[tuple[int, float]]] = [[] for _ in range(n)]  # i's windows (first end, max)
        for u, v, D in cp.win:
            closes[v].append((u, D))
        start = [INF] * n
    free = [0.0] * cp.nmach
    ready = list(cp.release)
    npred = [len(cp.ppred[i]) for i in range(n)]
    eligible = [i for i in range(n) if npred[i] == 0]
    assign = [-1] * n
    fin = [0.0] * n
    seqs: list[list[int]] = [[] for _ in range(cp.nmach)]
    for _ in range(n):
        best = None
        for i in eligible:
            r = cp.res[i]
            base = ready[i]
            if r >= 0 and free[r] > base:
                base = free[r]
            for a in ((fastest[i],) if bottleneck and r >= 0 else cp.cap[i]):
                st = free[a] if free[a] > base else base
                f = st + cp.dur[i][a]
                if bottleneck:  # a station's next subtask as soon as it can start, the longest tail first
                    key = (st, 0, -tail[i], i, a) if r >= 0 else (f, 1, 0.0, i, a)
                    if best is None or key < best[0]:
                        best = (key, i, a, st)
                    continue
                key0 = f if lst is None else lst[i]
                if bonus is not None:
                    key0 -= bonus[i]
                if noise and rng is not None:
                    key0 += noise * rng.random() * cp.mind[i]
                key = (key0, st, i, a)
                if best is None or key < best[0]:
                    best = (key, i, a, st)
        if best is None:
            return None
        if bottleneck and cp.res[best[1]] >= 0:
            best = _window_first(cp, best, eligible, free, ready, fastest, closes, start)
        _key, i, a, st = best
        f = st + cp.dur[i][a]
        if bottleneck:
            start[i] = st
        fin[i] = f
        assign[i] = a
        seqs[a].append(i)
        free[a] = f
        if cp.res[i] >= 0:
            seqs[cp.res[i]].append(i)
            free[cp.res[i]] = f
        eligible.remove(i)
        for v, c in cp.psucc[i]:
            if f + c > ready[v]:
                ready[v] = f + c
            npred[v] -= 1
            if npred[v] == 0:
                eligible.append(v)
    if alloc is not None:
        alloc[:] = assign
    if late is not None:
        late.extend((i, fin[i] - cp.deadline[i]) for i in range(n) if fin[i] > cp.deadline[i] + 1e-9)
    ev = evaluate(cp, assign, seqs)
    if not ev.ok:
        return None
    return assign, seqs, ev


def _window_first(cp: Compiled, best, eligible, free, ready, fastest, closes, start):
    """The bottleneck rule's look-ahead: a station subtask whose window (eq. 8) is open and would close
    while the station's chosen next subtask runs goes first (the one whose window closes first)."""
    r = cp.res[best[1]]
    f = best[3] + cp.dur[best[1]][best[2]]
    pick = None
    for i in eligible:
        if i == best[1] or cp.res[i] != r or not closes[i]:
            continue
        a = fastest[i]
        latest = min((start[u] + D for u, D in closes[i] if start[u] < INF), default=INF) - cp.dur[i][a]
        st = max(ready[i], free[a], free[r])
        if latest < f and st <= latest and (pick is None or latest < pick[0]):
            pick = (latest, i, a, st)
    return best if pick is None else ((pick[3], -1, 0.0, pick[1], pick[2]), pick[1], pick[2], pick[3])


def repaired_schedule(cp: Compiled, rule: str = "finish", passes: int = 20, rng: random.Random | None = None,
                      deadline: float | None = None) -> tuple[list[int], list[list[int]], Eval] | None:
    """The serial scheme again and again, the predecessors (along precedence) of every missed deadline
    moved up the priorities by a quarter of how late it was, until a schedule meets every deadline and
    window; once the deadlines are met and only windows fail, the scheme's allocation is ordered by
    Tercio's sequencer (whose schedulability test keeps the windows), earliest deadline first."""
    from .sequencer import latest_starts, sequence
    bonus = [0.0] * cp.n
    for _ in range(passes):
        if deadline is not None and time.perf_counter() > deadline:
            return None
        late: list[tuple[int, float]] = []
        alloc: list[int] = []
        got = serial_schedule(cp, rule, rng, 0.0, bonus, late, alloc)
        if got is not None:
            return got
        if not late:  # a window, not a deadline: the sequencer on this allocation
            for urg in (latest_starts(cp, alloc), None):
                ev, seqs = sequence(cp, alloc, urgency=urg)
                if ev is not None:
                    return alloc, seqs, ev
            return None
        for j, d in late:
            stack, seen = [j], {j}
            while stack:
                x = stack.pop()
                bonus[x] += 0.25 * d  # damped: a full step overshoots and makes others late
                for u, _c in cp.ppred[x]:
                    if u not in seen:
                        seen.add(u)
                        stack.append(u)
    return None


__all__ = ["serial_schedule", "latest_starts_shortest", "INF"]
