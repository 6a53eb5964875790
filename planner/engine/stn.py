"""Flexible, dispatchable schedules as simple temporal networks (001 section 5; 003 III.E).

Once allocation and orders are fixed, the schedule is an STN over start/finish events: durations
lb <= f - s <= ub (eq. 5), precedence with lags (7), windows (8), deadlines (9), the committed orders
on members and resources (10-13), and the makespan the planner promised. The start window of a
subtask is [earliest, latest] over all consistent executions, from shortest paths to and from the
origin (Bellman-Ford / SPFA). `minimal_network` gives the all-pairs (Floyd-Warshall) form, which is
dispatchable (Muscettola et al., 1998). `Dispatcher` takes execution events; when one leaves the
bounds the network becomes inconsistent and `replan.reschedule` solves the rest again.
"""
from __future__ import annotations

import math

import numpy as np

from .model import Compiled, Problem, Window, compile_problem

INF = math.inf


def build_stn(cp: Compiled, assign, seqs, horizon: float | None) -> tuple[int, list[tuple[int, int, float]]]:
    """Distance graph: edge (u, v, w) means t_v - t_u <= w. Node 0 = origin, 1+2i = s_i, 2+2i = f_i."""
    n = cp.n
    E = []
    S = lambda i: 1 + 2 * i  # noqa: E731
    F = lambda i: 2 + 2 * i  # noqa: E731
    for i in range(n):
        a = assign[i]
        E.append((S(i), F(i), cp.ub[i][a]))
        E.append((F(i), S(i), -cp.lb[i][a]))
        E.append((S(i), 0, -cp.release[i]))
        if cp.deadline[i] < INF:
            E.append((0, F(i), cp.deadline[i]))
        if horizon is not None:
            E.append((0, F(i), horizon))
    for u, v, c in cp.prec:
        E.append((S(v), F(u), -c))
    for i, j, D in cp.win:
        E.append((S(i), F(j), D))
    for seq in seqs:
        for a, b in zip(seq, seq[1:]):
            E.append((S(b), F(a), 0.0))
    return 2 * n + 1, E


def _spfa(N, adj, src) -> list[float] | None:
    dist = [INF] * N
    dist[src] = 0.0
    cnt = [0] * N
    inq = [False] * N
    queue = [src]
    inq[src] = True
    head = 0
    while head < len(queue):
        u = queue[head]; head += 1
        inq[u] = False
        du = dist[u]
        for v, w in adj[u]:
            if du + w < dist[v] - 1e-9:
                dist[v] = du + w
                cnt[v] += 1
                if cnt[v] > N:
                    return None  # negative cycle: inconsistent
                if not inq[v]:
                    inq[v] = True
                    queue.append(v)
        if head > 4096 and head > len(queue) // 2:
            queue = queue[head:]; head = 0
    return dist


def earliest_latest(N, E) -> tuple[list[float], list[float]] | None:
    fwd = [[] for _ in range(N)]
    rev = [[] for _ in range(N)]
    for u, v, w in E:
        fwd[u].append((v, w))
        rev[v].append((u, w))
    d_from = _spfa(N, fwd, 0)   # latest times: dist(0 -> x)
    d_to = _spfa(N, rev, 0)     # earliest times: -dist(x -> 0)
    if d_from is None or d_to is None:
        return None
    return [-x for x in d_to], d_from


def flexible_windows(cp: Compiled, assign, seqs, makespan: float,
                     slack: float = 0.0) -> list[tuple[float, float]] | None:
    """Start window [earliest, latest] of every subtask, keeping the finish within makespan + slack."""
    N, E = build_stn(cp, assign, seqs, makespan + slack + 1e-9)
    r = earliest_latest(N, E)
    if r is None:
        return None
    est, lst = r
    return [(round(est[1 + 2 * i], 9), round(lst[1 + 2 * i], 9)) for i in range(cp.n)]


def minimal_network(N, E) -> np.ndarray | None:
    """All-pairs shortest paths (Floyd-Warshall): the dispatchable minimal STN; None if inconsistent."""
    D = np.full((N, N), np.inf)
    np.fill_diagonal(D, 0.0)
    for u, v, w in E:
        if w < D[u, v]:
            D[u, v] = w
    for k in range(N):
        D = np.minimum(D, D[:, k:k + 1] + D[k:k + 1, :])
    if (np.diag(D) < -1e-9).any():
        return None
    return D


class Dispatcher:
    """Executes a flexible schedule: `record` an event time; `window` gives the allowed start window
    now; a recorded time outside the bounds makes the network inconsistent (`consistent` False),
    which is the signal to reschedule."""

    def __init__(self, problem: Problem, schedule, slack: float = 0.0) -> None:
        self.problem = problem
        self.schedule = schedule
        self.cp = compile_problem(problem)
        cp = self.cp
        midx = {a: k for k, a in enumerate(cp.members)}
        self.assign = [0] * cp.n
        starts = {}
        for a in schedule.assignments:
            i = cp.idx[a.subtask]
            self.assign[i] = midx[a.member]
            starts[i] = a.start
        self.seqs = []
        for name, ids in schedule.orders.items():
            self.seqs.append([cp.idx[t] for t in ids])
        self.N, self.E = build_stn(cp, self.assign, self.seqs, schedule.makespan + slack + 1e-9)
        self.events: dict[tuple[str, str], float] = {}
        self.consistent = True
        self._update()

    def _update(self) -> None:
        E = list(self.E)
        for (sid, kind), t in self.events.items():
            i = self.cp.idx[sid]
            x = 1 + 2 * i if kind == "start" else 2 + 2 * i
            E.append((0, x, t))
            E.append((x, 0, -t))
        r = earliest_latest(self.N, E)
        self.consistent = r is not None
        if r is not None:
            self.est, self.lst = r
        elif not hasattr(self, "est"):  # inconsistent from the start: the schedule's own times, as points
            self.est = self.lst = self._planned_times()

    def _planned_times(self) -> list[float]:
        t = [0.0] * self.N
        for a in self.schedule.assignments:
            i = self.cp.idx[a.subtask]
            t[1 + 2 * i], t[2 + 2 * i] = a.start, a.finish
        return t

    def record(self, subtask: str, kind: str, t: float) -> bool:
        """kind "start" or "finish"; returns whether the schedule still holds."""
        self.events[(subtask, kind)] = float(t)
        self._update()
        return self.consistent

    def window(self, subtask: str) -> tuple[float, float]:
        i = self.cp.idx[subtask]
        return self.est[1 + 2 * i], self.lst[1 + 2 * i]


__all__ = ["flexible_windows", "minimal_network", "Dispatcher", "build_stn", "Window"]
