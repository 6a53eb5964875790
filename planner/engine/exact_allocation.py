"""Exact allocation-first branch and bound for small instances: `allocation_branch_and_bound` (used by
tercio.solve) searches allocations first
(eq. 4: each subtask to one member), depth first under bounds on partial allocations, in iterative
deepening passes on the makespan threshold with a stored frontier; an allocation within the
threshold is sequenced at once (a disjunctive propagation test, the fast sequencer, then the search
of exact_sequence.py with the allocation fixed). Partial allocations are bounded case by case over which members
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

import dataclasses
import heapq
import math
import time
from bisect import bisect_right
from itertools import accumulate, combinations, count

from .allocation import static_heads_tails
from .allocation_bounds import (kth_step, late_options, offload_bound, offload_room, start_delays,
                                allocation_bound)
from .disjunctive import disjunctive_feasible
from .exact_sequence import NO_BUDGET, ExactResult, branch_and_bound
from .model import INF, Compiled, precedence_order
from .sequencer import sequence

QUICK = 0.005  # seconds: first budget of the exact search for an allocation within a pass's threshold
QUICK_NODES = 250  # the same on a budget of work (about 0.005 s of the sequence search on this machine)
PROBES = 4  # allocations cut with the least bounds that are probed after a pass


def allocation_branch_and_bound(cp: Compiled, deadline: float, incumbent: float = INF,
                                integral: bool = True, lower_bound: float = -INF,
                                max_nodes: int | None = None) -> ExactResult:
    """Exact search over (allocation, sequences) for small instances. ``max_nodes``: a budget of work as well,
    its own nodes and those of the sequence searches it runs (each allocation's short search then gets
    QUICK_NODES instead of QUICK seconds), so that what it finds does not depend on the machine's speed."""
    search = _AllocationSearch(cp, deadline, incumbent, integral, lower_bound)
    if max_nodes is not None:
        search.max_nodes = max(1, max_nodes)
    return dataclasses.replace(search.run(), nodes=search.nodes + search.nested)


class _AllocationSearch:
    """The state of one allocation-first search (see allocation_branch_and_bound)."""

    def __init__(self, cp: Compiled, deadline: float, incumbent: float, integral: bool,
                 lower_bound: float) -> None:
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
        delay, first_on = start_delays(cp, head)
        late_opts = late_options(m, first_on, delay, minhead)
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
        found = []
        assign = [-1] * n
        load = [0.0] * m
        hmin = [INF] * m
        pmin = [INF] * m
        path: list[int] = []  # the members given tasks[0], tasks[1], ... at the current node

        abound: dict[tuple, float] = {}
        viable: dict[tuple, bool] = {}
        horizon = 2 * cp.horizon  # the exact search finds no schedule beyond it
        self.n, self.m, self.dur, self.cap, self.step = n, m, dur, cap, step
        self.tol, self.order, self.head, self.tail, self.post = tol, order, head, tail, post
        self.tasks, self.minhead, self.slack, self.offl, self.delay = tasks, minhead, slack, offl, delay
        self.first_on, self.late_opts, self.sizes, self.hrest, self.prest = first_on, late_opts, sizes, hrest, prest
        self.rest, self.found, self.assign, self.load, self.hmin = rest, found, assign, load, hmin
        self.pmin, self.path, self.abound, self.viable, self.horizon = pmin, path, abound, viable, horizon
        self.cp, self.deadline, self.integral, self.lower_bound = cp, deadline, integral, lower_bound
        # what each node of the search reads, in one tuple: one load instead of one per name (the search
        # state lists are changed in place, never replaced)
        self._late_data = (n, m, slack, offl, sizes, hrest, prest, rest, load, hmin, pmin, integral)
        self._node_data = (n, m, late_opts, load, hmin, pmin)
        self._dfs_data = (n, dur, cap, order, head, post, tasks, found, assign, load, hmin, pmin, path, abound, cp,
                          deadline)
        self.best_z, self.best_out = incumbent, None
        self.nodes = 0
        self.nested = 0  # nodes of the sequence searches run for complete allocations
        self.max_nodes = NO_BUDGET
        self.timed_out = False
        self.halt = False
        self.thr = 0.0
        self.lb = 0.0

    def run(self) -> ExactResult:
        n, step, head, tail, found = self.n, self.step, self.head, self.tail, self.found
        path, integral, lower_bound = self.path, self.integral, self.lower_bound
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
        self.lb = T
        self.halt = False
        self.tick = count()
        self.frontier = frontier = [(T, next(self.tick), ())]
        self.leaves = leaves = []  # the complete allocations on the frontier
        probed: set[tuple] = set()
        while frontier and not self.timed_out:
            self.lb = max(self.lb, frontier[0][0])
            if self.lb >= self.best_z - step / 2:
                break
            T = max(T, self.lb)
            self.thr = min(T, self.best_z - step)
            found.clear()
            while frontier and frontier[0][0] <= self.thr + 1e-9 and not (self.halt or self.timed_out):
                self._restore(heapq.heappop(frontier)[2])
                self._dfs(len(path))
            # the allocations whose short search did not finish, best bound first, until the deadline
            for b, al in sorted(found, key=lambda x: x[0]):
                if self.timed_out or self.halt or b > self.thr + 1e-9:
                    break
                if not self._settle(b, al, None):
                    self.timed_out = True
            if self.halt:
                break
            tried = 0
            while leaves and tried < PROBES and not (self.halt or self.timed_out):
                b, key = heapq.heappop(leaves)
                if b <= self.thr + 1e-9 or key in probed:
                    continue  # settled in a pass
                if b > self.best_z - step + 1e-9:
                    break
                probed.add(key)
                tried += 1
                self._settle(b, self._allocation_of(key), QUICK, goal=b, requeue=False)
            if self.halt:
                break
            if not integral:
                T += 0.004 * max(1.0, abs(T))  # a pass per 0.4% of the makespan at most
        out = self.best_out
        if out is None:
            return ExactResult.none(not self.timed_out)
        return ExactResult(out[0], out[1], out[2], not self.timed_out)

    def _above(self, z: float) -> float:
        """The least makespan above z (the next integer with integral data)."""
        integral = self.integral
        return math.floor(z + 1e-6) + 1.0 if integral else z + 2e-9

    def _cut(self, v: float, prefix: tuple) -> None:
        """The node `prefix` is cut with bound v: it joins the frontier that later passes resume.
        With integral data no schedule is shorter than v rounded up."""
        n, integral, frontier, leaves, tick = self.n, self.integral, self.frontier, self.leaves, self.tick
        if integral:
            v = math.ceil(v - 1e-6)
        heapq.heappush(frontier, (v, next(tick), prefix))
        if len(prefix) == n:
            heapq.heappush(leaves, (v, prefix))

    def _late_bound(self, d: int, z: float, late: tuple) -> float:
        """A bound above z on every completion of the partial allocation (d subtasks allocated) in
        case `late` (members starting late, members left idle), or -INF when none exceeds z."""
        n, m, slack, offl, sizes, hrest, prest, rest, load, hmin, pmin, integral = self._late_data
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
            return kth_step(room, n - d)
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
            v, k = offload_bound(offl, d, load, z, slack, late)
            if v > z + 1e-9:
                # the least threshold t that subset k allows: its bound v(t) falls as t grows, so
                # that t lies in (z, v(z)]; bisection closes in on it from below (every t with
                # v(t) > t is ruled out)
                lo, hi = z, v
                if v == INF:  # the outside members have no room at z for what only they can do
                    lo = offload_room(offl, k, d, load, slack, late)
                    if lo == INF:
                        return INF
                    hi = offload_bound(offl, d, load, lo, slack, late, only=k)[0]
                    if hi <= lo + 1e-9:  # subset k allows the threshold where the room appears
                        return math.ceil(lo - 1e-6) if integral else lo
                for _ in range(8):
                    if hi - lo <= (1.0 if integral else 1e-6 * (1.0 + abs(hi))):
                        break
                    t = (lo + hi) / 2
                    if offload_bound(offl, d, load, t, slack, late, only=k)[0] > t + 1e-9:
                        lo = t
                    else:
                        hi = t
                return self._above(lo)
        return -INF

    def _node_bound(self, d: int, z: float) -> float:
        """-INF when the node may hold an allocation with bound <= z, else a bound above z: the
        least over the cases of late and idle members (late_options)."""
        n, m, late_opts, load, hmin, pmin = self._node_data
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
            v = self._late_bound(d, z, late)
            if v == -INF:
                return v
            if v < low:
                low = v
        return low

    def _dfs(self, d: int) -> None:
        n, dur, cap, order, head, post, tasks, found, assign, load, hmin, pmin, path, abound, cp, deadline = \
            self._dfs_data
        self.nodes += 1
        if self.nodes + self.nested >= self.max_nodes or (self.nodes & 1023) == 0 and time.perf_counter() > deadline:
            self.timed_out = True
        if self.timed_out or self.halt:
            return
        z = self.thr
        v = self._node_bound(d, z)
        if v > z + 1e-9:
            self._cut(v, tuple(path))
            return
        if d == n:
            key = tuple(assign)
            b = abound.get(key)
            if b is None:  # complete allocations recur in every later pass: their bound is cached
                b = abound[key] = allocation_bound(cp, assign, order)
            if b > z + 1e-9:
                self._cut(b, tuple(path))
                return
            if not self._settle(b, assign[:], QUICK):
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
                self._cut(v, tuple(path) + (a,))
                continue
            load[a] += da
            hmin[a], pmin[a] = h1, p1
            assign[i] = a
            path.append(a)
            self._dfs(d + 1)
            path.pop()
            load[a] -= da
            hmin[a], pmin[a] = h0, p0
            assign[i] = -1
            if self.timed_out or self.halt:
                return

    def _restore(self, prefix: tuple) -> None:
        """The search state of the node that allocates tasks[k] to prefix[k], k < len(prefix)."""
        n, m, dur, head, post = self.n, self.m, self.dur, self.head, self.post
        tasks, assign, load, hmin, pmin = self.tasks, self.assign, self.load, self.hmin, self.pmin
        path = self.path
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

    def _settle(self, b: float, al: list[int], budget: float | None, goal: float | None = None,
                requeue: bool = True) -> bool:
        """Sequences allocation al (bound b) for a makespan at most `goal` (by default the pass
        threshold, which is below the incumbent): the disjunctive test, the fast sequencer, then the
        exact search for at most `budget` seconds (None: until the deadline). Returns whether the
        search finished. An allocation shown to have no schedule within the goal goes back on the
        frontier with its bound raised above the goal (`requeue`): a later pass tries it again."""
        step, tol, order, tasks, viable = self.step, self.tol, self.order, self.tasks, self.viable
        horizon, cp, deadline, integral = self.horizon, self.cp, self.deadline, self.integral
        now = time.perf_counter()
        left = self.max_nodes - self.nodes - self.nested
        if now > deadline or left <= 0:
            self.timed_out = True
            return False
        goal = self.thr if goal is None else goal
        z0 = self.best_z
        done = True
        if disjunctive_feasible(cp, al, goal, order):
            ev, seqs = sequence(cp, al)  # a quick heuristic order first: sometimes at the bound
            if ev is not None and ev.makespan <= goal + 1e-9:
                self._keep(al, seqs, ev.makespan)
                goal = ev.makespan - step
            if not self.halt and goal >= b - 1e-9:
                if self.max_nodes != NO_BUDGET:  # a budget of work: the short search's share is nodes too
                    dl, nodes = deadline, left if budget is None else min(left, QUICK_NODES)
                else:
                    dl, nodes = (deadline if budget is None else min(deadline, now + budget)), None
                found = branch_and_bound(cp, dl, incumbent=goal + step + tol, integral=integral,
                                         lower_bound=max(self.lb, b), cap=[[a] for a in al], max_nodes=nodes)
                self.nested += found.nodes
                done = found.proven
                if found.assign is not None:
                    self._keep(found.assign, found.seqs, found.makespan)
        if done and requeue and self.best_z == z0 and goal < horizon:
            key = tuple(al)
            if key not in viable:  # once: can the deadlines be met at all?
                viable[key] = disjunctive_feasible(cp, al, INF, order)
            if viable[key]:
                self._cut(self._above(goal), tuple(al[i] for i in tasks))
        return done

    def _keep(self, al: list[int], seqs: list[list[int]], z: float) -> None:
        """A new incumbent: the rest of the pass looks only for better allocations (depth-first
        branch and bound); it is optimal at once when it meets the proven lower bound."""
        step = self.step
        self.best_z = z
        self.best_out = (al, seqs, z)
        self.thr = min(self.thr, z - step)
        if z <= self.lb + 1e-9:
            self.halt = True

    def _allocation_of(self, prefix: tuple) -> list[int]:
        n, tasks = self.n, self.tasks
        al = [-1] * n
        for i, a in zip(tasks, prefix):
            al[i] = a
        return al


__all__ = ["allocation_branch_and_bound"]
