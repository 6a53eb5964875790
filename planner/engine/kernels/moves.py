"""The neighbourhood of the tabu search: its candidate moves, with their estimates, and applying one (see
the package docstring for the arrays).

``gen_moves``: the candidate moves of the critical subtasks, each with an estimate of the longest
path through the moved subtasks (Mastrolilli & Gambardella's insertion range on each allowed
member, the resource order, both at once, the twin move (v kept on its member, moved in its
member's and its resource's order at once), swaps with another member's subtask), and the
critical-block moves of the job-shop tabu searches (Nowicki & Smutnicki's N5: swap the first two
and the last two subtasks of a block of adjacent critical subtasks on one order, in both orders when
the two are adjacent on a member and a station alike, where a swap in one alone is a cycle; N6-style: move a
subtask of a block to its front or its back, or the front or back subtask into the block), whose
estimates are exact longest paths through the reordered segment (Balas & Vazacopoulos).

``apply_move``: a move of gen_moves made on (assign, seq, slen); ``allowed``: whether the allocation
after it keeps the preference bounds and the load cap.
"""
from __future__ import annotations

import numpy as np

from . import EPS, jit, rnd

INSERT, REORDER, JOINT, SWAP = 0, 1, 2, 3
NC = 7  # candidate columns: estimate, tie-break, kind, v, k, pos, x
MAXBLOCK = 24  # longest block whose N6-style moves are generated (their estimates cost its length)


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
