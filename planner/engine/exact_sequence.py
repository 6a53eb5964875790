"""Exact branch and bound over orders for small instances (a few members, up to ~20 subtasks).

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
  * every member and unary resource: the preemptive one-machine bound (bounds.carlier_bound) on what remains on it;
  * every set S of members: the subtasks only members of S can do must fit in S's remaining time,
    sum_{a in S} free_a + sum_i min_{a in S} C_i^a <= |S| z (a parallel-machine energy bound).
With integral data a node is pruned when its bound exceeds the incumbent minus one.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from itertools import combinations

from ..bounds import carlier_bound
from .allocation import static_heads_tails
from .graph import EPS, evaluate
from .model import INF, Compiled, precedence_order


@dataclass(frozen=True)
class ExactResult:
    """What an exact search found: an allocation and its orders (per member, then per unary resource)
    with their makespan, or None for all three when it found nothing better than its incumbent.
    ``proven``: the search finished, so the result (or else the incumbent) is optimal."""

    assign: list[int] | None
    seqs: list[list[int]] | None
    makespan: float | None
    proven: bool
    nodes: int = 0  # nodes the search expanded (its budget of work, see ``max_nodes``)

    @staticmethod
    def none(proven: bool) -> "ExactResult":
        return ExactResult(None, None, None, proven)


NO_BUDGET = 1 << 62  # max_nodes without a budget of work: the deadline alone stops a search


def small_enough(cp: Compiled) -> bool:
    return cp.n <= 24 and cp.m <= 4


def branch_and_bound(cp: Compiled, deadline: float, incumbent: float = INF, integral: bool = True,
                     lower_bound: float = -INF, cap: list[list[int]] | None = None,
                     max_nodes: int | None = None) -> ExactResult:
    """The best schedule better than ``incumbent`` (none if there is none, or none was found by
    ``deadline``); ``cap``: each subtask's capable members, by default the problem's (one each: the
    allocation is fixed). ``max_nodes``: a budget of work as well (a lockstep session's, so that what the
    search finds does not depend on the machine's speed; the deadline then only guards against a hang)."""
    search = _SequenceSearch(cp, deadline, incumbent, integral, lower_bound, cap)
    if max_nodes is not None:
        search.max_nodes = max(1, max_nodes)
    return dataclasses.replace(search.run(), nodes=search.nodes)


class _SequenceSearch:
    """The state of one search over member and resource orders (see the module docstring)."""

    def __init__(self, cp: Compiled, deadline: float, incumbent: float, integral: bool, lower_bound: float,
                 cap: list[list[int]] | None) -> None:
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
        self.n, self.m, self.nmach, self.dur, self.cap = n, m, nmach, dur, cap
        self.res, self.mind, self.dl, self.head, self.tail = res, mind, dl, head, tail
        self.post, self.psucc, self.ppred, self.wout, self.horizon = post, psucc, ppred, wout, horizon
        self.step, self.linked, self.subsets, self.res_tasks, self.topo = step, linked, subsets, res_tasks, topo
        self.machines, self.groups = machines, groups
        self.deadline, self.lower_bound, self.cp = deadline, lower_bound, cp
        self.incumbent = incumbent
        self.best_z, self.best_assign, self.best_seqs = incumbent, None, None
        self.nodes = 0
        self.max_nodes = NO_BUDGET
        self.timed_out = False
        self.assign = [-1] * n
        self.p: list[float | None] = [None] * n  # exact duration once placed
        self.nxt = [[-1, -1] for _ in range(n)]
        self.last = [-1] * nmach
        self.seqs: list[list[int]] = [[] for _ in range(nmach)]
        self.npred = [len(ppred[i]) for i in range(n)]
        # what each step of the search reads, in one tuple: one load instead of one per name (the search
        # state lists are changed in place, never replaced)
        self._propagate_data = (mind, dl, psucc, wout, horizon, self.p, self.nxt)
        self._bound_data = (nmach, dur, cap, res, post, psucc, topo, machines, groups, self.p, self.last)
        self._dfs_data = (n, nmach, dur, cap, res, dl, post, psucc, step, linked, self.assign, self.p, self.nxt,
                          self.last, self.seqs, self.npred, deadline, lower_bound)

    def run(self) -> ExactResult:
        n, cp, head, tail, mind, dl, step = self.n, self.cp, self.head, self.tail, self.mind, self.dl, self.step
        s0 = [max(cp.release[i], head[i]) for i in range(n)]
        for i in range(n):
            if s0[i] + mind[i] > dl[i] + EPS:
                return ExactResult.none(True)
        root_lb = max(s0[i] + tail[i] for i in range(n))
        if root_lb > self.incumbent - step:
            return ExactResult.none(True)
        s = s0[:]
        for i in range(n):
            if not self._propagate(s, i):
                return ExactResult.none(True)
        self._dfs(s, [i for i in range(n) if self.npred[i] == 0], 0, (-1, -1))
        if self.best_assign is None:
            return ExactResult.none(not self.timed_out)
        ev = evaluate(cp, self.best_assign, self.best_seqs)
        if not ev.ok:  # cannot happen: the search state is the least solution of the same network
            return ExactResult.none(False)
        return ExactResult(self.best_assign, self.best_seqs, ev.makespan, not self.timed_out)

    def _propagate(self, s: list[float], v: int) -> bool:
        mind, dl, psucc, wout, horizon, p, nxt = self._propagate_data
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

    def _bound(self, s: list[float], placed_count: int) -> float:
        nmach, dur, cap, res, post, psucc, topo, machines, groups, p, last = self._bound_data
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
        # every member and resource: the one-machine bound (carlier_bound) on what remains on it
        for k, tasks, md in machines:
            f0 = fin[k]
            items = [(h[i] if h[i] > f0 else f0, md[i], post[i]) for i in tasks if p[i] is None]
            if items:
                t = carlier_bound(items)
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

    def _dfs(self, s: list[float], eligible: list[int], placed_count: int, prev: tuple[int, int]) -> None:
        (n, nmach, dur, cap, res, dl, post, psucc, step, linked, assign, p, nxt, last, seqs, npred, deadline,
         lower_bound) = self._dfs_data
        self.nodes += 1
        if self.nodes >= self.max_nodes or (self.nodes & 255) == 0 and time.perf_counter() > deadline:
            self.timed_out = True
        if self.timed_out:
            return
        if placed_count == n:
            z = max(s[i] + p[i] for i in range(n))
            if z < self.best_z - step or self.best_assign is None and z <= self.best_z - step:
                self.best_z = z
                self.best_assign = assign[:]
                self.best_seqs = [list(q) for q in seqs]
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
            if t + dur[v][a] + post[v] > self.best_z - step:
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
            ok = self._propagate(s2, v)
            if ok and self._bound(s2, placed_count + 1) <= self.best_z - step:
                el2 = [w for w in eligible if w != v]
                for w, _c in psucc[v]:
                    npred[w] -= 1
                    if npred[w] == 0:
                        el2.append(w)
                self._dfs(s2, el2, placed_count + 1, (v, a))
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
            if self.timed_out or self.best_z <= lower_bound + 1e-9:
                return


__all__ = ["ExactResult", "NO_BUDGET", "branch_and_bound", "small_enough"]
