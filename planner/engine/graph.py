"""Earliest-time evaluation of a complete sequencing decision (the disjunctive graph).

A solution is an allocation `assign[i]` (member index) and, for every unary machine (members
0..m-1, resources m..), the order of its subtasks `seqs[k]`. Fixing those orders turns eqs. 10-13
into precedence edges; with windows (eq. 8) the graph has backward edges, and the earliest start
times are the least solution of the simple temporal network (label correcting; a positive cycle
or a missed deadline means the orders are infeasible).
"""
from __future__ import annotations

from .model import Compiled

EPS = 1e-9


class Eval:
    __slots__ = ("ok", "start", "dur", "makespan", "order", "mpred", "rpred", "msucc", "rsucc", "why")

    def __init__(self) -> None:
        self.ok = False
        self.why = ""


def machine_links(cp: Compiled, seqs: list[list[int]]) -> tuple[list[int], list[int], list[int], list[int]]:
    n = cp.n
    mpred = [-1] * n
    msucc = [-1] * n
    rpred = [-1] * n
    rsucc = [-1] * n
    m = cp.m
    for k, seq in enumerate(seqs):
        pr, sc = (mpred, msucc) if k < m else (rpred, rsucc)
        for a, b in zip(seq, seq[1:]):
            pr[b] = a
            sc[a] = b
    return mpred, msucc, rpred, rsucc


def evaluate(cp: Compiled, assign: list[int], seqs: list[list[int]], want_order: bool = False) -> Eval:
    n = cp.n
    ev = Eval()
    dur = cp.dur
    p = [dur[i][assign[i]] for i in range(n)]
    mpred, msucc, rpred, rsucc = machine_links(cp, seqs)
    psucc = cp.psucc
    indeg = [len(cp.ppred[i]) for i in range(n)]
    for i in range(n):
        if mpred[i] >= 0:
            indeg[i] += 1
        if rpred[i] >= 0:
            indeg[i] += 1
    order = [i for i in range(n) if indeg[i] == 0]
    k = 0
    while k < len(order):
        u = order[k]
        k += 1
        for v, _c in psucc[u]:
            indeg[v] -= 1
            if indeg[v] == 0:
                order.append(v)
        v = msucc[u]
        if v >= 0:
            indeg[v] -= 1
            if indeg[v] == 0:
                order.append(v)
        v = rsucc[u]
        if v >= 0:
            indeg[v] -= 1
            if indeg[v] == 0:
                order.append(v)
    if len(order) < n:
        ev.why = "cycle"
        return ev
    lo = list(cp.release)
    s = lo[:]
    ppred = cp.ppred
    win = cp.win
    for _rounds in range(n + 2):
        for v in order:
            t = lo[v]
            for u, c in ppred[v]:
                x = s[u] + p[u] + c
                if x > t:
                    t = x
            u = mpred[v]
            if u >= 0:
                x = s[u] + p[u]
                if x > t:
                    t = x
            u = rpred[v]
            if u >= 0:
                x = s[u] + p[u]
                if x > t:
                    t = x
            s[v] = t
        changed = False
        for i, j, D in win:  # s_i >= s_j + p_j - D
            x = s[j] + p[j] - D
            if x > s[i] + EPS:
                lo[i] = x
                changed = True
        if not changed:
            break
        if max(s) > cp.horizon * 2:
            ev.why = "window cycle"
            return ev
    else:
        ev.why = "window cycle"
        return ev
    if cp.has_deadlines:
        dl = cp.deadline
        for i in range(n):
            if s[i] + p[i] > dl[i] + EPS:
                ev.why = f"deadline {cp.ids[i]}"
                return ev
    ev.ok = True
    ev.start = s
    ev.dur = p
    ev.makespan = max((s[i] + p[i] for i in range(n)), default=0.0)
    ev.order = order
    ev.mpred, ev.msucc, ev.rpred, ev.rsucc = mpred, msucc, rpred, rsucc
    return ev


def tails(cp: Compiled, ev: Eval) -> list[float]:
    """q[i] = longest path from the start of i to the end, including p_i (windows ignored)."""
    return longest_tails(ev.order, ev.dur, cp.psucc, (ev.msucc, ev.rsucc))


def longest_tails(order, p, psucc, next_on) -> list[float]:
    """Tails over a topological ``order``: precedence successors (with lags) and, for each sequence in
    ``next_on`` (member, resource), the next subtask on it (-1: none)."""
    q = [0.0] * len(p)
    for u in reversed(order):
        t = 0.0
        for v, c in psucc[u]:
            x = q[v] + c
            if x > t:
                t = x
        for succ in next_on:
            v = succ[u]
            if v >= 0 and q[v] > t:
                t = q[v]
        q[u] = t + p[u]
    return q


def objective(cp: Compiled, assign: list[int], makespan: float) -> float:
    """Objective value: makespan, plus the preference (eq. 15) and utilization (eqs. 18-19) terms."""
    pr = cp.problem.preferences
    if pr is None or cp.pref is None:
        return makespan
    part, preferred = cp.pref
    z = makespan
    if pr.alpha is not None:
        npref = sum(1 for i in preferred if assign[i] == part)
        z = pr.alpha * makespan - (1.0 - pr.alpha) * npref
    if pr.utilization_target is not None:
        util = sum(cp.lb[i][part] for i in range(cp.n) if assign[i] == part)
        z += pr.utilization_weight * abs(pr.utilization_target - util)
    return z


def pref_ok(cp: Compiled, assign: list[int]) -> bool:
    """Eqs. 16-17 on an allocation."""
    pr = cp.problem.preferences
    if pr is None or cp.pref is None:
        return True
    part, preferred = cp.pref
    np_ = sum(1 for i in preferred if assign[i] == part)
    nn = sum(1 for i in range(cp.n) if assign[i] == part and i not in preferred)
    if np_ < pr.k_pref_lb - EPS or (pr.k_pref_ub is not None and np_ > pr.k_pref_ub + EPS):
        return False
    if nn < pr.k_nonpref_lb - EPS or (pr.k_nonpref_ub is not None and nn > pr.k_nonpref_ub + EPS):
        return False
    return True
