"""Exact branch and bound for small instances (a few members, up to ~20 subtasks).

Every schedule is the least solution of the temporal network fixed by an allocation and an order on
every member and unary resource (graph.evaluate). The search builds those orders by appending: a
node appends one subtask v, whose precedence predecessors are all placed, to the end of the order of
one capable member a (and of its resource), and propagates earliest start times over the committed
network (precedence, eq. 7; windows, eq. 8, whose backward edges may push placed subtasks later;
deadlines, eq. 9; committed orders, eqs. 10-13) by label correcting. A positive cycle (it must pass
through v) or a missed deadline prunes the node. Every set of orders is reachable by appending in
the order of final start times, so the search is complete; adjacent appends of independent subtasks
(different member, no shared resource, no precedence or window between them) commute and give the
same node, so only the order with the smaller index first is kept (partial-order reduction).

Lower bounds at a node (each valid for every completion):
  * every subtask: earliest start on its cheapest completion + the static tail after it;
  * every unary resource: when it is free + the remaining work on it + the least tail after it;
  * every set S of members: the subtasks only members of S can do must fit in S's remaining time,
    sum_{a in S} free_a + sum_i min_{a in S} C_i^a <= |S| z (a parallel-machine energy bound).
With integral data a node is pruned when its bound exceeds the incumbent minus one.
"""
from __future__ import annotations

import math
import time
from itertools import combinations

from .graph import EPS, evaluate
from .allocation import static_heads_tails
from .model import INF, Compiled


def small_enough(cp: Compiled) -> bool:
    return cp.n <= 24 and cp.m <= 4


def branch_and_bound(cp: Compiled, deadline: float, incumbent: float = INF, integral: bool = True,
                     lower_bound: float = -INF, cap=None):
    """Returns (assign, seqs, makespan, proven). assign/seqs None when no schedule better than
    `incumbent` was found; proven True when the search finished (the result, or the incumbent, is
    optimal)."""
    n, m = cp.n, cp.m
    nmach = cp.nmach
    dur = cp.dur
    cap = cp.cap if cap is None else cap
    res = cp.res
    mind = [min(dur[i][a] for a in cap[i]) for i in range(n)]
    dl = cp.deadline
    head, tail = static_heads_tails(cp, mind)
    post = [tail[i] - mind[i] for i in range(n)]
    psucc, ppred = cp.psucc, cp.ppred
    wout = cp.wout  # j -> [(i, -D)]: s_i >= s_j + p_j - D
    horizon = cp.horizon * 2
    step = 1.0 - 1e-6 if integral else 1e-9
    # dependence for partial-order reduction
    linked = [set() for _ in range(n)]
    for u, v, _c in cp.prec:
        linked[u].add(v); linked[v].add(u)
    for i, j, _d in cp.win:
        linked[i].add(j); linked[j].add(i)
    # member subsets with subtasks that only they can do
    subsets = []
    for k in range(1, m + 1):
        for S in combinations(range(m), k):
            Sset = set(S)
            tasks = [i for i in range(n) if set(cap[i]) <= Sset]
            if tasks:
                subsets.append((S, tasks, {i: min(dur[i][a] for a in cap[i]) for i in tasks}))
    subsets.sort(key=lambda x: len(x[0]))
    res_tasks = {r: [i for i in range(n) if res[i] == r] for r in range(m, nmach)}

    best = {"z": incumbent, "assign": None, "seqs": None}
    nodes = [0]
    timed_out = [False]

    s0 = [max(cp.release[i], head[i]) for i in range(n)]
    for i in range(n):
        if s0[i] + mind[i] > dl[i] + EPS:
            return None, None, None, True
    root_lb = max(s0[i] + tail[i] for i in range(n))
    if root_lb > incumbent - step:
        return None, None, None, True

    assign = [-1] * n
    p = [None] * n  # exact duration once placed
    nxt = [[-1, -1] for _ in range(n)]
    last = [-1] * nmach
    seqs = [[] for _ in range(nmach)]
    npred = [len(ppred[i]) for i in range(n)]

    def propagate(s, v):
        stack = [v]
        while stack:
            x = stack.pop()
            px = p[x]
            if px is None:
                fx = s[x] + mind[x]
                outs = [(y, fx + c) for y, c in psucc[x]]
            else:
                fx = s[x] + px
                outs = [(y, fx + c) for y, c in psucc[x]]
                outs += [(y, fx + c) for y, c in wout[x]]
                for y in nxt[x]:
                    if y >= 0:
                        outs.append((y, fx))
            for y, t in outs:
                if t > s[y] + EPS:
                    if y == v:
                        return False
                    s[y] = t
                    py = p[y] if p[y] is not None else mind[y]
                    if t + py > dl[y] + EPS or t > horizon:
                        return False
                    stack.append(y)
        return True

    def bound(s, placed_count):
        fin = [0.0] * nmach
        for k in range(nmach):
            x = last[k]
            if x >= 0:
                fin[k] = s[x] + p[x]
        lb = 0.0
        for i in range(n):
            if p[i] is not None:
                t = s[i] + p[i] + post[i]
            else:
                r = res[i]
                si = s[i]
                if r >= 0 and fin[r] > si:
                    si = fin[r]
                t = INF
                for a in cap[i]:
                    x = (fin[a] if fin[a] > si else si) + dur[i][a]
                    if x < t:
                        t = x
                t += post[i]
            if t > lb:
                lb = t
        for r, tasks in res_tasks.items():
            w = 0.0
            e = INF
            q = INF
            for i in tasks:
                if p[i] is None:
                    w += mind[i]
                    if s[i] < e:
                        e = s[i]
                    if post[i] < q:
                        q = post[i]
            if w > 0:
                t = max(fin[r], e) + w + q
                if t > lb:
                    lb = t
        for S, tasks, md in subsets:
            w = 0.0
            if len(S) == 1:
                e = INF
                q = INF
                for i in tasks:
                    if p[i] is None:
                        w += md[i]
                        if s[i] < e:
                            e = s[i]
                        if post[i] < q:
                            q = post[i]
                if w > 0:
                    f0 = fin[S[0]]
                    t = (f0 if f0 > e else e) + w + q
                    if t > lb:
                        lb = t
                continue
            for i in tasks:
                if p[i] is None:
                    w += md[i]
            if w > 0:
                t = (sum(fin[a] for a in S) + w) / len(S)
                if t > lb:
                    lb = t
        return lb

    def dfs(s, eligible, placed_count, prev):
        nodes[0] += 1
        if (nodes[0] & 255) == 0 and time.perf_counter() > deadline:
            timed_out[0] = True
        if timed_out[0]:
            return
        if placed_count == n:
            z = max(s[i] + p[i] for i in range(n))
            if z < best["z"] - step or best["assign"] is None and z <= best["z"] - step:
                best["z"] = z
                best["assign"] = assign[:]
                best["seqs"] = [list(q) for q in seqs]
            return
        fin = [s[last[k]] + p[last[k]] if last[k] >= 0 else 0.0 for k in range(nmach)]
        cands = []
        pu, pa = prev
        for v in eligible:
            r = res[v]
            base = s[v]
            if r >= 0 and fin[r] > base:
                base = fin[r]
            for a in cap[v]:
                if pu >= 0 and v < pu and a != pa and (r < 0 or r != res[pu]) and v not in linked[pu]:
                    continue  # commutes with the previous append: keep only the index-ordered one
                t = fin[a] if fin[a] > base else base
                cands.append((t, t + dur[v][a] + post[v], v, a))
        cands.sort(key=lambda c: (c[0], -post[c[2]], c[1]))
        for t, _f, v, a in cands:
            if t + dur[v][a] + post[v] > best["z"] - step:
                continue
            s2 = s[:]
            r = res[v]
            s2[v] = t
            p[v] = dur[v][a]
            assign[v] = a
            if s2[v] + p[v] > dl[v] + EPS:
                p[v] = None; assign[v] = -1
                continue
            saved = (last[a], last[r] if r >= 0 else -1)
            for slot, k in ((0, a), (1, r)):
                if k >= 0:
                    if last[k] >= 0:
                        nxt[last[k]][slot] = v
                    last[k] = v
                    seqs[k].append(v)
            ok = propagate(s2, v)
            if ok and bound(s2, placed_count + 1) <= best["z"] - step:
                el2 = [w for w in eligible if w != v]
                for w, _c in psucc[v]:
                    npred[w] -= 1
                    if npred[w] == 0:
                        el2.append(w)
                dfs(s2, el2, placed_count + 1, (v, a))
                for w, _c in psucc[v]:
                    npred[w] += 1
            for slot, k, prv in ((0, a, saved[0]), (1, r, saved[1])):
                if k >= 0:
                    seqs[k].pop()
                    last[k] = prv
                    if prv >= 0:
                        nxt[prv][slot] = -1
            p[v] = None
            assign[v] = -1
            if timed_out[0] or best["z"] <= lower_bound + 1e-9:
                return

    s = s0[:]
    for i in range(n):
        if not propagate(s, i):
            return None, None, None, True
    dfs(s, [i for i in range(n) if npred[i] == 0], 0, (-1, -1))
    if best["assign"] is None:
        return None, None, None, not timed_out[0]
    ev = evaluate(cp, best["assign"], best["seqs"])
    if not ev.ok:  # cannot happen: the search state is the least solution of the same network
        return None, None, None, False
    return best["assign"], best["seqs"], ev.makespan, not timed_out[0]


__all__ = ["branch_and_bound", "small_enough"]
