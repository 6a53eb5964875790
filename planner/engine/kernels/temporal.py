"""Times on the temporal network (see the package docstring for the arrays).

``times``: heads r (earliest starts on the full temporal network: the DAG of precedence and
machine orders, then the windows' backward edges by label correcting), tails q (own duration
included, the windows' backward edges too), the makespan (the longest path to the end through the
sink arcs), or -1 when the orders are infeasible (a cycle, a positive cycle through a window, a missed
deadline unless deadlines are soft).
"""
from __future__ import annotations

from . import EPS, jit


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
