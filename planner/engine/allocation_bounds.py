"""Lower bounds on (partial) allocations for the exact allocation-first search (exact_allocation.py):
the one-machine bounds with allocation-dependent heads and tails plus start conflicts on unary
resources (001 eqs. 10-13) for a complete allocation, and for partial ones the counting and offload
bounds (fractional knapsacks, 001 eq. 14 relaxed) and the cases of late and idle members."""
from __future__ import annotations

from itertools import combinations

from ..bounds import carlier_bound
from .graph import EPS
from .model import INF, Compiled, precedence_order


def allocation_bound(cp: Compiled, assign: list[int], order: list[int] | None = None) -> float:
    """Lower bound on the makespan of every schedule with this allocation:
      * heads / tails along precedence with the allocated durations;
      * every member and every unary resource: the preemptive one-machine bound (carlier_bound);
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
            lb = max(lb, carlier_bound(items[k]))
    free_b = []
    for a in range(m):
        if not items[a]:
            free_b.append(0.0)
            continue
        free_b.append(carlier_bound(list(items[a])))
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
            delayed[a] = carlier_bound([(max(r, d), q, t) for r, q, t in items[a]])
    # bottleneck matching: least T such that every member whose delayed bound exceeds T is first
    # on a distinct resource it uses
    cands = sorted({lb} | {x for x in delayed if x > lb})
    for T in cands:
        need = [a for a in range(m) if delayed[a] > T + EPS]
        if any(free_b[a] > T + EPS for a in need):
            continue
        if matchable(need, can_first):
            return T
    return lb


def knapsack_lp(items, capy: float) -> float:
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


def offload_bound(offl, d, load, z, slack, late, only: int | None = None) -> tuple[float, int]:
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
        saved = knapsack_lp(items[d], capy)
        if len(out_) > 1:
            sep = 0.0
            for c, it in zip(caps, own):
                if c > 0:
                    sep += knapsack_lp(it[d], c)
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


def offload_room(offl, k, d, load, slack, late) -> float:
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


def kth_step(room, k: int) -> float:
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


def start_delays(cp: Compiled, head: list[float]) -> tuple[list[float], list[set[int]]]:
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


def late_options(m: int, first_on, delay, minhead) -> list[list[tuple]]:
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
                     if matchable(list(U), first_on)]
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


def matchable(need, can_first) -> bool:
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
