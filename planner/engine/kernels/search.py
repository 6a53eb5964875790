"""The tabu search loop (see the package docstring for the arrays).

``run``: ``iters`` iterations of the tabu search from the state arrays (resumable: its state,
the tabu list and the random stream live in the arrays it is given, so chunked calls take the
same decisions as one long call and a budget of iterations is deterministic). A move is tabu when it
would put back an adjacency that a recent move took apart (``adjacencies``).
"""
from __future__ import annotations

import numpy as np

from . import EPS, jit, randint
from .moves import INSERT, JOINT, MAXBLOCK, NC, REORDER, SWAP, allowed, apply_move, gen_moves, index_of
from .temporal import times


# --- tabu keys --------------------------------------------------------------------------------------------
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
