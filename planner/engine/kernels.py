"""The hot loops of the critical-path tabu search (critical_tabu.py) as array code, compiled by numba
where it is installed (a project dependency) and run as plain Python otherwise: the same functions
either way, so the two paths take the same decisions (tests/engine compares them; set
NUMBA_DISABLE_JIT=1 or MIXTEAM_PURE_PYTHON=1 for the plain path).

A problem is a tuple P of arrays (``problem_arrays``): durations dur[i, a] (-1 where member a may not
do i, after the decision authority), the capable members as CSR lists, each subtask's unary resource
(-1: none), releases, deadlines, precedence successors / predecessors with lags (eq. 7), the windows
(eq. 8) as backward edges, and the preference bounds (eqs. 16-17) and the load cap (003 eq. 12, the
max-workload objective's bound) that a move must keep, and every subtask's sink arc weight (0 for
the makespan; soft deadlines set it, ``retarget``) and the soft-deadline flag (flags[3]). A
solution is an allocation assign[i] and, for every unary machine k (members 0..m-1, then resources),
its order seq[k, :slen[k]].

``times``: heads r (earliest starts on the full temporal network: the DAG of precedence and
machine orders, then the windows' backward edges by label correcting), tails q (own duration
included, the windows' backward edges too), the makespan (the longest path to the end through the
sink arcs), or -1 when the orders are infeasible (a cycle, a positive cycle through a window, a missed
deadline unless deadlines are soft).

``gen_moves``: the candidate moves of the critical subtasks, each with an estimate of the longest
path through the moved subtasks (Mastrolilli & Gambardella's insertion range on each allowed
member, the resource order, both at once, the twin move (v kept on its member, moved in its
member's and its resource's order at once), swaps with another member's subtask), and the
critical-block moves of the job-shop tabu searches (Nowicki & Smutnicki's N5: swap the first two
and the last two subtasks of a block of adjacent critical subtasks on one order, in both orders when
the two are adjacent on a member and a station alike, where a swap in one alone is a cycle; N6-style: move a
subtask of a block to its front or its back, or the front or back subtask into the block), whose
estimates are exact longest paths through the reordered segment (Balas & Vazacopoulos).

``run``: ``iters`` iterations of the tabu search from the state arrays (resumable: its state,
the tabu list and the random stream live in the arrays it is given, so chunked calls take the
same decisions as one long call and a budget of iterations is deterministic).
"""
from __future__ import annotations

import os

import numpy as np

EPS = 1e-9
INSERT, REORDER, JOINT, SWAP = 0, 1, 2, 3
NC = 7  # candidate columns: estimate, tie-break, kind, v, k, pos, x
MAXBLOCK = 24  # longest block whose N6-style moves are generated (their estimates cost its length)

if os.environ.get("MIXTEAM_PURE_PYTHON"):
    HAVE_NUMBA = False
else:
    try:
        import numba
        HAVE_NUMBA = not numba.config.DISABLE_JIT
    except ImportError:  # pragma: no cover - numba is a dependency; the plain path still works
        numba = None
        HAVE_NUMBA = False


def jit(f):
    if HAVE_NUMBA:
        return numba.njit(cache=True, nogil=True)(f)
    return f


# --- random numbers: Park-Miller, identical in compiled and plain code ------------------------------------
@jit
def rnd(ctl):
    """Uniform in (0, 1); the state is ctl[2]."""
    s = (ctl[2] * 48271) % 2147483647
    ctl[2] = s
    return s / 2147483647.0


@jit
def randint(ctl, a, b):
    """Uniform integer in [a, b]."""
    s = (ctl[2] * 48271) % 2147483647
    ctl[2] = s
    return a + s % (b - a + 1)


# --- times on the temporal network ------------------------------------------------------------------------
@jit
def links(seq, slen, m, nmach, mpred, msucc, rpred, rsucc):
    mpred[:] = -1
    msucc[:] = -1
    rpred[:] = -1
    rsucc[:] = -1
    for k in range(nmach):
        for t in range(slen[k] - 1):
            a = seq[k, t]
            b = seq[k, t + 1]
            if k < m:
                mpred[b] = a
                msucc[a] = b
            else:
                rpred[b] = a
                rsucc[a] = b


@jit
def push_windows(P, r, p, msucc, rsucc, stack):
    """Raise the heads r until every window holds (s_i >= f_j - D); False on a positive cycle (values that
    keep rising: given up after 16 n raises, so an infeasible move costs little)."""
    (n, m, nmach, dur, cap_ptr, cap_idx, res, release, deadline, ps_ptr, ps_idx, ps_lag, pp_ptr, pp_idx, pp_lag,
     wo_ptr, wo_idx, wo_w, win_i, win_j, win_d, horizon, flags, pref_mask, bounds, sink) = P
    top = 0
    for w in range(win_i.shape[0]):
        i = win_i[w]
        j = win_j[w]
        x = r[j] + p[j] - win_d[w]
        if x > r[i] + EPS:
            r[i] = x
            stack[top] = i
            top += 1
    limit = 2.0 * horizon
    budget = 16 * n
    while top > 0:
        top -= 1
        x = stack[top]
        fx = r[x] + p[x]
        for e in range(ps_ptr[x], ps_ptr[x + 1]):
            y = ps_idx[e]
            t = fx + ps_lag[e]
            if t > r[y] + EPS:
                r[y] = t
                budget -= 1
                if t > limit or budget < 0:
                    return False
                stack[top] = y
                top += 1
        for e in range(wo_ptr[x], wo_ptr[x + 1]):
            y = wo_idx[e]
            t = fx + wo_w[e]
            if t > r[y] + EPS:
                r[y] = t
                budget -= 1
                if t > limit or budget < 0:
                    return False
                stack[top] = y
                top += 1
        for y in (msucc[x], rsucc[x]):
            if y >= 0 and fx > r[y] + EPS:
                r[y] = fx
                budget -= 1
                if fx > limit or budget < 0:
                    return False
                stack[top] = y
                top += 1
    return True


@jit
def times(P, assign, seq, slen, p, r, q, order, indeg, mpred, msucc, rpred, rsucc, stack):
    """Heads, tails and makespan of (assign, seq); -1.0 when infeasible."""
    (n, m, nmach, dur, cap_ptr, cap_idx, res, release, deadline, ps_ptr, ps_idx, ps_lag, pp_ptr, pp_idx, pp_lag,
     wo_ptr, wo_idx, wo_w, win_i, win_j, win_d, horizon, flags, pref_mask, bounds, sink) = P
    for i in range(n):
        p[i] = dur[i, assign[i]]
    links(seq, slen, m, nmach, mpred, msucc, rpred, rsucc)
    nq = 0
    for i in range(n):
        d = pp_ptr[i + 1] - pp_ptr[i]
        if mpred[i] >= 0:
            d += 1
        if rpred[i] >= 0:
            d += 1
        indeg[i] = d
        r[i] = release[i]
        if d == 0:
            order[nq] = i
            nq += 1
    k = 0
    while k < nq:
        u = order[k]
        k += 1
        fu = r[u] + p[u]
        for e in range(ps_ptr[u], ps_ptr[u + 1]):
            v = ps_idx[e]
            t = fu + ps_lag[e]
            if t > r[v]:
                r[v] = t
            indeg[v] -= 1
            if indeg[v] == 0:
                order[nq] = v
                nq += 1
        for v in (msucc[u], rsucc[u]):
            if v >= 0:
                if fu > r[v]:
                    r[v] = fu
                indeg[v] -= 1
                if indeg[v] == 0:
                    order[nq] = v
                    nq += 1
    if nq < n:
        return -1.0
    if flags[0] and not push_windows(P, r, p, msucc, rsucc, stack):
        return -1.0
    if flags[1] and not flags[3]:
        for i in range(n):
            if r[i] + p[i] > deadline[i] + EPS:
                return -1.0
    # the objective: the longest path to the end, every subtask's sink arc weighing sink[i] (0: the makespan;
    # with soft deadlines the lateness against the target, see critical_tabu.py)
    cmax = 0.0
    for i in range(n):
        if r[i] + p[i] + sink[i] > cmax:
            cmax = r[i] + p[i] + sink[i]
    for u in range(n):
        q[u] = 0.0
    # tails: longest paths to the end over the DAG and, with windows, over their backward edges too (a
    # subtask whose finish pushes a window's start later is on the critical path through it): reverse
    # passes until nothing rises (one pass without windows; a few with them, at most n)
    for _pass in range(n + 1):
        changed = False
        for idx in range(n - 1, -1, -1):
            u = order[idx]
            t = sink[u]
            for e in range(ps_ptr[u], ps_ptr[u + 1]):
                x = q[ps_idx[e]] + ps_lag[e]
                if x > t:
                    t = x
            v = msucc[u]
            if v >= 0 and q[v] > t:
                t = q[v]
            v = rsucc[u]
            if v >= 0 and q[v] > t:
                t = q[v]
            for e in range(wo_ptr[u], wo_ptr[u + 1]):  # s_i >= f_u - D: the window's start after u's finish
                x = q[wo_idx[e]] + wo_w[e]
                if x > t:
                    t = x
            if t + p[u] > q[u] + EPS:
                q[u] = t + p[u]
                changed = True
        if not changed or not flags[0]:
            break
    return cmax


# --- move estimates ---------------------------------------------------------------------------------------
@jit
def head_tail(P, v, r, p, q, opred, osucc):
    """v's head and tail from outside one of its orders: release, precedence with lags and the other order
    (opred/osucc: its neighbours there, -1 none; pass -1 for neither)."""
    (n, m, nmach, dur, cap_ptr, cap_idx, res, release, deadline, ps_ptr, ps_idx, ps_lag, pp_ptr, pp_idx, pp_lag,
     wo_ptr, wo_idx, wo_w, win_i, win_j, win_d, horizon, flags, pref_mask, bounds, sink) = P
    h = release[v]
    for e in range(pp_ptr[v], pp_ptr[v + 1]):
        u = pp_idx[e]
        x = r[u] + p[u] + pp_lag[e]
        if x > h:
            h = x
    t = sink[v]
    for e in range(ps_ptr[v], ps_ptr[v + 1]):
        x = q[ps_idx[e]] + ps_lag[e]
        if x > t:
            t = x
    if opred >= 0 and r[opred] + p[opred] > h:
        h = r[opred] + p[opred]
    if osucc >= 0 and q[osucc] > t:
        t = q[osucc]
    return h, t


@jit
def best_insertion(E, NQ, L, removed, rv, qv):
    """Best position for v in an order (ends E, negated tails NQ, both nondecreasing, length L; ``removed``:
    v's own index there, left out, or -1) given v's head rv and tail qv: positions of M&G's range ranked by
    head + tail. Returns (head + tail, position, head, tail), position -1 when the range is empty."""
    nL = L - 1 if removed >= 0 else L
    # a = bisect_right(E', rv + EPS), b = bisect_left(NQ', -qv - EPS) on the order without v
    lo, hi = 0, nL
    x = rv + EPS
    while lo < hi:
        mid = (lo + hi) // 2
        j = mid if removed < 0 or mid < removed else mid + 1
        if x < E[j]:
            hi = mid
        else:
            lo = mid + 1
    a = lo
    lo, hi = 0, nL
    x = -qv - EPS
    while lo < hi:
        mid = (lo + hi) // 2
        j = mid if removed < 0 or mid < removed else mid + 1
        if NQ[j] < x:
            lo = mid + 1
        else:
            hi = mid
    b = lo
    if a > b:
        a, b = b, a
    best = np.inf
    bpos = -1
    bs = 0.0
    bt = 0.0
    for pos in range(a, b + 1):
        if pos == removed:
            continue
        s = rv
        if pos > 0:
            j = pos - 1 if removed < 0 or pos - 1 < removed else pos
            if E[j] > s:
                s = E[j]
        t = qv
        if pos < nL:
            j = pos if removed < 0 or pos < removed else pos + 1
            if -NQ[j] > t:
                t = -NQ[j]
        if s + t < best - EPS:
            best = s + t
            bpos = pos
            bs = s
            bt = t
    return best, bpos, bs, bt


@jit
def add(cand, cnt, est, tb, kind, v, k, pos, x):
    if cnt >= cand.shape[0]:
        bigger = np.empty((2 * cand.shape[0] + 16, NC))
        bigger[:cnt] = cand[:cnt]
        cand = bigger
    cand[cnt, 0] = est
    cand[cnt, 1] = tb
    cand[cnt, 2] = kind
    cand[cnt, 3] = v
    cand[cnt, 4] = k
    cand[cnt, 5] = pos
    cand[cnt, 6] = x
    return cand, cnt + 1


@jit
def segment_estimate(P, k, seg, ns, before, after, r, p, q, mpred, msucc, rpred, rsucc, heads):
    """Longest path through the subtasks seg[:ns] run in that order on order k, between ``before`` and
    ``after`` (-1: none) on k, with heads and tails from outside k unchanged (exact for the segment)."""
    m = P[1]
    h_prev = 0.0
    if before >= 0:
        h_prev = r[before] + p[before]
    for t in range(ns):
        x = seg[t]
        if k < m:
            h, _ = head_tail(P, x, r, p, q, rpred[x], -1)
        else:
            h, _ = head_tail(P, x, r, p, q, mpred[x], -1)
        if h_prev > h:
            h = h_prev
        heads[t] = h
        h_prev = h + p[x]
    t_next = 0.0
    if after >= 0:
        t_next = q[after]
    best = 0.0
    for t in range(ns - 1, -1, -1):
        x = seg[t]
        if k < m:
            _, tl = head_tail(P, x, r, p, q, -1, rsucc[x])
        else:
            _, tl = head_tail(P, x, r, p, q, -1, msucc[x])
        if t_next > tl:
            tl = t_next
        t_next = tl + p[x]
        if heads[t] + t_next > best:
            best = heads[t] + t_next
    return best


@jit
def block_moves(P, assign, seq, slen, cmax, r, p, q, mpred, msucc, rpred, rsucc, posm, posr, cand, cnt, ctl, seg,
                heads):
    """The critical-block moves on every member and resource order: N5 (swap the first two and the last two
    subtasks of every block of adjacent critical subtasks, Nowicki & Smutnicki) and the N6-style moves of a
    block's first subtask right after its last and of its last right before its first; each estimated by
    the exact longest path through the reordered block (segment_estimate)."""
    m, nmach = P[1], P[2]
    maxblock = seg.shape[0]
    for k in range(nmach):
        L = slen[k]
        kind = INSERT if k < m else REORDER
        t = 0
        while t < L - 1:
            # a block: a maximal run of adjacent critical subtasks, each starting when the previous ends
            i0 = t
            while t < L - 1:
                a = seq[k, t]
                b = seq[k, t + 1]
                if r[a] + q[a] >= cmax - 1e-7 and r[b] + q[b] >= cmax - 1e-7 and r[a] + p[a] >= r[b] - 1e-7:
                    t += 1
                else:
                    break
            i1 = t
            if i1 == i0:
                t += 1
                continue
            before = seq[k, i0 - 1] if i0 > 0 else -1
            after = seq[k, i1 + 1] if i1 + 1 < L else -1
            nb = i1 - i0 + 1
            # N5: the two ends swapped (a segment of two: the rest of the block keeps its times)
            for e in range(2 if nb > 2 else 1):
                j = i0 if e == 0 else i1 - 1
                seg[0] = seq[k, j + 1]
                seg[1] = seq[k, j]
                bef = seq[k, j - 1] if j > 0 else -1
                aft = seq[k, j + 2] if j + 2 < L else -1
                est = segment_estimate(P, k, seg, 2, bef, aft, r, p, q, mpred, msucc, rpred, rsucc, heads)
                u = seq[k, j]
                w = seq[k, j + 1]
                if k < m and rpred[w] == u:  # adjacent on the station too: swapped in both (the twin move)
                    cand, cnt = add(cand, cnt, est, rnd(ctl), JOINT, w, k, j, posr[u])
                elif k >= m and mpred[w] == u:  # adjacent on their member too
                    cand, cnt = add(cand, cnt, est, rnd(ctl), JOINT, w, assign[w], posm[u], j)
                else:
                    cand, cnt = add(cand, cnt, est, rnd(ctl), kind, w, k, j, -1)
            if 2 < nb <= maxblock:
                # N6-style: the first right after the last, the last right before the first
                for e in range(2):
                    ns = 0
                    if e == 0:
                        for s in range(i0 + 1, i1 + 1):
                            seg[ns] = seq[k, s]
                            ns += 1
                        seg[ns] = seq[k, i0]
                        v, pos = seq[k, i0], i1
                    else:
                        seg[0] = seq[k, i1]
                        ns = 1
                        for s in range(i0, i1):
                            seg[ns] = seq[k, s]
                            ns += 1
                        v, pos = seq[k, i1], i0
                    est = segment_estimate(P, k, seg, nb, before, after, r, p, q, mpred, msucc, rpred, rsucc,
                                           heads)
                    cand, cnt = add(cand, cnt, est, rnd(ctl), kind, v, k, pos, -1)
            t = i1
    return cand, cnt


@jit
def gen_moves(P, assign, seq, slen, cmax, r, p, q, mpred, msucc, rpred, rsucc, posm, posr, E, NQ, cand, ctl,
              use_blocks, seg, heads):
    """The candidate moves (estimate, tie-break, kind, v, k, pos, x) of the critical subtasks (see the module
    docstring); returns (candidate array, count)."""
    (n, m, nmach, dur, cap_ptr, cap_idx, res, release, deadline, ps_ptr, ps_idx, ps_lag, pp_ptr, pp_idx, pp_lag,
     wo_ptr, wo_idx, wo_w, win_i, win_j, win_d, horizon, flags, pref_mask, bounds, sink) = P
    for k in range(nmach):
        for t in range(slen[k]):
            x = seq[k, t]
            E[k, t] = r[x] + p[x]
            NQ[k, t] = -q[x]
            if k < m:
                posm[x] = t
            else:
                posr[x] = t
    cnt = 0
    cm = cmax + EPS
    for v in range(n):
        if r[v] + q[v] < cmax - EPS:
            continue
        a = assign[v]
        hv, tv = head_tail(P, v, r, p, q, rpred[v], rsucc[v])
        for e in range(cap_ptr[v], cap_ptr[v + 1]):
            b = cap_idx[e]
            pvb = dur[v, b]
            if hv + pvb + tv > cm:
                continue  # v alone on b would already pass the makespan
            removed = posm[v] if b == a else -1
            val, pos, _s, _t = best_insertion(E[b], NQ[b], slen[b], removed, hv, tv)
            if pos >= 0:
                cand, cnt = add(cand, cnt, val + pvb, rnd(ctl), INSERT, v, b, pos, -1)
            if b != a:
                # swaps of v with a subtask w of member b: v takes w's place on b, w takes v's place on a
                u0 = mpred[v]
                x0 = msucc[v]
                ea = r[u0] + p[u0] if u0 >= 0 else 0.0
                qa = q[x0] if x0 >= 0 else 0.0
                L = slen[b]
                # lo = max(0, bisect_left(NQ[b], hv + pvb - cm) - 1), hi = min(L - 1, bisect_right(E[b], cm - pvb - tv))
                lo, hi = 0, L
                xx = hv + pvb - cm
                while lo < hi:
                    mid = (lo + hi) // 2
                    if NQ[b, mid] < xx:
                        lo = mid + 1
                    else:
                        hi = mid
                jlo = lo - 1 if lo > 0 else 0
                lo, hi = 0, L
                xx = cm - pvb - tv
                while lo < hi:
                    mid = (lo + hi) // 2
                    if xx < E[b, mid]:
                        hi = mid
                    else:
                        lo = mid + 1
                jhi = lo if lo < L - 1 else L - 1
                for j in range(jlo, jhi + 1):
                    w = seq[b, j]
                    pw = dur[w, a]
                    if pw < 0:
                        continue
                    h = hv
                    if j > 0 and E[b, j - 1] > hv:
                        h = E[b, j - 1]
                    t = tv
                    if j + 1 < L and -NQ[b, j + 1] > tv:
                        t = -NQ[b, j + 1]
                    e1 = h + pvb + t
                    if e1 > cm:
                        continue
                    hw, tw = head_tail(P, w, r, p, q, rpred[w], rsucc[w])
                    e2 = (hw if hw > ea else ea) + pw + (tw if tw > qa else qa)
                    if e2 <= cm:
                        cand, cnt = add(cand, cnt, e1 if e1 > e2 else e2, rnd(ctl), SWAP, v, b, j, w)
        k = res[v]
        if k < 0:
            continue
        # resource move: v keeps its member
        h, t = head_tail(P, v, r, p, q, -1, -1)
        u = mpred[v]
        w = msucc[v]
        hk = h if u < 0 else max(h, r[u] + p[u])
        tk = t if w < 0 else max(t, q[w])
        val, rpos, _s, _t = best_insertion(E[k], NQ[k], slen[k], posr[v], hk, tk)
        if rpos >= 0:
            cand, cnt = add(cand, cnt, val + p[v], rnd(ctl), REORDER, v, k, rpos, -1)
        # joint moves: v to another member and to the resource position its own head suggests
        _v, rpos, sr, tr = best_insertion(E[k], NQ[k], slen[k], posr[v], h, t)
        if rpos < 0:
            continue
        # twin move: v kept on its member, moved in both its orders at once (two subtasks adjacent on a
        # member and on a station swap only in both: either alone makes a cycle)
        _v, pos, sm, tm = best_insertion(E[a], NQ[a], slen[a], posm[v], h, t)
        if pos >= 0:
            cand, cnt = add(cand, cnt, max(sm, sr) + p[v] + max(tm, tr), rnd(ctl), JOINT, v, a, pos, rpos)
        for e in range(cap_ptr[v], cap_ptr[v + 1]):
            b = cap_idx[e]
            if b != a and max(h, sr) + dur[v, b] + max(t, tr) <= cm:
                _v, pos, sm, tm = best_insertion(E[b], NQ[b], slen[b], -1, h, t)
                if pos >= 0:
                    cand, cnt = add(cand, cnt, max(sm, sr) + dur[v, b] + max(tm, tr), rnd(ctl), JOINT, v, b, pos,
                                    rpos)
    if use_blocks:
        cand, cnt = block_moves(P, assign, seq, slen, cmax, r, p, q, mpred, msucc, rpred, rsucc, posm, posr, cand, cnt,
                                ctl, seg, heads)
    return cand, cnt


# --- applying a move --------------------------------------------------------------------------------------
@jit
def index_of(seq, slen, k, v):
    for t in range(slen[k]):
        if seq[k, t] == v:
            return t
    return -1


@jit
def remove_at(seq, slen, k, t):
    for s in range(t, slen[k] - 1):
        seq[k, s] = seq[k, s + 1]
    slen[k] -= 1


@jit
def insert_at(seq, slen, k, t, v):
    for s in range(slen[k], t, -1):
        seq[k, s] = seq[k, s - 1]
    seq[k, t] = v
    slen[k] += 1


@jit
def reinsert(seq, slen, k, v, pos):
    t = index_of(seq, slen, k, v)
    if t >= 0:
        remove_at(seq, slen, k, t)
    insert_at(seq, slen, k, pos, v)


@jit
def apply_move(P, assign, seq, slen, kind, v, k, pos, x):
    """(assign, seq, slen) after a move of gen_moves, in place."""
    res = P[6]
    a = assign[v]
    if kind == REORDER:
        reinsert(seq, slen, k, v, pos)
        return
    if kind == SWAP:
        seq[a, index_of(seq, slen, a, v)] = x
        seq[k, index_of(seq, slen, k, x)] = v
        assign[v] = k
        assign[x] = a
        return
    if kind == JOINT:
        reinsert(seq, slen, res[v], v, x)
    if k == a:
        reinsert(seq, slen, k, v, pos)
        return
    remove_at(seq, slen, a, index_of(seq, slen, a, v))
    insert_at(seq, slen, k, pos, v)
    assign[v] = k


@jit
def allowed(P, assign, load_cap):
    """The preference bounds (eqs. 16-17) and the load cap (max-workload objective) on an allocation."""
    (n, m, nmach, dur, cap_ptr, cap_idx, res, release, deadline, ps_ptr, ps_idx, ps_lag, pp_ptr, pp_idx, pp_lag,
     wo_ptr, wo_idx, wo_w, win_i, win_j, win_d, horizon, flags, pref_mask, bounds, sink) = P
    part = flags[2]
    if part >= 0:
        npref = 0
        nnon = 0
        for i in range(n):
            if assign[i] == part:
                if pref_mask[i]:
                    npref += 1
                else:
                    nnon += 1
        if npref < bounds[0] - 1e-9 or npref > bounds[1] + 1e-9 or nnon < bounds[2] - 1e-9 or nnon > bounds[3] + 1e-9:
            return False
    if load_cap < np.inf:
        load = np.zeros(m)
        for i in range(n):
            load[assign[i]] += dur[i, assign[i]]
        for a in range(m):
            if load[a] > load_cap + 1e-6:
                return False
    return True


@jit
def adj_key(P, k, x, y):
    """Tabu key of "x right before y on order k" (-1: the order's start or end)."""
    n = P[0]
    return (k * (n + 1) + x + 1) * (n + 1) + y + 1


@jit
def neighbours(seq, slen, k, t):
    """The subtasks before and after index t of order k (-1: none)."""
    return (seq[k, t - 1] if t > 0 else -1), (seq[k, t + 1] if t + 1 < slen[k] else -1)


@jit
def placed_between(seq, slen, k, pos, skip):
    """The neighbours position pos would have in order k without index ``skip`` (-1: none is left out)."""
    L = slen[k] - (1 if skip >= 0 else 0)
    c, d = -1, -1
    if pos > 0:
        j = pos - 1
        if skip >= 0 and j >= skip:
            j += 1
        c = seq[k, j]
    if pos < L:
        j = pos
        if skip >= 0 and j >= skip:
            j += 1
        d = seq[k, j]
    return c, d


@jit
def push_key(P, keys, nk, k, x, y):
    if x >= 0 or y >= 0:
        keys[nk] = adj_key(P, k, x, y)
        nk += 1
    return nk


@jit
def adjacencies(P, assign, seq, slen, kind, v, k, pos, x, keys, created):
    """Tabu keys of the adjacencies a move creates (``created``) or destroys: a move is tabu when it would
    put back a pair "x right before y" that a recent move took apart (the arc-based tabu list of
    Nowicki & Smutnicki, on every member and resource order). Returns their count."""
    res = P[6]
    a = assign[v]
    nk = 0
    if kind == SWAP:
        j = index_of(seq, slen, a, v)
        i = index_of(seq, slen, k, x)
        pa, sa = neighbours(seq, slen, a, j)
        pb, sb = neighbours(seq, slen, k, i)
        if created:
            nk = push_key(P, keys, nk, a, pa, x)
            nk = push_key(P, keys, nk, a, x, sa)
            nk = push_key(P, keys, nk, k, pb, v)
            nk = push_key(P, keys, nk, k, v, sb)
        else:
            nk = push_key(P, keys, nk, a, pa, v)
            nk = push_key(P, keys, nk, a, v, sa)
            nk = push_key(P, keys, nk, k, pb, x)
            nk = push_key(P, keys, nk, k, x, sb)
        return nk
    # v leaves its place on order ko and goes to position pos of order k (ko == k: the same order)
    for part in range(2):
        if part == 0:
            if kind == JOINT:
                ko, kn, pn = res[v], res[v], x  # the resource part
            else:
                continue
        else:
            if kind == REORDER:
                ko, kn, pn = k, k, pos
            else:
                ko, kn, pn = a, k, pos
        t = index_of(seq, slen, ko, v)
        po, so = neighbours(seq, slen, ko, t)
        if created:
            c, d = placed_between(seq, slen, kn, pn, t if kn == ko else -1)
            nk = push_key(P, keys, nk, kn, c, v)
            nk = push_key(P, keys, nk, kn, v, d)
            nk = push_key(P, keys, nk, ko, po, so)
        else:
            nk = push_key(P, keys, nk, ko, po, v)
            nk = push_key(P, keys, nk, ko, v, so)
    return nk


# --- the search -------------------------------------------------------------------------------------------
@jit
def makespan(n, r, p):
    c = 0.0
    for i in range(n):
        if r[i] + p[i] > c:
            c = r[i] + p[i]
    return c


@jit
def on_time(P, r, p):
    """Every deadline (eq. 9) met by the heads r and durations p."""
    deadline = P[8]
    for i in range(P[0]):
        if r[i] + p[i] > deadline[i] + EPS:
            return False
    return True


@jit
def total_lateness(P, r, p):
    deadline = P[8]
    t = 0.0
    for i in range(P[0]):
        x = r[i] + p[i] - deadline[i]
        if x > 0.0:
            t += x
    return t


@jit
def retarget(P, target, theta):
    """Soft deadlines: subtask i's sink arc weighs max(0, target - theta - d_i), so that the longest path is
    F = max(makespan, target - theta + the largest lateness): F < target when the makespan is below the
    target and no deadline is missed by theta or more (theta: 0.5 with integral times, so exactly when
    every deadline is met; the search checks it, on_time), and a late schedule costs its lateness in
    makespan units."""
    deadline, sink = P[8], P[25]
    for i in range(P[0]):
        x = target - theta - deadline[i]
        sink[i] = x if x > 0.0 else 0.0


@jit
def count_critical(n, r, q, c):
    k = 0
    for i in range(n):
        if r[i] + q[i] >= c - EPS:
            k += 1
    return k


@jit
def evaluate_slot(P, S, slot, W):
    A, SEQ, SL = S[0], S[1], S[2]
    F, I, stack = W[0], W[1], W[8]
    return times(P, A[slot], SEQ[slot], SL[slot], F[slot, 0], F[slot, 1], F[slot, 2], I[slot, 0], I[slot, 5],
                 I[slot, 1], I[slot, 2], I[slot, 3], I[slot, 4], stack)


@jit
def copy_slot(S, src, dst):
    A, SEQ, SL = S[0], S[1], S[2]
    A[dst] = A[src]
    for k in range(SL.shape[1]):
        L = SL[src, k]
        SEQ[dst, k, :L] = SEQ[src, k, :L]
    SL[dst] = SL[src]


@jit
def perturb(P, S, cur, ctl, load_cap, W):
    """Restart from the best with 2-5 random moves of critical subtasks (each kept when feasible).
    Returns (makespan, slot of the new current solution)."""
    n, m, cap_ptr, cap_idx, res = P[0], P[1], P[4], P[5], P[6]
    A, SEQ, SL, BA, BSEQ, BSL = S
    F = W[0]
    A[cur] = BA
    SEQ[cur] = BSEQ
    SL[cur] = BSL
    c = evaluate_slot(P, S, cur, W)
    trial = 1 if cur == 0 else 0
    crit = np.empty(n, dtype=np.int64)
    for _ in range(randint(ctl, 2, 5)):
        nc = 0
        for i in range(n):
            if F[cur, 1, i] + F[cur, 2, i] >= c - EPS:
                crit[nc] = i
                nc += 1
        v = crit[randint(ctl, 0, nc - 1)]
        ncap = cap_ptr[v + 1] - cap_ptr[v]
        o = randint(ctl, 0, ncap - 1 + (1 if res[v] >= 0 else 0))
        k = cap_idx[cap_ptr[v] + o] if o < ncap else res[v]
        L = SL[cur, k]
        if index_of(SEQ[cur], SL[cur], k, v) >= 0:
            L -= 1
        kind = REORDER if k >= m else INSERT
        pos = randint(ctl, 0, L)
        copy_slot(S, cur, trial)
        apply_move(P, A[trial], SEQ[trial], SL[trial], kind, v, k, pos, -1)
        if not allowed(P, A[trial], load_cap):
            continue
        c2 = evaluate_slot(P, S, trial, W)
        if c2 >= 0:
            cur, trial = trial, cur
            c = c2
    return c, cur


@jit
def run(P, S, tabu, ctl, fctl, iters, W):
    """Up to ``iters`` iterations of the tabu search. S = (assign[3, n], seq[3, nmach, n], slen[3, nmach],
    best assign, best seq, best slen), three slots of which ctl[6] holds the current solution; W the
    work arrays (``workspace``). ctl = [iteration, iterations since the last new best, random state,
    stall, top, use block moves, current slot, moves timed per move taken (of the `top` best: a timing
    that finds the move infeasible counts too)]; fctl = [best makespan (with soft deadlines: the best
    objective F, see retarget), lower bound, load cap, 1.0 once the best meets every deadline, theta of
    retarget]. Returns
    0 (go on), 1 (the lower bound is reached) or 2 (the current solution is infeasible)."""
    n = P[0]
    A, SEQ, SL, BA, BSEQ, BSL = S
    F, I, posm, posr, E, NQ, cand, keys, stack, seg, heads = W
    cur = ctl[6]
    soft = P[22][3] != 0
    stall = ctl[3]
    top = ctl[4]
    use_blocks = ctl[5] != 0
    load_cap = fctl[2]
    c = evaluate_slot(P, S, cur, W)
    if c < 0:
        return 2
    for _ in range(iters):
        if fctl[0] <= fctl[1] + 1e-6:
            break
        ctl[0] += 1
        ctl[1] += 1
        it = ctl[0]
        cand, cnt = gen_moves(P, A[cur], SEQ[cur], SL[cur], c, F[cur, 1], F[cur, 0], F[cur, 2], I[cur, 1],
                              I[cur, 2], I[cur, 3], I[cur, 4], posm, posr, E, NQ, cand, ctl, use_blocks, seg,
                              heads)
        # best first: estimate, then the random tie-break
        idx = np.argsort(cand[:cnt, 1], kind="mergesort")
        idx = idx[np.argsort(cand[idx, 0], kind="mergesort")]
        chosen = -1
        ch_c = np.inf
        ch_crit = 0.0
        ch_row = -1
        tried = 0
        attempts = 0
        trial = 1 if cur == 0 else 0
        spare = 3 - cur - trial
        for t in range(cnt):
            if tried >= top or attempts >= ctl[7] * top:
                break
            row = idx[t]
            est = cand[row, 0]
            kind = int(cand[row, 2])
            v = int(cand[row, 3])
            k = int(cand[row, 4])
            pos = int(cand[row, 5])
            x = int(cand[row, 6])
            nk = adjacencies(P, A[cur], SEQ[cur], SL[cur], kind, v, k, pos, x, keys, True)
            is_tabu = False
            for s in range(nk):
                if tabu.get(keys[s], -1) >= it:
                    is_tabu = True
            if is_tabu and est >= fctl[0] - EPS:
                continue
            copy_slot(S, cur, trial)
            apply_move(P, A[trial], SEQ[trial], SL[trial], kind, v, k, pos, x)
            if kind != REORDER and not allowed(P, A[trial], load_cap):
                continue
            attempts += 1
            c2 = evaluate_slot(P, S, trial, W)
            if c2 < 0:
                continue
            if is_tabu and c2 >= fctl[0] - EPS:
                continue
            tried += 1
            # lexicographic: makespan, then (soft deadlines) the total lateness, then how many subtasks are
            # critical (plateaus are common)
            ncrit = float(count_critical(n, F[trial, 1], F[trial, 2], c2))
            if soft:
                ncrit += (n + 1) * total_lateness(P, F[trial, 1], F[trial, 0])
            if chosen < 0 or c2 < ch_c - EPS or (c2 <= ch_c + EPS and ncrit < ch_crit):
                old = chosen
                chosen = trial
                ch_c = c2
                ch_crit = ncrit
                ch_row = row
                trial = old if old >= 0 else spare  # the next trial goes to a free slot
            if c2 < c - EPS:
                break  # an improving move: no need to time the next one
        if chosen < 0 or ctl[1] > stall:
            c, cur = perturb(P, S, cur, ctl, load_cap, W)
            tabu.clear()
            ctl[1] = 0
            continue
        kind = int(cand[ch_row, 2])
        v = int(cand[ch_row, 3])
        k = int(cand[ch_row, 4])
        pos = int(cand[ch_row, 5])
        x = int(cand[ch_row, 6])
        # forbid putting back for a while the pairs the move takes apart
        tenure = it + randint(ctl, 8, 16) + cnt // 20
        nk = adjacencies(P, A[cur], SEQ[cur], SL[cur], kind, v, k, pos, x, keys, False)
        for s in range(nk):
            tabu[keys[s]] = tenure
        cur = chosen  # the chosen solution's slot becomes the current one: nothing is copied
        c = ch_c
        first = P[22][3] and fctl[3] == 0.0 and on_time(P, F[cur, 1], F[cur, 0])
        if c < fctl[0] - EPS or first:
            keep = True
            if P[22][3]:
                # soft deadlines: below the target means on time (see retarget); the first schedule on time
                # of a search that started late is taken whatever its makespan
                if first or on_time(P, F[cur, 1], F[cur, 0]):
                    retarget(P, makespan(n, F[cur, 1], F[cur, 0]), fctl[4])
                    c = evaluate_slot(P, S, cur, W)
                    fctl[3] = 1.0
                else:
                    keep = fctl[3] == 0.0  # late: a new best only while nothing on time was found
            if keep:
                fctl[0] = c
                BA[:] = A[cur]
                BSEQ[:] = SEQ[cur]
                BSL[:] = SL[cur]
                ctl[1] = 0
        if len(tabu) > 5000:
            old_keys = np.empty(len(tabu), dtype=np.int64)
            no = 0
            for key, until in tabu.items():
                if until < it:
                    old_keys[no] = key
                    no += 1
            for s in range(no):
                tabu.pop(old_keys[s])
    ctl[6] = cur
    if fctl[0] <= fctl[1] + 1e-6:
        return 1
    return 0


def workspace(n: int, nmach: int, nwin: int) -> tuple:
    """The work arrays of ``run``: times of three slots (p, r, q; order, mpred, msucc, rpred, rsucc,
    indeg), positions, ends and negated tails per order, the candidate buffer, tabu keys, a stack, and
    the block moves' scratch."""
    return (np.zeros((3, 3, n)), np.zeros((3, 6, n), dtype=np.int64), np.zeros(n, dtype=np.int64),
            np.zeros(n, dtype=np.int64), np.zeros((nmach, n + 1)), np.zeros((nmach, n + 1)),
            np.zeros((max(64, 8 * n), NC)), np.zeros(8, dtype=np.int64),
            np.zeros(17 * n + nwin + 8, dtype=np.int64), np.zeros(MAXBLOCK, dtype=np.int64), np.zeros(MAXBLOCK))
