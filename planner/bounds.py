"""The scheduling toolkit's bounds, shared by the kitting scheduler (000 eqs. 15-23) and the engine
(001 eqs. 3-13): a topological order of a precedence DAG, heads and tails (longest paths before and
after a subtask), and the one-machine bound with heads and tails.

One machine (a member, a unary resource) doing jobs j with heads r_j (release), durations p_j and
tails q_j (work that must follow j elsewhere) cannot finish before

    max over job sets J of  min_{j in J} r_j + sum_{j in J} p_j + min_{j in J} q_j        (Carlier)

which is also the makespan of Jackson's preemptive schedule (at every release, run the released job
with the longest tail). Both evaluations are here: ``jackson_preemptive`` (the schedule, O(n log n),
the kitting search's hot path) and ``carlier_bound`` (the formula, the engine's). They agree in exact
arithmetic; each caller keeps the one it had, so that rounding, and with it every search decision,
stays as it was.
"""
from __future__ import annotations

import heapq
from typing import Iterable, Sequence

EPS = 1e-6

Job = tuple[float, float, float]  # (head r, duration p, tail q)


class CycleError(ValueError):
    """The precedence graph has a cycle: no topological order."""


def topological_order(succs: Sequence[Iterable[int]]) -> list[int]:
    """Kahn's algorithm, first in first out from the sources in index order. ``succs[i]``: the direct
    successors of i. On a cycle the order is partial (shorter than the graph): callers that need a DAG
    check its length."""
    n = len(succs)
    indeg = [0] * n
    for out in succs:
        for j in out:
            indeg[j] += 1
    order = [i for i in range(n) if indeg[i] == 0]
    k = 0
    while k < len(order):
        i = order[k]
        k += 1
        for j in succs[i]:
            indeg[j] -= 1
            if indeg[j] == 0:
                order.append(j)
    return order


def heads_tails(order: Sequence[int], succs: Sequence[Sequence[tuple[int, float]]], dur: Sequence[float],
                release: Sequence[float]) -> tuple[list[float], list[float]]:
    """Heads (earliest starts) and tails (own duration included) along precedence edges i -> (j, lag):
    s_j >= s_i + d_i + lag. ``order``: a topological order."""
    n = len(dur)
    head = list(release)
    for u in order:
        for v, c in succs[u]:
            head[v] = max(head[v], head[u] + dur[u] + c)
    tail = [0.0] * n
    for u in reversed(order):
        t = 0.0
        for v, c in succs[u]:
            t = max(t, c + tail[v])
        tail[u] = dur[u] + t
    return head, tail


def member_heads_tails(order: Sequence[int], preds: Sequence[Iterable[int]], succs: Sequence[Iterable[int]],
                       anc: Sequence[int], desc: Sequence[int], dur: Sequence[float], member: Sequence[int],
                       pinned: Sequence[bool]) -> tuple[list[float], list[float]]:
    """Heads and tails (own duration excluded) of a DAG whose nodes each belong to one member doing one
    node at a time, raised by the member's own work: j cannot start before its member has done all
    its own ancestors of j (the least of their heads plus their durations), and likewise after i.
    ``anc``/``desc``: ancestor and descendant bit masks; a ``pinned`` node (in progress) has head 0."""
    n = len(dur)
    bits = lambda mask: [k for k in range(n) if (mask >> k) & 1]  # noqa: E731
    head = [0.0] * n
    for j in order:
        h = 0.0
        for i in preds[j]:
            h = max(h, head[i] + dur[i])
        same = [a for a in bits(anc[j]) if member[a] == member[j]]
        if same:  # the member must do all its own ancestors of j first
            h = max(h, min(head[a] for a in same) + sum(dur[a] for a in same))
        head[j] = 0.0 if pinned[j] else h
    tail = [0.0] * n
    for i in reversed(order):
        t = 0.0
        for j in succs[i]:
            t = max(t, dur[j] + tail[j])
        same = [a for a in bits(desc[i]) if member[a] == member[i]]
        if same:
            t = max(t, sum(dur[a] for a in same) + min(tail[a] for a in same))
        tail[i] = t
    return head, tail


def jackson_preemptive(jobs: list[Job]) -> float:
    """Makespan of Jackson's preemptive schedule of jobs (r, p, q): the one-machine bound. Sorts ``jobs``."""
    nj = len(jobs)
    if nj <= 1:
        if not jobs:
            return 0.0
        r, p, q = jobs[0]
        return r + p + q
    jobs.sort()
    remaining = [p for _, p, _ in jobs]
    heap: list[tuple[float, int]] = []
    push, pop = heapq.heappush, heapq.heappop
    t, k, best = jobs[0][0], 0, 0.0
    while True:
        while k < nj and jobs[k][0] <= t + EPS:
            push(heap, (-jobs[k][2], k))
            k += 1
        if not heap:
            if k >= nj:
                return best
            t = jobs[k][0]
            continue
        negq, j = heap[0]
        run = remaining[j]
        if k < nj and jobs[k][0] - t < run:  # preempted (maybe) at the next release
            run = jobs[k][0] - t
            t += run
            remaining[j] -= run
            if remaining[j] > EPS:
                continue
        else:
            t += run
        pop(heap)
        if t - negq > best:
            best = t - negq


def carlier_bound(jobs: list[Job]) -> float:
    """max over job sets J of min_J r + sum_J p + min_J q for jobs (r, p, q): the one-machine bound by its
    formula (each distinct head r0 with the jobs released from r0 on, longest tail first). Sorts ``jobs``."""
    jobs.sort(key=lambda x: -x[2])
    best = 0.0
    for r0 in {x[0] for x in jobs}:
        c = 0.0
        for r, p, q in jobs:
            if r >= r0:
                c += p
                v = r0 + c + q
                if v > best:
                    best = v
    return best
