"""Tercio's fast sequencer (001 section 5): given an allocation, order the subtasks by simulating
forward in time, committing one subtask at a time; before each commitment a schedulability test
checks that the commitment keeps the temporal network consistent.

The state is a simple temporal network over all subtasks: precedence (eq. 7), windows (eq. 8),
deadlines (eq. 9), the orders committed so far on every member and resource (eqs. 10-13), and for
every subtask not yet committed the fact that it will come after the last commitment on its
member and resource. Committing subtask v appends it to its member's (and resource's) order and
propagates earliest times (label correcting). The test fails, and the commitment is undone, when a
deadline can no longer be met or the windows form a positive cycle (a build pushed so late that
its fetch would have to move after itself); the sequencer then evaluates the next available task.
"""
from __future__ import annotations

import random
import time

from .graph import EPS, Eval, evaluate
from .model import INF, Compiled, precedence_order


def assigned_tails(cp: Compiled, assign: list[int]) -> list[float]:
    n = cp.n
    p = [cp.dur[i][assign[i]] for i in range(n)]
    order = precedence_order(cp)
    q = [0.0] * n
    for u in reversed(order):
        t = 0.0
        for v, c in cp.psucc[u]:
            if q[v] + c > t:
                t = q[v] + c
        q[u] = p[u] + t
    return q


def latest_starts(cp: Compiled, assign: list[int]) -> list[float]:
    """The latest start of every subtask that the deadlines (eq. 9) allow along precedence (eq. 7), with
    this allocation's durations (INF: no deadline after it)."""
    p = [cp.dur[i][assign[i]] for i in range(cp.n)]
    lst = [cp.deadline[i] - p[i] for i in range(cp.n)]
    for u in reversed(precedence_order(cp)):
        for v, c in cp.psucc[u]:
            x = lst[v] - c - p[u]
            if x < lst[u]:
                lst[u] = x
    return lst


def sequence(cp: Compiled, assign: list[int], rng: random.Random | None = None,
             greed: float = 0.0, tail_weight: float = 0.0,
             deadline: float | None = None, urgency: list[float] | None = None
             ) -> tuple[Eval | None, list[list[int]] | None]:
    """Returns (evaluation, machine orders) or (None, None) when no schedulable order was found (or the
    `deadline`, a perf_counter time, passed). ``urgency`` (e.g. ``latest_starts``): the available
    subtasks are taken least first (earliest-deadline first), ties by their earliest start."""
    n, m = cp.n, cp.m
    p = [cp.dur[i][assign[i]] for i in range(n)]
    if any(x is None for x in p):
        return None, None
    base = evaluate(cp, assign, [[] for _ in range(cp.nmach)])
    if not base.ok:
        return None, None
    s = base.start[:]
    q = assigned_tails(cp, assign)
    dl = cp.deadline
    horizon = cp.horizon * 2
    psucc, wout = cp.psucc, cp.wout
    res = cp.res
    placed = [False] * n
    nxt = [[-1, -1] for _ in range(n)]  # successor on member / resource order once committed
    last = [-1] * cp.nmach
    unplaced_on: list[set[int]] = [set() for _ in range(cp.nmach)]
    for i in range(n):
        unplaced_on[assign[i]].add(i)
        if res[i] >= 0:
            unplaced_on[res[i]].add(i)
    seqs: list[list[int]] = [[] for _ in range(cp.nmach)]
    npred = [len(cp.ppred[i]) for i in range(n)]
    eligible = {i for i in range(n) if npred[i] == 0}
    # windows seen from their source: i -> [(j, D)] with f_j - s_i <= D. Once i is committed, j (not
    # yet committed) is "pending" on its member and resource: nothing committed there before j may
    # finish after j's latest start, min over committed sources of s_i + D - p_j.
    win_from: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for i, j, D in cp.win:
        win_from[i].append((j, D))
    pending: list[set[int]] = [set() for _ in range(cp.nmach)]

    def latest(j: int) -> float:
        L = INF
        for i, D in wsrc[j]:
            if placed[i]:
                x = s[i] + D - p[j]
                if x < L:
                    L = x
        return L

    def fits(k: int, avail, v: int, extra) -> bool:
        """Can the pending subtasks of machine k (plus `extra`: (j, earliest, latest)) still all meet
        their latest starts, run in latest-start order from `avail` (default: when k is free)?"""
        if not pending[k] and not extra:
            return True
        if avail is None:
            avail = s[last[k]] + p[last[k]] if last[k] >= 0 else 0.0
        jobs = [(latest(j), s[j], j) for j in pending[k] if j != v]
        jobs += [(L, e, j) for j, e, L in extra]
        jobs.sort()
        t = avail
        for L, e, j in jobs:
            st = t if t > e else e
            if st > L + EPS:
                return False
            t = st + p[j]
        return True

    wsrc: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for i, j, D in cp.win:
        wsrc[j].append((i, D))

    def propagate(v: int, trail: list) -> bool:
        stack = [v]
        while stack:
            x = stack.pop()
            fx = s[x] + p[x]
            outs = [(y, fx + c) for y, c in psucc[x]]
            outs += [(y, fx + c) for y, c in wout[x]]
            if placed[x]:
                for slot, k in ((0, assign[x]), (1, res[x])):
                    if k < 0:
                        continue
                    y = nxt[x][slot]
                    if y >= 0:
                        outs.append((y, fx))
            for y, t in outs:
                if t > s[y] + EPS:
                    if y == v:  # the new order edges close a positive cycle (all cycles pass through v)
                        return False
                    trail.append((y, s[y]))
                    s[y] = t
                    if t + p[y] > dl[y] + EPS or t > horizon:
                        return False
                    stack.append(y)
        return True

    def est(i: int) -> float:
        t = s[i]
        for k in (assign[i], res[i]):
            if k >= 0 and last[k] >= 0:
                x = s[last[k]] + p[last[k]]
                if x > t:
                    t = x
        return t

    for _step in range(n):
        if not eligible:
            return None, None
        if deadline is not None and time.perf_counter() > deadline:
            return None, None
        if urgency is not None:
            cand = sorted(eligible, key=lambda i: (urgency[i], est(i), i))
        elif rng is None:
            cand = sorted(eligible, key=lambda i: (est(i) - tail_weight * q[i], -q[i], i))
        else:
            noise = greed
            cand = sorted(eligible, key=lambda i: (est(i) - tail_weight * q[i] + noise * rng.random() * p[i], -q[i]))
        done = False
        for last_resort in (False, True):
            if done:
                break
            for v in cand:
                trail: list = []
                km, kr = assign[v], res[v]
                t_v = est(v)
                for j, D in win_from[v]:  # j will come after the last commitment on its member
                    if not placed[j]:
                        x = est(j) + p[j] - D
                        if x > t_v:
                            t_v = x
                blocked = False
                fv = t_v + p[v]
                extra: dict[int, list] = {}
                for j, D in win_from[v]:
                    if not placed[j]:
                        for k in (assign[j], res[j]):
                            if k >= 0:
                                extra.setdefault(k, []).append((j, fv, t_v + D - p[j]))
                for k in (km, kr):
                    if k >= 0 and not fits(k, fv, v, extra.pop(k, ())):
                        blocked = True
                        break
                if not blocked:
                    for k, ex in extra.items():
                        if not fits(k, None, v, ex):
                            blocked = True
                            break
                if blocked and not last_resort:
                    continue
                if t_v > s[v] + EPS:
                    trail.append((v, s[v]))
                    s[v] = t_v
                    if t_v + p[v] > dl[v] + EPS:
                        s[v] = trail.pop()[1]
                        continue
                # commit v: append to its member's and resource's orders
                saved = (last[km], last[kr] if kr >= 0 else -1)
                placed[v] = True
                unplaced_on[km].discard(v)
                if kr >= 0:
                    unplaced_on[kr].discard(v)
                for slot, k in ((0, km), (1, kr)):
                    if k >= 0:
                        if last[k] >= 0:
                            nxt[last[k]][slot] = v
                        last[k] = v
                ok = propagate(v, trail)
                if ok:
                    for k in (km, kr):
                        if k >= 0:
                            seqs[k].append(v)
                    eligible.discard(v)
                    for k in (km, kr):
                        if k >= 0:
                            pending[k].discard(v)
                    for j, _D in win_from[v]:
                        if not placed[j]:
                            pending[assign[j]].add(j)
                            if res[j] >= 0:
                                pending[res[j]].add(j)
                    for w, _c in psucc[v]:
                        npred[w] -= 1
                        if npred[w] == 0:
                            eligible.add(w)
                    done = True
                    break
                # schedulability test failed: undo and evaluate the next available task
                for y, old in reversed(trail):
                    s[y] = old
                placed[v] = False
                unplaced_on[km].add(v)
                if kr >= 0:
                    unplaced_on[kr].add(v)
                for slot, k, prev in ((0, km, saved[0]), (1, kr, saved[1])):
                    if k >= 0:
                        last[k] = prev
                        if prev >= 0:
                            nxt[prev][slot] = -1
        if not done:
            return None, None
    ev = evaluate(cp, assign, seqs)
    if not ev.ok:
        return None, None
    return ev, seqs
