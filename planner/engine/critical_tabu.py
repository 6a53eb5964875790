"""Tabu search on the makespan (no objective term; the preference bounds of eqs. 16-17 allowed),
in the style of Mastrolilli & Gambardella (2000) for the flexible job-shop, extended to the second
order a subtask sits in (its unary resource, eqs. 12-13), to windows and deadlines (eqs. 8-9).

Each iteration computes heads and tails once and, for every critical subtask v, ranks moves by the
estimated longest path through the moved subtasks: v to the best position of M&G's range (after
every subtask that must precede it, before every one that must follow it) on each member allowed
to do it, v within its resource's order, both at once (joint), and v swapped with a subtask of
another member (load balance). The best few are timed exactly (cycles, windows and deadlines
checked) in that order: the first that shortens the schedule is taken at once, else the best
non-tabu one even if worse, a move that would put a subtask back where it came from being tabu
for a few iterations. After `stall` iterations without a new best, the
search restarts from the best with a few random moves.
"""
from __future__ import annotations

import random
import time
from bisect import bisect_left, bisect_right
from typing import Iterator

from .graph import EPS, longest_tails, machine_links, pref_ok
from .improve import Solution, make_solution
from .model import INF, Compiled


class Times:
    """Heads r, tails q (incl. own duration, windows ignored), durations p, makespan and the
    neighbours of every subtask on its member and resource orders (-1: none)."""
    __slots__ = ("cmax", "r", "q", "p", "mpred", "msucc", "rpred", "rsucc")

    def __init__(self, cmax, r, q, p, mpred, msucc, rpred, rsucc) -> None:
        self.cmax, self.r, self.q, self.p = cmax, r, q, p
        self.mpred, self.msucc, self.rpred, self.rsucc = mpred, msucc, rpred, rsucc


def network_times(cp: Compiled, assign, seqs) -> Times | None:
    """Times on the full temporal network (member and resource orders, windows, deadlines), or
    None when the orders are infeasible: one pass over the DAG, then label correcting from the
    subtasks that broken windows push later."""
    n = cp.n
    dur = cp.dur
    p = [dur[i][assign[i]] for i in range(n)]
    mpred, msucc, rpred, rsucc = machine_links(cp, seqs)
    ppred, psucc = cp.ppred, cp.psucc
    indeg = [len(ppred[i]) + (mpred[i] >= 0) + (rpred[i] >= 0) for i in range(n)]
    order = [i for i in range(n) if indeg[i] == 0]
    r = list(cp.release)
    k = 0
    while k < len(order):
        u = order[k]
        k += 1
        fu = r[u] + p[u]
        for v, c in psucc[u]:
            if fu + c > r[v]:
                r[v] = fu + c
            indeg[v] -= 1
            if indeg[v] == 0:
                order.append(v)
        for v in (msucc[u], rsucc[u]):
            if v >= 0:
                if fu > r[v]:
                    r[v] = fu
                indeg[v] -= 1
                if indeg[v] == 0:
                    order.append(v)
    if len(order) < n:
        return None
    if cp.has_windows and not _push_windows(cp, r, p, msucc, rsucc):
        return None
    if cp.has_deadlines and any(r[i] + p[i] > cp.deadline[i] + EPS for i in range(n)):
        return None
    cmax = max((r[i] + p[i] for i in range(n)), default=0.0)
    q = longest_tails(order, p, psucc, (msucc, rsucc))
    return Times(cmax, r, q, p, mpred, msucc, rpred, rsucc)


def _push_windows(cp: Compiled, r, p, msucc, rsucc) -> bool:
    """Raise the heads r (the DAG's, in place) until every window holds: a window f_j - s_i <= D
    is the edge s_i >= f_j - D; False when the edges close a positive cycle."""
    stack = []
    for i, j, D in cp.win:
        if r[j] + p[j] - D > r[i] + EPS:
            r[i] = r[j] + p[j] - D
            stack.append(i)
    limit = 2 * cp.horizon
    # a positive cycle only shows as values that keep rising: give up after 16 n updates, which
    # bounds the time spent on an infeasible move (was up to 40 ms on 10 x 100); pushes that hold
    # took at most 9 n on fetch/build instances with tight windows, and a push given up on only
    # makes the search skip that move
    budget = 16 * cp.n
    psucc, wout = cp.psucc, cp.wout
    while stack:
        x = stack.pop()
        fx = r[x] + p[x]
        for y, c in psucc[x] + wout[x] + [(msucc[x], 0.0), (rsucc[x], 0.0)]:
            if y >= 0 and fx + c > r[y] + EPS:
                r[y] = fx + c
                budget -= 1
                if r[y] > limit or budget < 0:
                    return False
                stack.append(y)
    return True


def _best_insertion(E, NQ, rv, qv, skip) -> tuple[float, int, float, float]:
    """Best position for v in an order with ends E and negated tails NQ (both nondecreasing) given
    v's own head rv and tail qv: positions in M&G's range [L_k, R_k], ranked by head + tail.
    Returns (head + tail, position, head, tail), position -1 when the range is empty."""
    nL = len(E)
    # L_k (end > rv) is a suffix, R_k (tail > qv) a prefix of the order
    a = bisect_right(E, rv + EPS)
    b = bisect_left(NQ, -qv - EPS)
    lo, hi = (a, b) if a <= b else (b, a)
    best = (INF, -1, 0.0, 0.0)
    for pos in range(lo, hi + 1):
        if pos == skip:
            continue
        s = E[pos - 1] if pos > 0 else rv
        if s < rv:
            s = rv
        t = -NQ[pos] if pos < nL else qv
        if t < qv:
            t = qv
        if s + t < best[0] - EPS:
            best = (s + t, pos, s, t)
    return best


# move kinds: INSERT v at position pos of member k's order (another member: reassignment); REORDER
# v to position pos of its resource's order k; JOINT = INSERT to another member plus REORDER to
# position x; SWAP v with subtask x of member k (each takes the other's member and place)
INSERT, REORDER, JOINT, SWAP = range(4)


def _mg_moves(cp: Compiled, assign, seqs, T: Times, rng: random.Random) -> list[tuple]:
    """Candidate moves (estimate, tiebreak, kind, v, k, pos, x) for the critical subtasks v, sorted
    by the estimated longest path through the moved subtasks (M&G: heads and tails of the current
    schedule, the best insertion position of M&G's range for each subtask and order)."""
    r, q, p = T.r, T.q, T.p
    dur, cap, res = cp.dur, cp.cap, cp.res
    mpred, msucc = T.mpred, T.msucc
    ends = [[r[x] + p[x] for x in L] for L in seqs]
    negq = [[-q[x] for x in L] for L in seqs]
    cmax = T.cmax + EPS
    rnd = rng.random
    memo: dict[tuple[int, bool], tuple[float, float]] = {}

    def head_tail(v, with_resource=True):
        # v's head and tail from outside its member order: release, precedence with lags and,
        # unless v moves on it too, its resource order
        key = (v, with_resource)
        if key not in memo:
            h = cp.release[v]
            for u, c in cp.ppred[v]:
                h = max(h, r[u] + p[u] + c)
            t = 0.0
            for y, c in cp.psucc[v]:
                t = max(t, q[y] + c)
            u, w = T.rpred[v], T.rsucc[v]
            if with_resource and u >= 0:
                h = max(h, r[u] + p[u])
            if with_resource and w >= 0:
                t = max(t, q[w])
            memo[key] = (h, t)
        return memo[key]

    def insertion(v, k, hv, tv):
        # best insertion of v (head hv and tail tv from outside order k) in order k
        if k == assign[v] or k == res[v]:
            idx = seqs[k].index(v)
            return _best_insertion(ends[k][:idx] + ends[k][idx + 1:], negq[k][:idx] + negq[k][idx + 1:], hv, tv, idx)
        return _best_insertion(ends[k], negq[k], hv, tv, -1)

    out = []
    for v in range(cp.n):
        if r[v] + q[v] < T.cmax - EPS:
            continue
        a = assign[v]
        hv, tv = head_tail(v)
        for b in cap[v]:
            if hv + dur[v][b] + tv > cmax:
                continue  # v alone on b would already pass the makespan
            val, pos, _, _ = insertion(v, b, hv, tv)
            if pos >= 0:
                out.append((val + dur[v][b], rnd(), INSERT, v, b, pos, -1))
            if b != a and hv + dur[v][b] + tv <= cmax:
                for move in _swaps(v, a, b, hv, tv, seqs, dur, ends, negq, mpred, msucc, r, p, q, cmax,
                                   head_tail):
                    out.append((move[0], rnd()) + move[1:])
        k = res[v]
        if k < 0:
            continue
        # resource move: v keeps its member
        h, t = head_tail(v, with_resource=False)
        u, w = mpred[v], msucc[v]
        hk = h if u < 0 else max(h, r[u] + p[u])
        tk = t if w < 0 else max(t, q[w])
        val, rpos, _, _ = insertion(v, k, hk, tk)
        if rpos >= 0:
            out.append((val + p[v], rnd(), REORDER, v, k, rpos, -1))
        # joint moves: v to another member and to the resource position its own head suggests
        _, rpos, sr, tr = insertion(v, k, h, t)
        if rpos < 0:
            continue
        for b in cap[v]:
            if b != a and max(h, sr) + dur[v][b] + max(t, tr) <= cmax:
                _, pos, sm, tm = insertion(v, b, h, t)
                if pos >= 0:
                    out.append((max(sm, sr) + dur[v][b] + max(tm, tr), rnd(), JOINT, v, b, pos, rpos))
    out.sort()
    return out


def _swaps(v, a, b, hv, tv, seqs, dur, ends, negq, mpred, msucc, r, p, q, cmax, head_tail) -> Iterator[tuple]:
    """Swaps of v (member a) with a subtask w of member b whose estimate is within the makespan:
    v takes w's place on b, w takes v's place on a. Yields (estimate, SWAP, v, b, place, w)."""
    u0, x0 = mpred[v], msucc[v]
    ea = r[u0] + p[u0] if u0 >= 0 else 0.0
    qa = q[x0] if x0 >= 0 else 0.0
    Lb, Eb, NQb = seqs[b], ends[b], negq[b]
    pv = dur[v][b]
    # w's place j is in range when v fits there: the end of Lb[j-1] and the tail of Lb[j+1]
    # within the makespan (ends rise and tails fall along an order)
    lo = max(0, bisect_left(NQb, hv + pv - cmax) - 1)
    hi = min(len(Lb) - 1, bisect_right(Eb, cmax - pv - tv))
    for j in range(lo, hi + 1):
        w = Lb[j]
        pw = dur[w][a]
        if pw is None:
            continue
        h = Eb[j - 1] if j > 0 and Eb[j - 1] > hv else hv
        t = -NQb[j + 1] if j + 1 < len(Lb) and -NQb[j + 1] > tv else tv
        e1 = h + pv + t
        if e1 > cmax:
            continue
        hw, tw = head_tail(w)
        e2 = (hw if hw > ea else ea) + pw + (tw if tw > qa else qa)
        if e2 <= cmax:
            yield (e1 if e1 > e2 else e2, SWAP, v, b, j, w)


def _reinsert(L: list[int], v: int, pos: int) -> list[int]:
    L = [x for x in L if x != v]
    L.insert(pos, v)
    return L


def apply_mg_move(cp: Compiled, seqs, assign, kind, v, k, pos, x) -> tuple[list[int], list[list[int]]]:
    """The (assign, seqs) after a move of _mg_moves; the inputs are not changed."""
    seqs = list(seqs)
    a = assign[v]
    if kind == REORDER:
        seqs[k] = _reinsert(seqs[k], v, pos)
        return assign, seqs
    if kind == SWAP:
        seqs[a] = [x if y == v else y for y in seqs[a]]
        seqs[k] = [v if y == x else y for y in seqs[k]]
        assign = list(assign)
        assign[v], assign[x] = k, a
        return assign, seqs
    if kind == JOINT:
        seqs[cp.res[v]] = _reinsert(seqs[cp.res[v]], v, pos=x)
    if k == a:
        seqs[k] = _reinsert(seqs[k], v, pos)
        return assign, seqs
    seqs[a] = [y for y in seqs[a] if y != v]
    L = list(seqs[k])
    L.insert(pos, v)
    seqs[k] = L
    assign = list(assign)
    assign[v] = k
    return assign, seqs


def critical_tabu(cp: Compiled, sol: Solution, deadline: float, lower_bound: float = 0.0,
                  rng: random.Random | None = None, top: int = 2, stall: int | None = None,
                  max_iters: int | None = None) -> Solution:
    """Tabu search on the makespan (no objective term); returns a Solution checked by
    graph.evaluate, never worse than `sol`."""
    rng = rng or random.Random(0)
    n, m = cp.n, cp.m
    prefs = cp.problem.preferences is not None
    assign, seqs = list(sol.assign), [list(s) for s in sol.seqs]
    T = network_times(cp, assign, seqs)
    if T is None:
        return sol
    best = (T.cmax, assign, seqs)
    tabu: dict[tuple[int, int, int], int] = {}
    stall = stall or max(200, 4 * n)
    it = since = 0
    while time.perf_counter() < deadline:
        if best[0] <= lower_bound + 1e-6 or (max_iters is not None and it >= max_iters):
            break
        it += 1
        since += 1
        cand = _mg_moves(cp, assign, seqs, T, rng)
        chosen = None
        tried = attempts = 0
        for est, _tb, kind, v, k, pos, x in cand:
            if tried >= top or attempts >= 4 * top:
                break
            is_tabu = any(tabu.get(key, -1) >= it for key in _arrivals(seqs, assign, kind, v, k, pos, x))
            if is_tabu and est >= best[0] - EPS:
                continue
            a2, s2 = apply_mg_move(cp, seqs, assign, kind, v, k, pos, x)
            if prefs and a2 is not assign and not pref_ok(cp, a2):
                continue
            attempts += 1
            T2 = network_times(cp, a2, s2)
            if T2 is None:  # a cycle, or a window or deadline broken
                continue
            if is_tabu and T2.cmax >= best[0] - EPS:
                continue
            tried += 1
            # lexicographic: makespan, then how many subtasks are critical (plateaus are common)
            c2, r2, q2 = T2.cmax, T2.r, T2.q
            key = (c2, sum(1 for i in range(n) if r2[i] + q2[i] >= c2 - EPS))
            if chosen is None or key < chosen[3]:
                chosen = (T2, a2, s2, key, kind, v, k, x)
            if c2 < T.cmax - EPS:
                break  # an improving move: no need to time the next one
        if chosen is None or since > stall:
            assign, seqs, T = _perturb(cp, best, rng, prefs)
            tabu.clear()
            since = 0
            continue
        T2, a2, s2, _key, kind, v, k, x = chosen
        # forbid putting the moved subtasks back where they came from
        tenure = it + rng.randint(8, 16) + len(cand) // 20
        for y in (v, x) if kind == SWAP else (v,):
            oldk = k if kind == REORDER else assign[y]
            L = seqs[oldk]
            i0 = L.index(y)
            tabu[(y, oldk, L[i0 - 1] if i0 > 0 else -1)] = tenure
        assign, seqs, T = a2, s2, T2
        if T.cmax < best[0] - EPS:
            best = (T.cmax, assign, seqs)
            since = 0
        if len(tabu) > 5000:
            tabu = {key: t for key, t in tabu.items() if t >= it}
    out = make_solution(cp, best[1], best[2])
    return out if out is not None and out.obj <= sol.obj + EPS else sol


def _arrivals(seqs, assign, kind, v, k, pos, x) -> tuple[tuple[int, int, int], ...]:
    """Tabu keys (subtask, order, predecessor) of the places a move puts subtasks in."""
    if kind == SWAP:
        a = assign[v]
        j = seqs[a].index(v)
        return ((v, k, seqs[k][pos - 1] if pos > 0 else -1), (x, a, seqs[a][j - 1] if j > 0 else -1))
    L = seqs[k]
    if k == assign[v] or kind == REORDER:
        L = [y for y in L if y != v]
    return ((v, k, L[pos - 1] if pos > 0 else -1),)


def _perturb(cp: Compiled, best, rng: random.Random, prefs: bool) -> tuple[list[int], list[list[int]], Times]:
    """Restart from the best with a few random feasible moves of critical subtasks."""
    assign, seqs = list(best[1]), [list(s) for s in best[2]]
    T = network_times(cp, assign, seqs)
    for _ in range(rng.randint(2, 5)):
        crit = [i for i in range(cp.n) if T.r[i] + T.q[i] >= T.cmax - EPS]
        v = rng.choice(crit)
        k = rng.choice(cp.cap[v] + ([cp.res[v]] if cp.res[v] >= 0 else []))
        L = [x for x in seqs[k] if x != v]
        kind = REORDER if k >= cp.m else INSERT
        a2, s2 = apply_mg_move(cp, seqs, assign, kind, v, k, rng.randint(0, len(L)), -1)
        if prefs and not pref_ok(cp, a2):
            continue
        T2 = network_times(cp, a2, s2)
        if T2 is not None:
            assign, seqs, T = a2, s2, T2
    return assign, seqs, T
