"""Scheduling MILP of tau_new (000_e3b834a61fe2d239.txt, eqs. 5-9 and Appendix B, eqs. 15-23), with HiGHS.

    min z                                                                                         (15)
    s_j >= f_i                          for every precedence edge i -> j of tau_new               (16)
    s_i >= f_j - M_ij (1 - o_ij),  s_j >= f_i - M_ji o_ij    per member, pairs of unordered nodes (17-20)
    s_i <= M b_i (i in V),  sum_{i in V} b_i <= |V| - 1      the robot starts one of V at time 0  (21-22)
    z >= f_i                                                                                      (23)
with f_i = s_i + d_i (eq. 8).

The naive model (M = sum of durations, an order binary for every same-member pair) is far too slow
(/work/shared/DESIGN.md). This one is strengthened as follows; every item keeps all schedules of makespan <= UB,
so it keeps an optimal one:
  * heads r_i and tails q_i (longest precedence paths, raised by the member's own predecessors/successors),
    giving time windows r_i <= s_i <= UB - q_i - d_i, and z >= s_i + d_i + q_i in place of z >= f_i;
  * UB from the best of several list schedules improved by local search (also the warm start, and the previous
    step's member orders as one candidate);
  * an order binary only for same-member pairs not ordered by precedence (two nodes of one workspace chain are
    almost always ordered); pairs whose windows cannot overlap in one order are fixed; M_ij from the windows;
  * monotonicity of order binaries along chains: if i precedes i' (same member) then "i' before j" implies
    "i before j" (o_{i'j} <= o_{ij}), and likewise on the other side;
  * z >= max(critical path bound, Jackson preemptive one-member bound with heads and tails);
  * identical workspaces (same node structure, members and durations) are ordered by the start of their first
    node (symmetry breaking);
  * if the list schedule already meets the lower bound, it is optimal and no MILP is built.
Since the exact branch and bound of planner/kitting_bnb.py proves most steps in milliseconds, it runs first
(after a lighter heuristic); the MILP only gets the time or node budget the search leaves. The search runs on
the time-reversed problem first (s'_i = C - f_i: every edge turned round, the robot's V node of eqs. 21-22 and a
subtask in progress last on their member), then forward on what budget is left; see _exact_search.
"""

from __future__ import annotations

import heapq
import random
import time
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from .highs_milp import RowBuilder, solve_milp
from .kitting_bnb import branch_and_bound
from protocols.kitting import ASSIGN, HUMAN, ROBOT, ScheduledTask

EPS = 1e-6


@dataclass(frozen=True)
class ScheduleParams:
    """Solver settings (all *chosen* here; the paper only says "a time limit" and "warm start")."""

    time_limit_s: float = 0.08
    node_limit: int | None = None  # set for reproducible runs (lockstep): stop on work, not on time
    heuristic_restarts: int = 20  # random priority weightings besides the fixed ones
    local_search_passes: int = 30
    perturbation_iters: int = 40  # priority-space search steps after the list schedules
    seed: int = 0
    # exact branch and bound (planner/kitting_bnb.py) after the heuristic; with node_limit set it stops after
    # node_limit * bnb_nodes_per_limit_node search nodes (deterministic), otherwise at time_limit_s
    use_bnb: bool = True
    bnb_nodes_per_limit_node: int = 20
    # the search's budget (nodes or time): bnb_forward_probe of it for a short forward search, bnb_reverse_share
    # of the rest for the time-reversed problem, the remainder forward again (see _exact_search; share 0: forward only)
    bnb_forward_probe: float = 0.1
    bnb_reverse_share: float = 0.8
    tie_break_nodes: int = 0  # (0: off) search for an equally good schedule whose robot starts with a physical subtask
    milp_fallback: bool = True  # the MILP on what time the branch and bound leaves (not after a node budget)


@dataclass(frozen=True)
class ScheduleEntry:
    kind: str
    subtask: int
    member: str
    start: float
    finish: float


@dataclass(frozen=True)
class ScheduleResult:
    feasible: bool
    entries: tuple[ScheduleEntry, ...]  # aligned with the tau_new nodes
    makespan: float
    lower_bound: float
    proven_optimal: bool
    status: str  # "bound" (heuristic met the lower bound), "optimal", "time_limit", "infeasible", "empty"
    solve_s: float
    heuristic_makespan: float
    milp_s: float = 0.0
    n_order_binaries: int = 0
    sequences: dict[str, tuple[tuple[str, int], ...]] = field(default_factory=dict)  # member -> node keys


class _Instance:
    """Precomputed structure of tau_new: DAG, ancestors, heads, tails, V."""

    def __init__(self, nodes: Sequence[ScheduledTask], robot_must_start: bool) -> None:
        self.nodes = tuple(nodes)
        n = self.n = len(nodes)
        self.d = [float(nd.duration) for nd in nodes]
        self.member = [0 if nd.member == HUMAN else 1 for nd in nodes]
        self.preds: list[set[int]] = [set(nd.preds) for nd in nodes]
        for m in (0, 1):
            prog = [i for i in range(n) if nodes[i].in_progress and self.member[i] == m]
            if len(prog) > 1:
                raise ValueError("a member can have at most one subtask in progress")
            if prog:  # everything else of that member comes after the one in progress
                for j in range(n):
                    if self.member[j] == m and j != prog[0]:
                        self.preds[j].add(prog[0])
        self.in_progress = [nd.in_progress for nd in nodes]
        self.topo = self._toposort()
        self.succs: list[set[int]] = [set() for _ in range(n)]
        for j in range(n):
            for i in self.preds[j]:
                self.succs[i].add(j)
        self._closure()
        robot_busy = any(self.in_progress[i] and self.member[i] == 1 for i in range(n))
        self.V = (
            [i for i in range(n) if self.member[i] == 1 and not self.preds[i]]
            if robot_must_start and not robot_busy
            else []
        )
        self._heads_tails()

    def _toposort(self) -> list[int]:
        indeg = [len(p) for p in self.preds]
        succ: list[list[int]] = [[] for _ in range(self.n)]
        for j, ps in enumerate(self.preds):
            for i in ps:
                succ[i].append(j)
        order = [i for i in range(self.n) if indeg[i] == 0]
        k = 0
        while k < len(order):
            i = order[k]
            k += 1
            for j in succ[i]:
                indeg[j] -= 1
                if indeg[j] == 0:
                    order.append(j)
        if len(order) != self.n:
            raise ValueError("tau_new precedence graph has a cycle")
        return order

    def _closure(self) -> None:
        n = self.n
        anc = [0] * n
        for j in self.topo:
            a = 0
            for i in self.preds[j]:
                a |= anc[i] | (1 << i)
            anc[j] = a
        desc = [0] * n
        for i in reversed(self.topo):
            dsc = 0
            for j in self.succs[i]:
                dsc |= desc[j] | (1 << j)
            desc[i] = dsc
        self.anc, self.desc = anc, desc

    def comparable(self, i: int, j: int) -> bool:
        return bool((self.anc[j] >> i) & 1 or (self.anc[i] >> j) & 1)

    def _heads_tails(self) -> None:
        n, d, mem = self.n, self.d, self.member
        bits = lambda mask: [k for k in range(n) if (mask >> k) & 1]  # noqa: E731
        head = [0.0] * n
        for j in self.topo:
            h = 0.0
            for i in self.preds[j]:
                h = max(h, head[i] + d[i])
            same = [a for a in bits(self.anc[j]) if mem[a] == mem[j]]
            if same:  # the member must do all its own ancestors of j first
                h = max(h, min(head[a] for a in same) + sum(d[a] for a in same))
            head[j] = 0.0 if self.in_progress[j] else h
        tail = [0.0] * n
        for i in reversed(self.topo):
            t = 0.0
            for j in self.succs[i]:
                t = max(t, d[j] + tail[j])
            same = [a for a in bits(self.desc[i]) if mem[a] == mem[i]]
            if same:
                t = max(t, sum(d[a] for a in same) + min(tail[a] for a in same))
            tail[i] = t
        self.head, self.tail = head, tail
        lb = max((head[i] + d[i] + tail[i] for i in range(n)), default=0.0)
        for m in (0, 1):
            jobs = [i for i in range(n) if mem[i] == m]
            if jobs:
                lb = max(lb, jackson_preemptive_bound([head[i] for i in jobs], [d[i] for i in jobs],
                                                       [tail[i] for i in jobs]))
        self.lb = lb

    # -- evaluation of member sequences ------------------------------------------------------------------
    def evaluate(self, seqs: Sequence[Sequence[int]]) -> tuple[float, list[float]] | None:
        """Earliest starts for fixed member sequences (semi-active schedule); None if they contradict precedence."""
        n, d = self.n, self.d
        prev_on = [-1] * n
        for seq in seqs:
            for a, b in zip(seq, seq[1:]):
                prev_on[b] = a
        if self.V:
            rseq = seqs[1]
            if not rseq or rseq[0] not in self.V:
                return None
        indeg = [len(self.preds[j]) + (1 if prev_on[j] >= 0 and prev_on[j] not in self.preds[j] else 0)
                 for j in range(n)]
        next_on = [-1] * n
        for j in range(n):
            if prev_on[j] >= 0:
                next_on[prev_on[j]] = j
        start = [0.0] * n
        stack = [j for j in range(n) if indeg[j] == 0]
        done = 0
        while stack:
            i = stack.pop()
            done += 1
            f = start[i] + d[i]
            for j in self.succs[i]:
                if start[j] < f:
                    start[j] = f
                indeg[j] -= 1
                if indeg[j] == 0:
                    stack.append(j)
            j = next_on[i]
            if j >= 0 and i not in self.preds[j]:
                if start[j] < f:
                    start[j] = f
                indeg[j] -= 1
                if indeg[j] == 0:
                    stack.append(j)
        if done != n:
            return None
        return max((start[i] + d[i] for i in range(n)), default=0.0), start


def jackson_preemptive_bound(release: Sequence[float], dur: Sequence[float], tail: Sequence[float]) -> float:
    """Optimal makespan of the preemptive one-machine problem with heads and tails (a lower bound)."""
    jobs = sorted(range(len(release)), key=lambda k: release[k])
    remaining = list(dur)
    heap: list[tuple[float, int]] = []
    t, k, best = 0.0, 0, 0.0
    while k < len(jobs) or heap:
        if not heap:
            t = max(t, release[jobs[k]])
        while k < len(jobs) and release[jobs[k]] <= t + EPS:
            heapq.heappush(heap, (-tail[jobs[k]], jobs[k]))
            k += 1
        _, j = heap[0]
        next_release = release[jobs[k]] if k < len(jobs) else float("inf")
        run = min(remaining[j], next_release - t)
        t += run
        remaining[j] -= run
        if remaining[j] <= EPS:
            heapq.heappop(heap)
            best = max(best, t + tail[j])
    return best


# -- heuristic: list schedules + local search ------------------------------------------------------------
def _list_schedule(inst: _Instance, priority: Sequence[float], earliest_first: bool) -> list[list[int]]:
    """Serial schedule generation. ``earliest_first``: pick the eligible node that can start first (ties by
    priority); otherwise pick the highest-priority eligible node."""
    n, d, mem = inst.n, inst.d, inst.member
    missing = [len(p) for p in inst.preds]
    ready_at = [0.0] * n
    free = [0.0, 0.0]
    started = [False, False]
    eligible = {i for i in range(n) if missing[i] == 0}
    seqs: list[list[int]] = [[], []]
    vset = set(inst.V)
    while eligible:
        cand = eligible
        if vset and not started[1]:
            cand = {i for i in eligible if mem[i] == 0 or i in vset}
        if earliest_first:
            i = min(cand, key=lambda k: (max(ready_at[k], free[mem[k]]), -priority[k], k))
        else:
            i = max(cand, key=lambda k: (priority[k], -k))
        m = mem[i]
        s = max(ready_at[i], free[m])
        free[m] = s + d[i]
        started[m] = True
        seqs[m].append(i)
        eligible.discard(i)
        for j in inst.succs[i]:
            ready_at[j] = max(ready_at[j], s + d[i])
            missing[j] -= 1
            if missing[j] == 0:
                eligible.add(j)
    return seqs


def _local_search(inst: _Instance, seqs: list[list[int]], value: float, passes: int) -> tuple[float, list[list[int]]]:
    """First-improvement adjacent swaps and one-step insertions within each member's sequence."""
    best = value
    for _ in range(passes):
        improved = False
        for m in (0, 1):
            seq = seqs[m]
            for k in range(len(seq) - 1):
                a, b = seq[k], seq[k + 1]
                if inst.comparable(a, b):
                    continue
                seq[k], seq[k + 1] = b, a
                ev = inst.evaluate(seqs)
                if ev is not None and ev[0] < best - EPS:
                    best = ev[0]
                    improved = True
                else:
                    seq[k], seq[k + 1] = a, b
        if not improved:
            break
    return best, seqs


def _heuristic(inst: _Instance, params: ScheduleParams, previous: Sequence[Sequence[int]] | None):
    """Best of many list schedules, then local search. Priorities are weighted sums of node features: the
    critical-path tail, the work of the bottleneck member (the one with more load) that the node unlocks, the
    other member's work it unlocks, and an early head; a few fixed weightings, then seeded random ones. Stops
    as soon as a schedule meets the lower bound."""
    n, d = inst.n, inst.d
    load = [sum(d[i] for i in range(n) if inst.member[i] == m) for m in (0, 1)]
    bott = 0 if load[0] > load[1] else 1
    feats = []
    for i in range(n):
        desc_b = desc_o = 0.0
        for j in range(n):
            if (inst.desc[i] >> j) & 1:
                if inst.member[j] == bott:
                    desc_b += d[j]
                else:
                    desc_o += d[j]
        feats.append((inst.tail[i] + d[i], desc_b, desc_o, -inst.head[i]))
    weights: list[tuple[float, ...]] = [(1, 0, 0, 0), (0, 1, 0, 0), (1, 1, 0, 0), (0.1, 1, 0, 0), (1, 0.5, 0, 0.2)]
    rng = random.Random(params.seed)
    weights += [tuple(rng.random() for _ in range(4)) for _ in range(params.heuristic_restarts)]
    best_val, best_seqs = float("inf"), None
    best_prio: list[float] | None = None

    def consider(seqs, prio=None) -> bool:
        nonlocal best_val, best_seqs, best_prio
        ev = inst.evaluate(seqs)
        if ev is not None and ev[0] < best_val - EPS:
            best_val, best_seqs = ev[0], [list(x) for x in seqs]
            if prio is not None:
                best_prio = list(prio)
        return best_val <= inst.lb + EPS

    if previous is not None:
        rank = {i: r for seq in previous for r, i in enumerate(seq)}
        if consider(_list_schedule(inst, [-rank.get(i, 1e9) for i in range(n)], earliest_first=False)):
            return best_val, best_seqs
    for w in weights:
        prio = [w[0] * f[0] + w[1] * f[1] + w[2] * f[2] + w[3] * f[3] for f in feats]
        if consider(_list_schedule(inst, prio, earliest_first=True), prio):
            return best_val, best_seqs
        if consider(_list_schedule(inst, prio, earliest_first=False)):
            return best_val, best_seqs
    # search in priority space around the best earliest-first priorities: a change of one priority moves
    # nodes of both members at once, which single-sequence swaps cannot do
    if best_prio is not None:
        sigma = 0.6 * (sum(d) / max(n, 1))
        cur = best_prio
        cur_val = inst.evaluate(_list_schedule(inst, cur, earliest_first=True))[0]
        for _ in range(params.perturbation_iters):
            cand = [x + rng.gauss(0.0, sigma) for x in cur]
            seqs = _list_schedule(inst, cand, earliest_first=True)
            ev = inst.evaluate(seqs)
            if ev is not None and ev[0] <= cur_val + EPS:
                if ev[0] < cur_val - EPS or rng.random() < 0.5:  # accept sideways moves half the time
                    cur = cand
                cur_val = min(cur_val, ev[0])
                if consider(seqs):
                    return best_val, best_seqs
    if best_seqs is not None:
        best_val, best_seqs = _local_search(inst, best_seqs, best_val, params.local_search_passes)
    return best_val, best_seqs


# -- the MILP --------------------------------------------------------------------------------------------
def _component_classes(inst: _Instance) -> list[list[list[int]]]:
    """Groups of identical connected components (workspaces), each component as its node list."""
    n = inst.n
    parent = list(range(n))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for j, nd in enumerate(inst.nodes):
        for i in nd.preds:  # original precedence only, not the in-progress edges
            parent[find(i)] = find(j)
    comps: dict[int, list[int]] = {}
    for i in range(n):
        comps.setdefault(find(i), []).append(i)
    by_sig: dict[tuple, list[list[int]]] = {}
    for comp in comps.values():
        if any(inst.in_progress[i] for i in comp):
            continue
        loc = {g: k for k, g in enumerate(comp)}
        sig = tuple(
            (inst.nodes[g].kind, inst.member[g], round(inst.d[g], 9), tuple(sorted(loc[p] for p in inst.nodes[g].preds)))
            for g in comp
        )
        by_sig.setdefault(sig, []).append(comp)
    return [cl for cl in by_sig.values() if len(cl) > 1]


def _relabel_for_symmetry(classes, seqs, start):
    """Permute identical components of a schedule so that their first nodes start in component order."""
    mapping = {}
    for cl in classes:
        order = sorted(range(len(cl)), key=lambda c: (start[cl[c][0]], c))
        for target, src in zip(cl, (cl[c] for c in order)):
            for g_t, g_s in zip(target, src):
                mapping[g_s] = g_t
    if not mapping:
        return seqs
    return [[mapping.get(i, i) for i in seq] for seq in seqs]


def _solve_milp(inst: _Instance, ub: float, seqs: list[list[int]], params: ScheduleParams, t_left: float):
    n, d, head, tail, mem = inst.n, inst.d, inst.head, inst.tail, inst.member
    lst = [ub - tail[i] - d[i] for i in range(n)]
    # pairs of the same member with no precedence order; fix those the windows decide
    extra_prec: list[tuple[int, int]] = []
    pairs: list[tuple[int, int]] = []
    for m in (0, 1):
        nm = [i for i in range(n) if mem[i] == m]
        for x in range(len(nm)):
            for y in range(x + 1, len(nm)):
                i, j = nm[x], nm[y]
                if inst.comparable(i, j):
                    continue
                i_first_ok = head[i] + d[i] <= lst[j] + EPS  # i can precede j
                j_first_ok = head[j] + d[j] <= lst[i] + EPS
                if i_first_ok and not j_first_ok:
                    extra_prec.append((i, j))
                elif j_first_ok and not i_first_ok:
                    extra_prec.append((j, i))
                elif i_first_ok and j_first_ok:
                    pairs.append((i, j))
                else:
                    return None  # no schedule within UB keeps them apart: cannot happen with a valid UB
    classes = _component_classes(inst)
    ev = inst.evaluate(seqs)
    seqs = _relabel_for_symmetry(classes, seqs, ev[1])
    ev = inst.evaluate(seqs)
    warm_start_vals = ev[1] if ev is not None else None
    pos = {i: r for seq in seqs for r, i in enumerate(seq)}

    n_o = len(pairs)
    use_v = len(inst.V) > 1
    n_b = len(inst.V) if use_v else 0
    zi = n
    oi0 = n + 1
    bi0 = oi0 + n_o
    ncol = bi0 + n_b
    cost = np.zeros(ncol)
    cost[zi] = 1.0
    lo = np.zeros(ncol)
    hi = np.ones(ncol)
    lo[:n] = head
    hi[:n] = lst
    for i in range(n):
        if inst.in_progress[i]:
            lo[i] = hi[i] = 0.0
    if len(inst.V) == 1:
        hi[inst.V[0]] = 0.0  # eqs. 21-22 with |V| = 1
    lo[zi], hi[zi] = inst.lb, ub
    integer = np.zeros(ncol, dtype=bool)
    integer[oi0:] = True
    rows = RowBuilder()
    # eq. 16 precedence (and fixed orders): s_j - s_i >= d_i
    edges = [(i, j) for j in range(n) for i in inst.preds[j]] + extra_prec
    if edges:
        e = np.array(edges)
        rows.add_block(np.stack([e[:, 1], e[:, 0]], 1), np.tile([1.0, -1.0], (len(e), 1)),
                       np.array([d[i] for i, _ in edges]), np.full(len(e), np.inf))
    # eq. 23 with tails: z - s_i >= d_i + q_i
    idx = np.stack([np.full(n, zi), np.arange(n)], 1)
    rows.add_block(idx, np.tile([1.0, -1.0], (n, 1)), np.array([d[i] + tail[i] for i in range(n)]), np.full(n, np.inf))
    # eqs. 17-20 disjunctions with window big-Ms; o = 1 means i before j
    if pairs:
        p = np.array(pairs)
        pi, pj = p[:, 0], p[:, 1]
        oc = oi0 + np.arange(n_o)
        dd = np.array(d)
        hh = np.array(head)
        ll = np.array(lst)
        m_ij = ll[pi] + dd[pi] - hh[pj]  # i before j relaxed when o = 0
        m_ji = ll[pj] + dd[pj] - hh[pi]
        # s_j - s_i - M_ij o >= d_i - M_ij
        rows.add_block(np.stack([pj, pi, oc], 1), np.stack([np.ones(n_o), -np.ones(n_o), -m_ij], 1),
                       dd[pi] - m_ij, np.full(n_o, np.inf))
        # s_i - s_j + M_ji o >= d_j
        rows.add_block(np.stack([pi, pj, oc], 1), np.stack([np.ones(n_o), -np.ones(n_o), m_ji], 1),
                       dd[pj], np.full(n_o, np.inf))
        # monotonicity along same-member precedence: o(i' before j) <= o(i before j) when i -> i'
        pair_col = {}
        for k, (i, j) in enumerate(pairs):
            pair_col[(i, j)] = (oc[k], 1)  # literal "i before j" is o
            pair_col[(j, i)] = (oc[k], -1)  # literal "j before i" is 1 - o
        same_succ = _nearest_same_member_successors(inst)
        for (i, j) in pairs:
            for a, b in ((i, j), (j, i)):
                # a before b  =>  every same-member ancestor of a is before b ; expressed via nearest successors
                for a2 in same_succ[a]:
                    if (a2, b) in pair_col:
                        _add_implication(rows, pair_col[(a2, b)], pair_col[(a, b)])
                for b2 in same_succ[b]:
                    if (a, b2) in pair_col:
                        _add_implication(rows, pair_col[(a, b)], pair_col[(a, b2)])
    # eqs. 21-22
    if use_v:
        for k, i in enumerate(inst.V):
            rows.add([i, bi0 + k], [1.0, -max(lst[i], 0.0)], hi=0.0)
        rows.add(list(range(bi0, bi0 + n_b)), np.ones(n_b), hi=n_b - 1)
    # symmetry breaking between identical workspaces
    for cl in classes:
        for a, b in zip(cl, cl[1:]):
            rows.add([a[0], b[0]], [1.0, -1.0], hi=0.0)
    warm = None
    if warm_start_vals is not None:
        warm = np.zeros(ncol)
        warm[:n] = warm_start_vals
        warm[zi] = max(ev[0], inst.lb)
        for k, (i, j) in enumerate(pairs):
            warm[oi0 + k] = 1.0 if pos[i] < pos[j] else 0.0
        for k, i in enumerate(inst.V if use_v else []):
            warm[bi0 + k] = 0.0 if warm_start_vals[i] <= EPS else 1.0
    res = solve_milp(cost, lo, hi, integer, *rows.arrays(), time_limit_s=t_left, warm_start=warm,
                     node_limit=params.node_limit)
    return res, n_o


def _nearest_same_member_successors(inst: _Instance) -> list[list[int]]:
    """For each node, its same-member descendants with no same-member node between (transitivity does the rest)."""
    n, mem = inst.n, inst.member
    out: list[list[int]] = []
    for i in range(n):
        ds = [j for j in range(n) if mem[j] == mem[i] and (inst.desc[i] >> j) & 1]
        out.append([j for j in ds if not any((inst.desc[c] >> j) & 1 for c in ds if c != j)])
    return out


def _add_implication(rows: RowBuilder, lit_a, lit_b) -> None:
    """lit_a <= lit_b for literals (col, sign): sign 1 -> x, sign -1 -> 1 - x."""
    (ca, sa), (cb, sb) = lit_a, lit_b
    # value(lit) = x if s = 1 else 1 - x ;  lit_a - lit_b <= 0
    const = (0 if sa == 1 else 1) - (0 if sb == 1 else 1)
    if ca == cb:
        return
    rows.add([ca, cb], [float(sa), float(-sb)], hi=-const)


def _reversed_instance(inst: _Instance, last: int | None) -> _Instance:
    """The time-reversed problem: every edge (the in-progress ones included) turned round, so that a schedule
    of makespan C maps to one of makespan C (s'_i = C - f_i). A node that must be first on its member (in
    progress, or ``last``: the robot's V node of eqs. 21-22 chosen to start at 0) must be last there."""
    n = inst.n
    preds = [set(inst.succs[i]) for i in range(n)]
    if last is not None:
        m = inst.member[last]
        for j in range(n):
            if j != last and inst.member[j] == m:
                preds[last].add(j)
    rnodes = tuple(ScheduledTask(nd.kind, nd.subtask, nd.member, nd.duration, tuple(sorted(preds[i])), False)
                   for i, nd in enumerate(inst.nodes))
    return _Instance(rnodes, robot_must_start=False)


def _exact_search(inst: _Instance, ub: float, seqs: list[list[int]], params: ScheduleParams,
                  budget: int | None, deadline: float) -> tuple[float, list[list[int]], bool]:
    """Exact branch and bound: a short forward probe (``bnb_forward_probe`` of the budget), the time-reversed
    problem (``bnb_reverse_share`` of the rest), then the forward problem again on what is left.

    The chronological search proves the start of a schedule quickly and its end slowly (there the lower bounds
    ignore how the members wait for each other); in kitting the tight part is usually the end (chains of
    assignments alternating with the human's placements), so the reversed problem, whose start is that end,
    is usually proven with far fewer nodes (on the benchmark's steps about twelve times fewer in all); a few steps
    are the other way round, hence the forward searches around it (the probe also keeps the forward search's
    choice among equally good schedules on the many steps it proves at once). Every search is exact, each
    starts from the best incumbent so far, and any one that finishes proves the optimum. With eqs. 21-22 the reversed problem is solved once per V node forced to start at 0 (last in
    reversed time), the optimum being the best of those; the V nodes are taken by increasing root bound, and
    one whose bound reaches the incumbent needs no search. Returns (value, sequences, proven)."""
    t_start = time.perf_counter()
    span = max(0.0, deadline - t_start)
    used = 0
    probe, share = params.bnb_forward_probe, params.bnb_reverse_share
    phases = []
    if share > 0.0 and probe > 0.0:
        phases.append(("fwd", probe))
    if share > 0.0:
        phases.append(("rev", probe + (1.0 - probe) * share))
    if share < 1.0:
        phases.append(("fwd", 1.0))
    rev_order = None
    for kind, upto in phases:
        b_end = None if budget is None else max(1, int(budget * upto))
        t_end = t_start + span * upto
        if (b_end is not None and used >= b_end) or time.perf_counter() >= t_end:
            continue
        if kind == "fwd":
            r = branch_and_bound(inst.d, inst.member, [sorted(p) for p in inst.preds], inst.topo, inst.tail,
                                 inst.V, ub, root_lb=inst.lb, node_budget=None if b_end is None else b_end - used,
                                 deadline=t_end)
            used += r.nodes
            if r.seqs is not None:
                ev = inst.evaluate(r.seqs)
                if ev is not None and ev[0] < ub - EPS:
                    ub, seqs = ev[0], r.seqs
            if r.proven:
                return ub, seqs, True
            continue
        if rev_order is None:
            first = seqs[1][0] if seqs[1] else None
            rev_order = sorted(((_reversed_instance(inst, v), v) for v in (inst.V or [None])),
                               key=lambda x: (x[0].lb, x[1] != first))
        proven_all = True
        for k, (ri, v) in enumerate(rev_order):
            if ri is None or ri.lb >= ub - EPS:
                continue
            left = None if b_end is None else b_end - used
            if (left is not None and left <= 0) or time.perf_counter() >= t_end:
                proven_all = False
                break
            r = branch_and_bound(ri.d, ri.member, [sorted(p) for p in ri.preds], ri.topo, ri.tail, (), ub,
                                 root_lb=ri.lb, node_budget=left, deadline=t_end)
            used += r.nodes
            if r.seqs is not None:
                cand = [list(reversed(r.seqs[0])), list(reversed(r.seqs[1]))]
                ev = inst.evaluate(cand)
                if ev is not None and ev[0] < ub - EPS:
                    ub, seqs = ev[0], cand
            if not r.proven:
                proven_all = False
                break
            rev_order[k] = (None, v)  # proven: no better schedule with this V node first
        if proven_all:
            return ub, seqs, True
    return ub, seqs, False


def solve_schedule(
    nodes: Sequence[ScheduledTask],
    *,
    robot_must_start: bool = True,
    params: ScheduleParams | None = None,
    previous: Mapping[str, Sequence[tuple[str, int]]] | None = None,
) -> ScheduleResult:
    """Optimal schedule of tau_new (Algorithm 1 line 11).

    ``robot_must_start``: apply eqs. 21-22 (the robot, if idle, starts one of its immediately feasible subtasks
    at time 0). ``previous``: the previous step's member sequences (node keys), used as a warm start.
    """
    t0 = time.perf_counter()
    params = params or ScheduleParams()
    if not nodes:
        return ScheduleResult(True, (), 0.0, 0.0, True, "empty", time.perf_counter() - t0, 0.0)
    inst = _Instance(nodes, robot_must_start)
    prev_idx = None
    if previous:
        key_to_i = {nd.key: i for i, nd in enumerate(inst.nodes)}
        prev_idx = [[key_to_i[k] for k in previous.get(mname, ()) if k in key_to_i] for mname in (HUMAN, ROBOT)]
    ub, seqs = _heuristic(inst, params, prev_idx)
    if seqs is None:
        return ScheduleResult(False, (), float("inf"), inst.lb, False, "infeasible", time.perf_counter() - t0,
                              float("inf"))
    heur = ub
    status, proven, milp_s, n_o = "bound", True, 0.0, 0
    lower = inst.lb
    if ub > inst.lb + max(EPS, 1e-7 * ub):
        proven = False
        status = "time_limit"
        deadline = t0 + params.time_limit_s
        if params.use_bnb:
            budget = None if params.node_limit is None else params.node_limit * params.bnb_nodes_per_limit_node
            ub, seqs, found_proof = _exact_search(inst, ub, seqs, params, budget, deadline)
            if found_proof:
                proven, status, lower = True, "optimal", ub
            # tie-break: the paper's V are subtasks the robot does by placing blocks; if the robot starts with an
            # assignment, look (briefly, a fixed node budget) for an equally good schedule starting physically
            phys = [i for i in inst.V if inst.nodes[i].kind != ASSIGN]
            if params.tie_break_nodes and phys and seqs[1] and inst.nodes[seqs[1][0]].kind == ASSIGN:
                alt = branch_and_bound(inst.d, inst.member, [sorted(p) for p in inst.preds], inst.topo, inst.tail,
                                       phys, ub + 1e-6 * max(1.0, ub), root_lb=inst.lb, node_budget=params.tie_break_nodes)
                if alt.seqs is not None:
                    ev = inst.evaluate(alt.seqs)
                    if ev is not None and ev[0] <= ub + EPS:
                        seqs = alt.seqs
        t_left = deadline - time.perf_counter()
        # with a node budget the search's budget is the work limit: no MILP after it (it would cost seconds)
        if not proven and params.milp_fallback and (
            not params.use_bnb or (params.node_limit is None and t_left > 0.005)
        ):
            out = _solve_milp(inst, ub, seqs, params, max(t_left, 0.005))
            if out is not None:
                res, n_o = out
                milp_s = res.solve_s
                if res.x is not None:
                    s = res.x[:inst.n]
                    cand = [sorted((i for i in range(inst.n) if inst.member[i] == m),
                                   key=lambda i: (s[i], s[i] + inst.d[i], i)) for m in (0, 1)]
                    ev = inst.evaluate(cand)
                    if ev is not None and ev[0] < ub - EPS:
                        ub, seqs = ev[0], cand
                proven = res.proven_optimal or res.bound >= ub - 1e-6 * max(1.0, ub)
                lower = ub if proven else max(lower, res.bound)
                status = "optimal" if proven else res.status
    val, start = inst.evaluate(seqs)
    entries = tuple(
        ScheduleEntry(nd.kind, nd.subtask, nd.member, start[i], start[i] + inst.d[i]) for i, nd in enumerate(inst.nodes)
    )
    sequences = {mname: tuple(inst.nodes[i].key for i in seqs[m]) for m, mname in enumerate((HUMAN, ROBOT))}
    return ScheduleResult(True, entries, val, min(lower, val), proven, status, time.perf_counter() - t0, heur, milp_s,
                          n_o, sequences)
