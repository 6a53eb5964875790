"""Improvement of a complete schedule with an objective term (eqs. 15, 18-19; the makespan case
has critical_tabu.py): tabu search with reassignment (the allocation and the orders re-optimised
together), and large-neighbourhood kicks when it stalls.

Moves take one critical subtask v out of its member's (or resource's) order and insert it at
another position, on the same member or on any other member allowed to do it. Moves are ranked by
the length of the longest path through v after the move (estimated from heads and tails), the best
few are evaluated exactly on the temporal network (windows, deadlines and cycles checked), and the
best non-tabu one is taken even if it is worse (tabu search). After `stall` iterations without a new
best, the search restarts from the best schedule with a kick: a random segment of one member's
order is removed and its subtasks re-inserted greedily (ruin and recreate).
"""
from __future__ import annotations

import random
import time

from .graph import EPS, evaluate, objective, pref_ok, tails
from .model import Compiled


class Solution:
    __slots__ = ("assign", "seqs", "ev", "obj")

    def __init__(self, assign, seqs, ev, obj) -> None:
        self.assign, self.seqs, self.ev, self.obj = assign, seqs, ev, obj


def make_solution(cp: Compiled, assign, seqs) -> Solution | None:
    ev = evaluate(cp, assign, seqs)
    if not ev.ok:
        return None
    return Solution(assign, seqs, ev, objective(cp, assign, ev.makespan))


def apply_move(cp: Compiled, sol: Solution, v: int, k: int, pos: int,
               rpos: int = -1) -> tuple[list[int], list[list[int]]]:
    m = cp.m
    seqs = list(sol.seqs)
    assign = sol.assign
    if rpos >= 0:  # joint move: also re-insert v in its resource's order
        r = cp.res[v]
        L = [x for x in seqs[r] if x != v]
        L.insert(rpos, v)
        seqs[r] = L
    if k < m:
        old = assign[v]
        seqs[old] = [x for x in seqs[old] if x != v]
        L = seqs[k] if k != old else seqs[old]
        L = list(L) if k != old else L
        L.insert(pos, v)
        seqs[k] = L
        if k != old:
            assign = list(assign)
            assign[v] = k
    else:
        L = [x for x in seqs[k] if x != v]
        L.insert(pos, v)
        seqs[k] = L
    return assign, seqs


def neighbours(cp: Compiled, sol: Solution, rng: random.Random, max_pos: int = 1000, everything: bool = False,
               joint: bool = True) -> list[tuple]:
    small = everything
    """Yield (estimate, v, machine, pos) for critical subtasks."""
    ev = sol.ev
    r, p = ev.start, ev.dur
    q = tails(cp, ev)
    cmax = ev.makespan
    m = cp.m
    mpred, msucc, rpred, rsucc = ev.mpred, ev.msucc, ev.rpred, ev.rsucc
    dur = cp.dur
    release = cp.release
    out = []
    crit = list(range(cp.n)) if everything else [i for i in range(cp.n) if r[i] + q[i] >= cmax - EPS]
    for v in crit:
        pre = release[v]
        for u, c in cp.ppred[v]:
            x = r[u] + p[u] + c
            if x > pre:
                pre = x
        suc = 0.0
        for y, c in cp.psucc[v]:
            x = q[y] + c
            if x > suc:
                suc = x
        cur = sol.assign[v]
        targets = [(k, True) for k in cp.cap[v]]
        if cp.res[v] >= 0:
            targets.append((cp.res[v], False))
        for k, is_member in targets:
            if is_member:
                u2, w2 = rpred[v], rsucc[v]  # the other order v sits in
            else:
                u2, w2 = mpred[v], msucc[v]
            rin = pre if u2 < 0 else max(pre, r[u2] + p[u2])
            qout = suc if w2 < 0 else max(suc, q[w2])
            pv = dur[v][k] if is_member else p[v]
            L = sol.seqs[k]
            same = (k == cur) if is_member else True
            if same:
                idx = L.index(v)
                L = L[:idx] + L[idx + 1:]
            else:
                idx = -1
            nL = len(L)
            # positions near where v's head would fit
            lo, hi = 0, nL
            if nL > max_pos:
                c0 = 0
                while c0 < nL and r[L[c0]] < r[v]:
                    c0 += 1
                lo, hi = max(0, c0 - max_pos // 2), min(nL, c0 + max_pos // 2)
            for pos in range(lo, hi + 1):
                if same and pos == idx:
                    continue
                a = rin
                if pos > 0:
                    u = L[pos - 1]
                    x = r[u] + p[u]
                    if x > a:
                        a = x
                b = qout
                if pos < nL:
                    w = L[pos]
                    if q[w] > b:
                        b = q[w]
                out.append((a + pv + b, rng.random(), v, k, pos, -1))
                if is_member and joint and cp.res[v] >= 0:
                    # joint move: v's resource order follows its new start estimate
                    R = [x for x in sol.seqs[cp.res[v]] if x != v]
                    rp = 0
                    while rp < len(R) and r[R[rp]] < a:
                        rp += 1
                    for rp2 in ((rp - 1, rp, rp + 1) if small else (rp,)):
                        if 0 <= rp2 <= len(R):
                            out.append((a + pv + b + 1e-7, rng.random(), v, k, pos, rp2))
    out.sort()
    return out


def tabu_search(cp: Compiled, sol: Solution, deadline: float, lower_bound: float = 0.0,
                rng: random.Random | None = None, top: int = 4, stall: int | None = None,
                max_iters: int | None = None, info: dict | None = None) -> Solution:
    """``info``: "iterations" and "seconds" are added to it."""
    t0 = time.perf_counter()
    best = _tabu_search(cp, sol, deadline, lower_bound, rng, top, stall, max_iters, info)
    if info is not None:
        info["seconds"] = info.get("seconds", 0.0) + time.perf_counter() - t0
    return best


def _tabu_search(cp, sol, deadline, lower_bound, rng, top, stall, max_iters, info) -> Solution:
    rng = rng or random.Random(0)
    best = cur = sol
    tabu: dict[tuple[int, int, int], int] = {}
    it = 0
    since = 0
    n = cp.n
    stall = stall or max(60, 3 * n)
    small = n <= 40
    if small:
        top = 12  # small problems: the whole neighbourhood is ranked, the best 12 evaluated exactly
    while time.perf_counter() < deadline:
        if best.obj <= lower_bound + 1e-6:
            break
        if max_iters is not None and it >= max_iters:
            break
        it += 1
        since += 1
        cand = neighbours(cp, cur, rng, everything=small)
        chosen = None
        tried = 0
        for est, _, v, k, pos, rpos in cand:
            if tried >= top:
                break
            assign, seqs = apply_move(cp, cur, v, k, pos, rpos)
            if assign is not cur.assign and not pref_ok(cp, assign):
                continue
            L = seqs[k]
            prev = L[pos - 1] if pos > 0 else -1
            is_tabu = tabu.get((v, k, prev), -1) >= it
            tried += 1
            new = make_solution(cp, assign, seqs)
            if new is None:
                continue
            if is_tabu and new.obj >= best.obj - EPS:
                continue
            if chosen is None or new.obj < chosen[0].obj - EPS:
                chosen = (new, v, k)
        if chosen is None:
            cur = kick(cp, best, rng) or best
            since = 0
            continue
        new, v, k = chosen
        # forbid putting v back where it came from
        oldk = cur.assign[v] if k < cp.m else k
        oldL = cur.seqs[oldk]
        i0 = oldL.index(v)
        tabu[(v, oldk, oldL[i0 - 1] if i0 > 0 else -1)] = it + rng.randint(6, 14)
        cur = new
        if cur.obj < best.obj - EPS:
            best = cur
            since = 0
        elif since > stall:
            cur = kick(cp, best, rng) or best
            since = 0
        if len(tabu) > 5000:
            tabu = {key: t for key, t in tabu.items() if t >= it}
    if info is not None:
        info["iterations"] = info.get("iterations", 0) + it
    return best


def kick(cp: Compiled, sol: Solution, rng: random.Random, size: int | None = None) -> Solution | None:
    """Ruin and recreate: remove a random segment of subtasks and re-insert each at the member and
    position with the best exact makespan among a few sampled positions."""
    n = cp.n
    size = size or max(2, min(8, n // 10))
    k0 = rng.randrange(cp.m)
    L = sol.seqs[k0]
    if len(L) < 2:
        return None
    a = rng.randrange(len(L))
    seg = L[a:a + size]
    cur = sol
    for v in seg:
        best = None
        options = []
        for k in cp.cap[v]:
            M = len(cur.seqs[k])
            poss = list(range(M + 1))
            rng.shuffle(poss)
            for pos in poss[:4]:
                options.append((k, pos))
        rng.shuffle(options)
        for k, pos in options[:6]:
            if k == cur.assign[v]:
                pos = min(pos, len(cur.seqs[k]) - 1)
            assign, seqs = apply_move(cp, cur, v, k, pos)
            if not pref_ok(cp, assign):
                continue
            new = make_solution(cp, assign, seqs)
            if new is not None and (best is None or new.obj < best.obj):
                best = new
        if best is not None:
            cur = best
    return cur
