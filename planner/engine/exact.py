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

Lower bounds at a node (each valid for every completion), with the heads of the unplaced subtasks
raised to when their resource (and their member, when the allocation fixes it) is free and passed
along precedence:
  * every subtask: its earliest finish on its cheapest member + the static tail after it;
  * every member and unary resource: the preemptive one-machine bound (_jps) on what remains on it;
  * every set S of members: the subtasks only members of S can do must fit in S's remaining time,
    sum_{a in S} free_a + sum_i min_{a in S} C_i^a <= |S| z (a parallel-machine energy bound).
With integral data a node is pruned when its bound exceeds the incumbent minus one.

`allocation_branch_and_bound` (used by tercio.solve on small instances) searches allocations first
(eq. 4: each subtask to one member), depth first under bounds on partial allocations, in iterative
deepening passes on the makespan threshold with a stored frontier; an allocation within the
threshold is sequenced at once (a disjunctive propagation test, the fast sequencer, then the search
above with the allocation fixed). Partial allocations are bounded case by case over which members
end up idle and which start late: of the members with work, only as many as can be first on
distinct unary resources start before another member has used one (start conflicts, eqs. 10-13).
In each case: a counting bound (each member can take at most as many of the remaining subtasks as
its shortest ones fit in its time left), each remaining subtask must fit on some member, and an
offload bound (what a member subset cannot hand to the others within their time: fractional
knapsacks, eq. 14 relaxed). Complete allocations get the one-machine bounds with allocation-
dependent heads and tails plus start conflicts (allocation_bound). On the fetch/build problem of the
papers, loads alone give 805; the start conflicts and the counting bound prove 825.
"""
from __future__ import annotations

import heapq
import math
import time
from bisect import bisect_right
from itertools import accumulate, combinations, count

from .graph import EPS, evaluate
from .allocation import static_heads_tails
from .model import INF, Compiled, precedence_order
from .sequencer import sequence


QUICK = 0.005  # seconds: first budget of the exact search for an allocation within a pass's threshold
PROBES = 4  # allocations cut with the least bounds that are probed after a pass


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
    topo = precedence_order(cp)
    machines = [(S[0], tasks, md) for S, tasks, md in subsets if len(S) == 1]
    machines += [(r, tasks, {i: mind[i] for i in tasks}) for r, tasks in res_tasks.items() if tasks]
    # member sets: only when some subtask has a choice of member (else the one-machine bounds of
    # the members dominate their energy bound)
    groups = [x for x in subsets if len(x[0]) > 1] if any(len(c) > 1 for c in cap) else []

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
        # heads of the unplaced subtasks: an unplaced subtask comes after everything placed on its
        # resource and on the member doing it, and after its (unplaced) predecessors' earliest finish
        h = s[:]
        lb = 0.0
        for i in topo:
            if p[i] is not None:
                t = s[i] + p[i] + post[i]
            else:
                hi = h[i]
                r = res[i]
                if r >= 0 and fin[r] > hi:
                    hi = fin[r]
                if len(cap[i]) == 1 and fin[cap[i][0]] > hi:  # its member is known
                    hi = fin[cap[i][0]]
                c = INF  # earliest finish
                for a in cap[i]:
                    x = (fin[a] if fin[a] > hi else hi) + dur[i][a]
                    if x < c:
                        c = x
                h[i] = hi
                for j, lag in psucc[i]:
                    if c + lag > h[j]:
                        h[j] = c + lag
                t = c + post[i]
            if t > lb:
                lb = t
        # every member and resource: the one-machine bound (_jps) on what remains on it
        for k, tasks, md in machines:
            f0 = fin[k]
            items = [(h[i] if h[i] > f0 else f0, md[i], post[i]) for i in tasks if p[i] is None]
            if items:
                t = _jps(items)
                if t > lb:
                    lb = t
        for S, tasks, md in groups:
            w = 0.0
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
# bounds on partial allocations, bound every complete allocation by one-machine relaxations with
# heads and tails, and sequence those within the threshold with the exact search above.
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
    cands = sorted({lb} | {x for x in delayed if x > lb})
    for T in cands:
        need = [a for a in range(m) if delayed[a] > T + EPS]
        if any(free_b[a] > T + EPS for a in need):
            continue
        if _matchable(need, can_first):
            return T
    return lb


def _knapsack_lp(items, capy: float) -> float:
    """Fractional knapsack: most work w that fits in capacity capy at costs c, items (w, c) sorted
    best ratio first; an item larger than the whole capacity cannot be taken at all."""
    saved = 0.0
    left = capy
    for wi, wo in items:
        if left <= 0:
            break
        if wo > capy + EPS:
            continue
        if wo <= left + EPS:
            saved += wi
            left -= wo
        else:
            saved += wi * left / wo
            break
    return saved


def _offload_bound(offl, d, load, z, slack, late, only: int | None = None) -> tuple[float, int]:
    """The offload bound (see allocation_branch_and_bound) at makespan threshold z: the first subset
    S whose bound exceeds z, as (bound, index of S), else (largest bound, -1); `only`: that subset
    alone. `late` = (start delay per member, capacity lost per member) of the members assumed to
    start late (start conflicts) or left idle."""
    delay, lost = late[0], late[1]
    best = 0.0
    for k in range(len(offl)) if only is None else (only,):
        S, out_, forced, work0, items, own = offl[k]
        caps = []
        capy = -forced[d]
        for b in out_:
            c = z - load[b] - slack[b] - lost[b]
            caps.append(c)
            if c > 0:
                capy += c
        if capy < -1e-9:
            return INF, k
        # work the outside members can take off S: at most what their pooled capacity holds at
        # the cheapest outside durations, and at most the sum over them of what each one's own
        # capacity holds at its own durations
        saved = _knapsack_lp(items[d], capy)
        if len(out_) > 1:
            sep = 0.0
            for c, it in zip(caps, own):
                if c > 0:
                    sep += _knapsack_lp(it[d], c)
            if sep < saved:
                saved = sep
        v = work0[d] - saved
        for a in S:
            v += load[a] + delay[a]
        v /= len(S)
        if v > z + 1e-9:
            return v, k
        if v > best:
            best = v
    return best, -1


def _offload_room(offl, k, d, load, slack, late) -> float:
    """The least threshold t at which the members outside subset k have room, in total, for the
    work only they can do: sum over them of (t - load - slack - lost capacity)+ >= that work."""
    _S, out_, forced, _w, _i, _o = offl[k]
    need = forced[d]
    if need <= 0:
        return -INF
    bases = sorted(load[b] + slack[b] + late[1][b] for b in out_ if late[1][b] < INF)
    t = INF
    for j in range(len(bases)):  # the members whose base is below t: (need + their bases) / count
        t = (need + sum(bases[:j + 1])) / (j + 1)
        if j + 1 == len(bases) or t <= bases[j + 1]:
            break
    return t


def _kth_step(room, k: int) -> float:
    """The k-th smallest of base + s over the members' (base, running sums s ascending, count of
    them within the current z): the least z at which the members can take k subtasks together
    (counting bound of allocation_branch_and_bound)."""
    pos = [c for _b, _s, c in room]
    v = INF
    for _ in range(k - sum(pos)):
        v, j = INF, -1
        for q, (base, s, _c) in enumerate(room):
            if pos[q] < len(s) and base + s[pos[q]] < v:
                v, j = base + s[pos[q]], q
        if j < 0:
            return INF
        pos[j] += 1
    return v


def _start_delays(cp: Compiled, head: list[float]):
    """Start conflicts on unary resources, before any allocation: a member that is not the first to
    use any resource cannot start before `delay[a]`: its first subtask i either uses no resource
    (start >= head_i) or a resource r that another member used first (start >= free_r, the earliest
    any other member finishes another subtask on r). `first_on[a]`: the resources a may be first on."""
    n, m, res = cp.n, cp.m, cp.res
    delay, first_on = [], []
    for a in range(m):
        e, on = INF, set()
        for i in range(n):
            if a not in cp.cap[i]:
                continue
            r = res[i]
            t = head[i]
            if r >= 0:
                on.add(r)
                fr = min((head[j] + cp.dur[j][b] for j in range(n) if res[j] == r and j != i
                          for b in cp.cap[j] if b != a), default=INF)
                if fr < INF and fr > t:
                    t = fr
            e = min(e, t)
        delay.append(0.0 if e == INF else e)
        first_on.append(on)
    return delay, first_on


def _late_options(m: int, first_on, delay, minhead):
    """For every set A of members already given work (bit mask), the cases a completion can be in:
    the members that end up with work, A' >= A, and a minimal set L of them that must start late
    (the complement of a largest subset of A' that can be first on distinct resources). Each case
    as (start delay per member, capacity lost per member, member idle, the members of L): delay
    and lost capacity are zero outside L; an idle member (outside A') has no capacity."""
    out = []
    for mask in range(1 << m):
        opts = []
        for full in range(1, 1 << m):
            if full & mask != mask:
                continue
            act = [a for a in range(m) if full >> a & 1]
            early = [set(U) for k in range(len(act), -1, -1) for U in combinations(act, k)
                     if _matchable(list(U), first_on)]
            early = [U for U in early if not any(U < V for V in early)]
            opts += [(frozenset(a for a in act if a not in U), frozenset(range(m)) - set(act)) for U in early]
        # a case with more late and more idle members than another bounds no lower: dropped
        opts = [(L, I) for L, I in opts if not any(L2 <= L and I2 <= I and (L2, I2) != (L, I)
                                                   for L2, I2 in opts)]
        out.append([([delay[a] if a in L else 0.0 for a in range(m)],
                     [INF if a in I else max(0.0, delay[a] - minhead[a]) if a in L else 0.0
                      for a in range(m)],
                     [a in I for a in range(m)], sorted(L)) for L, I in opts])
    return out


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


def _edge_finding(M, est, lct, p) -> bool | None:
    """One sweep of edge finding on a unary machine doing subtasks M (earliest starts `est`, latest
    finishes `lct`, durations p): for every set Om of M's subtasks due by some L, if a subtask i due
    later cannot be done inside [min est over Om and i, L] together with Om, i ends last, so it starts
    after Om can be done: est_i >= ECT(Om) = max over Om' in Om of min est(Om') + p(Om'). None on
    overload (Om itself does not fit), else whether an est moved."""
    byl = sorted(M, key=lambda j: lct[j])
    moved = False
    om: list[int] = []
    for k, j in enumerate(byl):
        om.append(j)
        L = lct[j]
        if k + 1 < len(byl) and lct[byl[k + 1]] <= L:
            continue
        ect = -INF
        work = 0.0
        e_min = INF
        for x in sorted(om, key=lambda x: -est[x]):
            work += p[x]
            if est[x] + work > ect:
                ect = est[x] + work
            e_min = est[x]
        if ect > L + EPS:
            return None
        for i in byl[k + 1:]:
            if (e_min if e_min < est[i] else est[i]) + work + p[i] > L + EPS and est[i] < ect - EPS:
                est[i] = ect
                moved = True
    return moved


def disjunctive_feasible(cp: Compiled, assign: list[int], T: float, order: list[int]) -> bool:
    """Necessary condition for a schedule of makespan <= T with this allocation: earliest starts and
    latest finishes (release, deadlines, T) propagated to a fixpoint over precedence (eq. 7),
    windows (eq. 8) and edge finding on every member and unary resource (eqs. 10-13), in both time
    directions. False proves that no such schedule exists."""
    n = cp.n
    p = [cp.dur[i][assign[i]] for i in range(n)]
    est = list(cp.release)
    lct = [min(T, d) for d in cp.deadline]
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(assign[i], []).append(i)
        if cp.res[i] >= 0:
            groups.setdefault(cp.res[i], []).append(i)
    machines = [M for M in groups.values() if len(M) > 1]
    for _round in range(4 * n):
        moved = False
        for u in order:
            for v, c in cp.psucc[u]:
                if est[u] + p[u] + c > est[v] + EPS:
                    est[v] = est[u] + p[u] + c
                    moved = True
        for u in reversed(order):
            for v, c in cp.psucc[u]:
                if lct[v] - p[v] - c < lct[u] - EPS:
                    lct[u] = lct[v] - p[v] - c
                    moved = True
        for i, j, D in cp.win:  # f_j - s_i <= D
            if est[j] + p[j] - D > est[i] + EPS:
                est[i] = est[j] + p[j] - D
                moved = True
            if lct[i] - p[i] + D < lct[j] - EPS:
                lct[j] = lct[i] - p[i] + D
                moved = True
        if any(est[i] + p[i] > lct[i] + EPS for i in range(n)):
            return False
        for M in machines:
            a = _edge_finding(M, est, lct, p)
            mirror_e = [-x for x in lct]  # the same rule backwards in time: latest finishes
            mirror_l = [-x for x in est]
            b = _edge_finding(M, mirror_e, mirror_l, p)
            if a is None or b is None:
                return False
            if b:
                for i in M:
                    lct[i] = -mirror_e[i]
            moved = moved or a or b
        if not moved:
            return True
    return True


def allocation_branch_and_bound(cp: Compiled, deadline: float, incumbent: float = INF,
                                integral: bool = True, lower_bound: float = -INF):
    """Exact search over (allocation, sequences) for small instances; same return as
    branch_and_bound: (assign, seqs, makespan, proven)."""
    n, m = cp.n, cp.m
    dur, cap = cp.dur, cp.cap
    step = 1.0 - 1e-6 if integral else 1e-9
    tol = 0.0 if integral else 1e-9  # a makespan this far above a goal (rounding) still meets it
    order = precedence_order(cp)
    head, tail = static_heads_tails(cp)
    post = [tail[i] - cp.mind[i] for i in range(n)]
    tasks = sorted(range(n), key=lambda i: (len(cap[i]) > 1, -max(dur[i][a] for a in cap[i])))
    # offload bound: for a member subset S (not all members), the remaining subtasks cost S at least
    # mind_S(i) each unless the members outside S take them, within the outside members' time
    # T - load_b - slack_b (slack_b: least head and least tail of what b can do): a fractional
    # knapsack (LP relaxation) over their pooled time at their cheapest durations, and one per
    # outside member at its own durations; ratios fixed per S.
    minhead = [min((head[i] for i in range(n) if b in cap[i]), default=0.0) for b in range(m)]
    slack = [minhead[b] + min((post[i] for i in range(n) if b in cap[i]), default=0.0) for b in range(m)]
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
            # per depth d, over the subtasks tasks[d:]: the work only outside members can do, the
            # work S would do alone, and the items the outside may take, best ratio first
            forced, work0, items = [], [], []
            own = [[] for _ in out_]  # per outside member b: the items at b's own durations
            for d in range(n + 1):
                left = [(info[i], i) for i in tasks[d:]]
                forced.append(sum(wo for (wi, wo), _i in left if wi == INF))
                work0.append(sum(wi for (wi, _wo), _i in left if wi < INF))
                items.append(sorted(((wi, wo) for (wi, wo), _i in left if wi < INF and wo < INF),
                                    key=lambda x: -x[0] / x[1]))
                for q, b in enumerate(out_):
                    own[q].append(sorted(((wi, dur[i][b]) for (wi, _wo), i in left
                                          if wi < INF and b in cap[i]), key=lambda x: -x[0] / x[1]))
            offl.append((S, out_, forced, work0, items, own))
    # start conflicts (see allocation_bound): of the members doing any work, only as many as can be
    # first on distinct unary resources start early; the others start no earlier than delay[a]
    delay, first_on = _start_delays(cp, head)
    late_opts = _late_options(m, first_on, delay, minhead)
    # per member and depth d, over the subtasks tasks[d:] it can do: the running sums of their
    # durations, shortest first, and their least head and least tail after
    sizes, hrest, prest = [], [], []
    for a in range(m):
        mine = [[i for i in tasks[d:] if a in cap[i]] for d in range(n + 1)]
        sizes.append([list(accumulate(sorted(dur[i][a] for i in t))) for t in mine])
        hrest.append([min((head[i] for i in t), default=INF) for t in mine])
        prest.append([min((post[i] for i in t), default=INF) for t in mine])
    # per depth d: the subtasks tasks[d:] as (head, tail after, [(member, duration)])
    rest = [[(head[i], post[i], [(a, dur[i][a]) for a in cap[i]]) for i in tasks[d:]] for d in range(n + 1)]
    best = {"z": incumbent, "out": None}
    found = []
    assign = [-1] * n
    load = [0.0] * m
    hmin = [INF] * m
    pmin = [INF] * m
    cnt = [0]
    timed_out = [False]
    thr = [0.0]
    path: list[int] = []  # the members given tasks[0], tasks[1], ... at the current node

    abound: dict[tuple, float] = {}
    viable: dict[tuple, bool] = {}
    horizon = 2 * cp.horizon  # the exact search finds no schedule beyond it

    def above(z):
        """The least makespan above z (the next integer with integral data)."""
        return math.floor(z + 1e-6) + 1.0 if integral else z + 2e-9

    def cut(v, prefix):
        """The node `prefix` is cut with bound v: it joins the frontier that later passes resume.
        With integral data no schedule is shorter than v rounded up."""
        if integral:
            v = math.ceil(v - 1e-6)
        heapq.heappush(frontier, (v, next(tick), prefix))
        if len(prefix) == n:
            heapq.heappush(leaves, (v, prefix))

    def late_bound(d, z, late):
        """A bound above z on every completion of the partial allocation (d subtasks allocated) in
        case `late` (members starting late, members left idle), or -INF when none exceeds z."""
        dl, _lost, idle, _late = late
        # counting: member a can take at most as many remaining subtasks as its shortest ones that
        # fit in its time left (z less its work, earliest start and least tail); together the
        # members must be able to take them all. Threshold: the (n-d)-th smallest z at which the
        # count of some member grows.
        room = []
        total = 0
        for a in range(m):
            if idle[a] or not sizes[a][d]:
                continue
            hl = hmin[a] if hmin[a] < hrest[a][d] else hrest[a][d]
            if dl[a] > hl:
                hl = dl[a]
            base = hl + load[a] + (pmin[a] if pmin[a] < prest[a][d] else prest[a][d])
            c = bisect_right(sizes[a][d], z + 1e-9 - base)
            room.append((base, sizes[a][d], c))
            total += c
        if total < n - d:
            return _kth_step(room, n - d)
        # every remaining subtask must fit on some member that can do it
        for hi, pi, opts in rest[d]:
            w = INF
            for a, da in opts:
                if idle[a]:
                    continue
                h = hmin[a] if hmin[a] < hi else hi
                if dl[a] > h:
                    h = dl[a]
                v = h + load[a] + da + (pmin[a] if pmin[a] < pi else pi)
                if v < w:
                    w = v
            if w > z + 1e-9:
                return w
        if offl:
            v, k = _offload_bound(offl, d, load, z, slack, late)
            if v > z + 1e-9:
                # the least threshold t that subset k allows: its bound v(t) falls as t grows, so
                # that t lies in (z, v(z)]; bisection closes in on it from below (every t with
                # v(t) > t is ruled out)
                lo, hi = z, v
                if v == INF:  # the outside members have no room at z for what only they can do
                    lo = _offload_room(offl, k, d, load, slack, late)
                    if lo == INF:
                        return INF
                    hi = _offload_bound(offl, d, load, lo, slack, late, only=k)[0]
                    if hi <= lo + 1e-9:  # subset k allows the threshold where the room appears
                        return math.ceil(lo - 1e-6) if integral else lo
                for _ in range(8):
                    if hi - lo <= (1.0 if integral else 1e-6 * (1.0 + abs(hi))):
                        break
                    t = (lo + hi) / 2
                    if _offload_bound(offl, d, load, t, slack, late, only=k)[0] > t + 1e-9:
                        lo = t
                    else:
                        hi = t
                return above(lo)
        return -INF

    def node_bound(d, z):
        """-INF when the node may hold an allocation with bound <= z, else a bound above z: the
        least over the cases of late and idle members (_late_options)."""
        low = INF
        cases = []
        mask = 0
        for a in range(m):
            if load[a] > 0:
                mask |= 1 << a
        for late in late_opts[mask]:
            dl = late[0]
            v = -INF  # a member starting late: its work so far after its delayed start
            for a in late[3]:
                if load[a] > 0:
                    x = (dl[a] if dl[a] > hmin[a] else hmin[a]) + load[a] + pmin[a]
                    if x > v:
                        v = x
            if v > z + 1e-9:
                if v < low:
                    low = v
            else:
                cases.append((v, late))
        if cases and d == n:
            return -INF
        cases.sort(key=lambda c: c[0])  # the case with the most room first: the likeliest to hold
        for _v, late in cases:
            v = late_bound(d, z, late)
            if v == -INF:
                return v
            if v < low:
                low = v
        return low

    def dfs(d):
        cnt[0] += 1
        if (cnt[0] & 1023) == 0 and time.perf_counter() > deadline:
            timed_out[0] = True
        if timed_out[0] or halt[0]:
            return
        z = thr[0]
        v = node_bound(d, z)
        if v > z + 1e-9:
            cut(v, tuple(path))
            return
        if d == n:
            key = tuple(assign)
            b = abound.get(key)
            if b is None:  # complete allocations recur in every later pass: their bound is cached
                b = abound[key] = allocation_bound(cp, assign, order)
            if b > z + 1e-9:
                cut(b, tuple(path))
                return
            if not settle(b, assign[:], QUICK):
                found.append((b, assign[:]))  # not settled in the short search: retried after the pass
            return
        i = tasks[d]
        for a in sorted(cap[i], key=lambda a: load[a] + dur[i][a]):
            da = dur[i][a]
            h0, p0 = hmin[a], pmin[a]
            h1 = head[i] if head[i] < h0 else h0
            p1 = post[i] if post[i] < p0 else p0
            v = h1 + load[a] + da + p1
            if v > z + 1e-9:
                cut(v, tuple(path) + (a,))
                continue
            load[a] += da
            hmin[a], pmin[a] = h1, p1
            assign[i] = a
            path.append(a)
            dfs(d + 1)
            path.pop()
            load[a] -= da
            hmin[a], pmin[a] = h0, p0
            assign[i] = -1
            if timed_out[0] or halt[0]:
                return

    def restore(prefix):
        """The search state of the node that allocates tasks[k] to prefix[k], k < len(prefix)."""
        for a in range(m):
            load[a], hmin[a], pmin[a] = 0.0, INF, INF
        for i in range(n):
            assign[i] = -1
        path[:] = prefix
        for i, a in zip(tasks, prefix):
            assign[i] = a
            load[a] += dur[i][a]
            hmin[a] = min(hmin[a], head[i])
            pmin[a] = min(pmin[a], post[i])

    def settle(b, al, budget, goal=None, requeue=True):
        """Sequences allocation al (bound b) for a makespan at most `goal` (by default the pass
        threshold, which is below the incumbent): the disjunctive test, the fast sequencer, then the
        exact search for at most `budget` seconds (None: until the deadline). Returns whether the
        search finished. An allocation shown to have no schedule within the goal goes back on the
        frontier with its bound raised above the goal (`requeue`): a later pass tries it again."""
        now = time.perf_counter()
        if now > deadline:
            timed_out[0] = True
            return False
        goal = thr[0] if goal is None else goal
        z0 = best["z"]
        done = True
        if disjunctive_feasible(cp, al, goal, order):
            ev, seqs = sequence(cp, al)  # a quick heuristic order first: sometimes at the bound
            if ev is not None and ev.makespan <= goal + 1e-9:
                keep(al, seqs, ev.makespan)
                goal = ev.makespan - step
            if not halt[0] and goal >= b - 1e-9:
                dl = deadline if budget is None else min(deadline, now + budget)
                a2, s2, z2, done = branch_and_bound(cp, dl, incumbent=goal + step + tol, integral=integral,
                                                    lower_bound=max(lb[0], b), cap=[[a] for a in al])
                if a2 is not None:
                    keep(a2, s2, z2)
        if done and requeue and best["z"] == z0 and goal < horizon:
            key = tuple(al)
            if key not in viable:  # once: can the deadlines be met at all?
                viable[key] = disjunctive_feasible(cp, al, INF, order)
            if viable[key]:
                cut(above(goal), tuple(al[i] for i in tasks))
        return done

    def keep(al, seqs, z):
        """A new incumbent: the rest of the pass looks only for better allocations (depth-first
        branch and bound); it is optimal at once when it meets the proven lower bound."""
        best["z"] = z
        best["out"] = (al, seqs, z)
        thr[0] = min(thr[0], z - step)
        if z <= lb[0] + 1e-9:
            halt[0] = True

    def allocation_of(prefix):
        al = [-1] * n
        for i, a in zip(tasks, prefix):
            al[i] = a
        return al

    # Iterative deepening on the makespan threshold T: a pass expands the frontier nodes (partial
    # allocations cut earlier, keyed by their bound) whose bound is at most T, depth first below
    # each, and sequences every allocation it completes within T as soon as it is found (settle);
    # once one sequences, the threshold drops below its makespan for the rest of the pass (depth-
    # first branch and bound). Cut nodes, and allocations sequenced without success (their bound
    # raised), join the frontier, so no pass repeats an earlier one's work (IDA* with a stored
    # frontier). Every schedule is either the incumbent's or better than no frontier bound: lb, the
    # least bound on the frontier, is a lower bound, and the search ends when it meets the
    # incumbent. T follows lb (by 0.4% at least without integral data), so the first schedule found
    # within T is optimal at once. After a pass, the allocations cut with the least bounds are
    # probed at their bound: one that sequences there is an incumbent the next passes only prove.
    T = max(lower_bound, max(head[i] + tail[i] for i in range(n)))
    if integral:
        T = math.ceil(T - 1e-6)
    lb = [T]
    halt = [False]
    tick = count()
    frontier: list[tuple[float, int, tuple]] = [(T, next(tick), ())]
    leaves: list[tuple[float, tuple]] = []  # the complete allocations on the frontier
    probed: set[tuple] = set()
    while frontier and not timed_out[0]:
        lb[0] = max(lb[0], frontier[0][0])
        if lb[0] >= best["z"] - step / 2:
            break
        T = max(T, lb[0])
        thr[0] = min(T, best["z"] - step)
        found.clear()
        while frontier and frontier[0][0] <= thr[0] + 1e-9 and not (halt[0] or timed_out[0]):
            restore(heapq.heappop(frontier)[2])
            dfs(len(path))
        # the allocations whose short search did not finish, best bound first, until the deadline
        for b, al in sorted(found, key=lambda x: x[0]):
            if timed_out[0] or halt[0] or b > thr[0] + 1e-9:
                break
            if not settle(b, al, None):
                timed_out[0] = True
        if halt[0]:
            break
        tried = 0
        while leaves and tried < PROBES and not (halt[0] or timed_out[0]):
            b, key = heapq.heappop(leaves)
            if b <= thr[0] + 1e-9 or key in probed:
                continue  # settled in a pass
            if b > best["z"] - step + 1e-9:
                break
            probed.add(key)
            tried += 1
            settle(b, allocation_of(key), QUICK, goal=b, requeue=False)
        if halt[0]:
            break
        if not integral:
            T += 0.004 * max(1.0, abs(T))  # a pass per 0.4% of the makespan at most
    out = best["out"]
    if out is None:
        return None, None, None, not timed_out[0]
    return out[0], out[1], out[2], not timed_out[0]


__all__ = ["branch_and_bound", "small_enough", "allocation_branch_and_bound", "allocation_bound"]
