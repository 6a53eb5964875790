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

`allocation_branch_and_bound` (used by tercio.solve on small instances) searches allocations first:
a depth-first enumeration under energy bounds (per member subset, and an LP "offload" bound: what a
subset cannot hand to the other members within their capacity), a bound per complete allocation
(the preemptive one-machine bound with allocation-dependent heads and tails on every member and unary
resource, plus start conflicts: only one member can be first on each unary resource), and iterative
deepening on the makespan threshold; the allocations that survive are sequenced, best bound first, by
the search above with the allocation fixed. The start-conflict bound is what closes the fetch/build
problem of the papers (805 from loads alone, 825 proven).
"""
from __future__ import annotations

import math
import time
from itertools import combinations

from .graph import EPS, evaluate
from .allocation import static_heads_tails
from .model import INF, Compiled
from .sequencer import sequence


QUICK = 0.005  # seconds: first-sweep budget of the exact search per surviving allocation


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





# ---------------------------------------------------------------------------------------------
# Allocation-first branch and bound (small instances): enumerate allocations depth first under
# load / energy bounds, bound every complete allocation by one-machine relaxations with heads and
# tails, then sequence the surviving allocations, best bound first, with the exact search above.
def _jps(items) -> float:
    """max over subsets J of min_J r + sum_J p + min_J q: the preemptive one-machine bound (Carlier)
    for jobs (r, p, q) (head, duration, tail after)."""
    items.sort(key=lambda x: -x[2])
    best = 0.0
    for r0 in {x[0] for x in items}:
        c = 0.0
        for r, p, q in items:
            if r >= r0:
                c += p
                v = r0 + c + q
                if v > best:
                    best = v
    return best


def allocation_bound(cp: Compiled, assign: list[int], order: list[int] | None = None) -> float:
    """Lower bound on the makespan of every schedule with this allocation:
      * heads / tails along precedence with the allocated durations;
      * every member and every unary resource: the preemptive one-machine bound (_jps);
      * start conflicts: of the members that start on a unary resource r, only the first to use r
        can start before r is first free (free_r = min over r's subtasks of others: head + duration);
        a member not first anywhere has all its heads raised to the earliest time it can start."""
    from .model import precedence_order
    n, m = cp.n, cp.m
    if order is None:
        order = precedence_order(cp)
    dur = cp.dur
    p = [dur[i][assign[i]] for i in range(n)]
    head = list(cp.release)
    for u in order:
        hu = head[u] + p[u]
        for v, c in cp.psucc[u]:
            if hu + c > head[v]:
                head[v] = hu + c
    tail = [0.0] * n
    for u in reversed(order):
        t = 0.0
        for v, c in cp.psucc[u]:
            x = c + p[v] + tail[v]
            if x > t:
                t = x
        tail[u] = t
    res = cp.res
    items = [[] for _ in range(cp.nmach)]
    for i in range(n):
        it = (head[i], p[i], tail[i])
        items[assign[i]].append(it)
        if res[i] >= 0:
            items[res[i]].append(it)
    lb = 0.0
    for k in range(m, cp.nmach):
        if items[k]:
            lb = max(lb, _jps(items[k]))
    free_b = []
    for a in range(m):
        if not items[a]:
            free_b.append(0.0)
            continue
        free_b.append(_jps(list(items[a])))
    lb = max(lb, max(free_b))
    if cp.nmach == m:
        return lb
    # start conflicts
    delayed = list(free_b)
    can_first = [set() for _ in range(m)]
    for a in range(m):
        mine = [i for i in range(n) if assign[i] == a]
        if not mine:
            continue
        d = INF
        for i in mine:
            r = res[i]
            if r < 0:
                t = head[i]
            else:
                can_first[a].add(r)
                fr = INF
                for j in range(n):
                    if res[j] == r and assign[j] != a:
                        x = head[j] + p[j]
                        if x < fr:
                            fr = x
                t = head[i] if fr == INF else max(head[i], fr)
            if t < d:
                d = t
        if d > min(x[0] for x in items[a]) + EPS:
            delayed[a] = _jps([(max(r, d), q, t) for r, q, t in items[a]])
    # bottleneck matching: least T such that every member whose delayed bound exceeds T is first
    # on a distinct resource it uses
    cands = sorted({x for x in delayed + free_b if x >= lb})
    for T in cands:
        need = [a for a in range(m) if delayed[a] > T + EPS]
        if any(free_b[a] > T + EPS for a in need):
            continue
        if _matchable(need, can_first):
            return T
    return lb


def _offload_bound(offl, tasks, d, load, z, slack) -> float:
    """Largest lower bound on the makespan over the subsets S (see allocation_branch_and_bound)."""
    best = 0.0
    rest = tasks[d:]
    for S, out_, info in offl:
        capy = 0.0
        for b in out_:
            c = z - load[b] - slack[b]
            if c > 0:
                capy += c
        work = 0.0
        items = []
        for i in rest:
            wi, wo = info[i]
            if wi == INF:
                capy -= wo
                continue
            work += wi
            if wo < INF:
                items.append((wi / wo, wi, wo))
        if capy < -1e-9:
            return INF
        items.sort(reverse=True)
        for _r, wi, wo in items:
            if capy <= 0:
                break
            if wo <= capy:
                work -= wi
                capy -= wo
            else:
                work -= wi * capy / wo
                capy = 0.0
        v = (sum(load[a] for a in S) + work) / len(S)
        if v > best:
            best = v
    return best


def _matchable(need, can_first) -> bool:
    match: dict[int, int] = {}

    def aug(a, seen):
        for r in can_first[a]:
            if r in seen:
                continue
            seen.add(r)
            if r not in match or aug(match[r], seen):
                match[r] = a
                return True
        return False

    return all(aug(a, set()) for a in need)


def allocation_branch_and_bound(cp: Compiled, deadline: float, incumbent: float = INF,
                                integral: bool = True, lower_bound: float = -INF):
    """Exact search over (allocation, sequences) for small instances; same return as
    branch_and_bound: (assign, seqs, makespan, proven)."""
    from .model import precedence_order
    n, m = cp.n, cp.m
    dur, cap = cp.dur, cp.cap
    step = 1.0 - 1e-6 if integral else 1e-9
    order = precedence_order(cp)
    head, tail = static_heads_tails(cp)
    post = [tail[i] - cp.mind[i] for i in range(n)]
    tasks = sorted(range(n), key=lambda i: (len(cap[i]) > 1, -max(dur[i][a] for a in cap[i])))
    # exclusive energy: for each member subset S, the unassigned subtasks only S can do
    subsets = []
    for k in range(1, m + 1):
        for S in combinations(range(m), k):
            Sset = set(S)
            excl = [i for i in range(n) if set(cap[i]) <= Sset]
            md = {i: min(dur[i][a] for a in cap[i]) for i in excl}
            subsets.append((S, md))
    # offload bound: for a member subset S (not all members), the remaining subtasks cost S at least
    # mind_S(i) each unless the members outside S take them, within the outside members' aggregate
    # capacity sum_{b not in S} (T - load_b - slack_b), at their cheapest duration there: a
    # fractional knapsack (LP relaxation), ratios fixed per S.
    slack = [min((head[i] for i in range(n) if b in cap[i]), default=0.0)
             + min((post[i] for i in range(n) if b in cap[i]), default=0.0) for b in range(m)]
    offl = []
    for k in range(1, m):
        for S in combinations(range(m), k):
            Sset = set(S)
            out_ = [b for b in range(m) if b not in Sset]
            info = {}
            for i in range(n):
                ins = [dur[i][a] for a in cap[i] if a in Sset]
                outs = [dur[i][b] for b in cap[i] if b not in Sset]
                info[i] = (min(ins) if ins else INF, min(outs) if outs else INF)
            offl.append((S, out_, info))
    # remaining exclusive work per subset after position d of `tasks`
    rem = [[0.0] * len(subsets) for _ in range(n + 1)]
    for d in range(n - 1, -1, -1):
        i = tasks[d]
        for s_, (S, md) in enumerate(subsets):
            rem[d][s_] = rem[d + 1][s_] + md.get(i, 0.0)
    best = {"z": incumbent, "out": None}
    found = []
    assign = [-1] * n
    load = [0.0] * m
    hmin = [INF] * m
    pmin = [INF] * m
    cnt = [0]
    timed_out = [False]
    thr = [0.0]
    over = [INF]  # least bound above the threshold met in this pass (IDA*-style next threshold)

    abound: dict[tuple, float] = {}

    def cut(v):
        if v < over[0]:
            over[0] = v

    def dfs(d):
        cnt[0] += 1
        if (cnt[0] & 1023) == 0 and time.perf_counter() > deadline:
            timed_out[0] = True
        if timed_out[0]:
            return
        z = thr[0]
        if d == n:
            key = tuple(assign)
            b = abound.get(key)
            if b is None:  # complete allocations recur in every later pass: their bound is cached
                b = abound[key] = allocation_bound(cp, assign, order)
            if b <= z + 1e-9:
                found.append((b, assign[:]))
            else:
                cut(b)
            return
        for s_, (S, _md) in enumerate(subsets):
            r = rem[d][s_]
            if r > 0:
                v = (sum(load[a] for a in S) + r) / len(S)
                if v > z + 1e-9:
                    cut(v)
                    return
        if offl:
            v = _offload_bound(offl, tasks, d, load, z, slack)
            if v > z + 1e-9:
                cut(min(v, z + max(1.0, 0.005 * z)))  # the bound falls as T grows: a modest step
                return
        i = tasks[d]
        for a in sorted(cap[i], key=lambda a: load[a] + dur[i][a]):
            da = dur[i][a]
            h0, p0 = hmin[a], pmin[a]
            h1 = head[i] if head[i] < h0 else h0
            p1 = post[i] if post[i] < p0 else p0
            v = h1 + load[a] + da + p1
            if v > z + 1e-9:
                cut(v)
                continue
            load[a] += da
            hmin[a], pmin[a] = h1, p1
            assign[i] = a
            dfs(d + 1)
            load[a] -= da
            hmin[a], pmin[a] = h0, p0
            assign[i] = -1
            if timed_out[0]:
                return

    # iterative deepening on the makespan threshold T: a pass enumerates every allocation whose
    # bound is at most T and sequences it looking for a makespan <= T; a schedule found in a pass is
    # optimal (every allocation left out has a bound above T).
    T = max(lower_bound, max(head[i] + tail[i] for i in range(n)))
    if integral:
        T = math.ceil(T - 1e-6)
    while T <= best["z"] - step and not timed_out[0]:
        thr[0] = T
        found.clear()
        over[0] = INF
        dfs(0)
        if timed_out[0]:
            break
        found.sort(key=lambda x: x[0])
        target = T + 1.0 if integral else T * (1 + 1e-12) + 2e-9
        # two sweeps over the allocations that survive: first each gets a short exact search (a few
        # ms; when several allocations reach the threshold, one of them usually does so quickly),
        # then the ones whose search did not finish get the remaining time
        retry = []
        for sweep in (0, 1):
            todo = found if sweep == 0 else retry
            for b, al in todo:
                now = time.perf_counter()
                if now > deadline:
                    timed_out[0] = True
                    break
                if sweep == 0:
                    ev, seqs = sequence(cp, al)  # a quick heuristic order first: often at the bound
                    if ev is not None and ev.makespan <= min(best["z"] - step, target - step + 1e-9) + 1e-9:
                        best["z"] = ev.makespan
                        best["out"] = (al, seqs, ev.makespan)
                        target = ev.makespan + (0.0 if integral else 2e-9)
                        if ev.makespan <= max(lower_bound, b) + 1e-9:
                            break
                dl = min(deadline, now + QUICK) if sweep == 0 else deadline
                a2, s2, z2, pr = branch_and_bound(cp, dl, incumbent=min(best["z"], target),
                                                  integral=integral, lower_bound=max(lower_bound, b),
                                                  cap=[[a] for a in al])
                if a2 is not None:
                    target = z2 + (0.0 if integral else 2e-9)
                    if z2 < best["z"]:
                        best["z"] = z2
                        best["out"] = (a2, s2, z2)
                if not pr:
                    if sweep == 0 and time.perf_counter() <= deadline:
                        retry.append((b, al))
                    else:
                        timed_out[0] = True
                        break
                if best["out"] is not None and best["z"] <= max(lower_bound, b) + 1e-9:
                    break
            if timed_out[0] or (best["out"] is not None and best["z"] <= T + 1e-9 and
                                best["z"] <= max(lower_bound, min((x[0] for x in retry), default=INF)) + 1e-9):
                break
        if timed_out[0] or (best["out"] is not None and best["z"] <= T + 1e-9):
            break
        nt = over[0]
        if nt == INF:  # no allocation has a bound above T: every one was tried, none does better
            break
        if integral:
            nt = math.ceil(nt - 1e-6)
            nt = max(nt, T + max(1, math.ceil(0.004 * T)))
        else:
            nt = max(nt, T + 0.004 * max(1.0, abs(T)))
        T = nt
    out = best["out"]
    if out is None:
        return None, None, None, not timed_out[0]
    return out[0], out[1], out[2], not timed_out[0]


__all__ = ["branch_and_bound", "small_enough", "allocation_branch_and_bound", "allocation_bound"]
