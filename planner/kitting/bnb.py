"""Exact branch and bound for the kitting scheduling problem (000 eqs. 15-23).

The problem: two members (machines), each doing its subtasks one at a time, a precedence DAG (workspace chains
with "assign" and "fix" nodes), makespan to minimise, and eqs. 21-22 (the robot, if idle, starts one of the
subtasks in V at time 0, i.e. its first subtask is in V). It is tiny (at most a few dozen nodes) but the MILP
of eqs. 15-23 proves it slowly because its LP bound ignores the sequencing. A combinatorial search does not.

Search: depth first over partial schedules built chronologically (Giffler-Thompson): among the unscheduled
nodes whose predecessors are all scheduled, take the earliest completion time C* and its member m*; the next
node of m* is one of m*'s such nodes that can start before C* (scheduling any other first leaves room to put
that one before it without delaying anything, so active schedules, which these generate, include an optimum).
On the robot's first choice with eqs. 21-22 only V is allowed (all of V can start at 0).

Bounds at every node of the search, for the unscheduled nodes:
  * heads r_j: the member's free time and the (scheduled or bound) finishes of predecessors;
  * tails q_j: static, longest path to the end raised by the member's own descendants (from the caller);
  * z >= r_j + d_j + q_j, and per member the optimum of the preemptive one-machine problem with heads and
    tails (Jackson's preemptive schedule), which is exact for a member alone with release dates and tails.
Dominance: partial schedules with the same set of scheduled nodes are compared on a signature (the members'
free times and, per unscheduled node with a scheduled predecessor, the earliest start those allow). One no
better in every component than a recorded one is pruned; and since the best completion is monotone and
shift-equivariant in the signature, a recorded state explored with completion bound L prunes any state whose
signature is nowhere more than L - UB below it (a cached bound moved by the shift).

The search counts its nodes; it stops on a node budget (deterministic) or a deadline, whichever is given.
"""

from __future__ import annotations

import time
from operator import sub
from dataclasses import dataclass
from typing import Sequence

from ..bounds import jackson_preemptive

EPS = 1e-6


@dataclass
class BnbResult:
    value: float  # best makespan found (the incumbent passed in if nothing better)
    seqs: list[list[int]] | None  # member sequences of the best schedule (None: the incumbent was kept)
    proven: bool  # the search finished: value is optimal
    nodes: int
    bound: float  # a valid lower bound on the optimum (value if proven)


def branch_and_bound(
    d: Sequence[float],
    member: Sequence[int],
    preds: Sequence[Sequence[int]],
    topo: Sequence[int],
    tail: Sequence[float],
    V: Sequence[int],
    ub: float,
    *,
    root_lb: float = 0.0,
    node_budget: int | None = None,
    deadline: float | None = None,
    memo_cap: int = 200_000,
    prefer_first: Sequence[int] = (),
    before_v: Sequence[int] = (),
) -> BnbResult:
    """Minimise the makespan; ``ub`` is the incumbent's value (only strictly better schedules are returned).

    ``preds`` must already contain the in-progress edges (a member's subtask in progress precedes all its
    others). ``V`` non-empty means the robot's (member 1) first subtask must be in V, after any of the zero-time
    nodes ``before_v`` (eqs. 21-22: V starts at 0; those take no time). Among equally good
    schedules, one whose robot starts with a node of ``prefer_first`` is returned if there is one (those
    branches are searched first)."""
    n = len(d)
    succs: list[list[int]] = [[] for _ in range(n)]
    for j in range(n):
        for i in preds[j]:
            succs[i].append(j)
    vset = set(V)
    z0set = set(before_v)
    pref = set(prefer_first)
    need_v = bool(vset)
    npl = [len(p) for p in preds]  # unscheduled predecessors
    ready = [0.0] * n  # max finish of scheduled predecessors
    fin = [0.0] * n
    sched = [False] * n
    free = [0.0, 0.0]
    seqs: list[list[int]] = [[], []]
    state = {"ub": ub, "best": None, "nodes": 0, "stop": False}
    memo: dict[int, list[tuple]] = {}
    memo_size = [0]
    tol = 1e-7 * max(1.0, sum(d))

    rr = [0.0] * n  # scratch: heads of unscheduled nodes
    info = [(member[k], d[k], tail[k], tuple(preds[k])) for k in range(n)]

    def heads_bound(unsched: list[int], cur: float, ub_now: float) -> float:
        """Lower bound on the makespan of every completion of the current partial schedule (exact enough to
        compare with ``ub_now``: the one-member bounds are skipped when cheaper estimates decide)."""
        lb = cur
        f0, f1 = free[0], free[1]
        jobs = ([], [])
        for k in unsched:  # in topological order
            m, dk, qk, pk = info[k]
            h = f1 if m else f0
            if ready[k] > h:
                h = ready[k]
            for p in pk:
                if not sched[p]:
                    v = rr[p] + d[p]
                    if v > h:
                        h = v
            rr[k] = h
            v = h + dk + qk
            if v > lb:
                lb = v
            jobs[m].append((h, dk, qk))
        if lb >= ub_now:
            return lb
        for jm in sorted(jobs, key=len, reverse=True):
            if not jm:
                continue
            tot = 0.0
            hmin = hmax = jm[0][0]
            qmin = qmax = jm[0][2]
            for h, p, q in jm:
                tot += p
                if h < hmin:
                    hmin = h
                elif h > hmax:
                    hmax = h
                if q < qmin:
                    qmin = q
                elif q > qmax:
                    qmax = q
            v = hmin + tot + qmin
            if v > lb:
                lb = v
                if lb >= ub_now:
                    return lb
            if hmax + tot + qmax <= lb:  # the preemptive optimum cannot exceed this
                continue
            v = jackson_preemptive(jm)
            if v > lb:
                lb = v
                if lb >= ub_now:
                    return lb
        return lb

    def lookup(mask: int) -> tuple[float | None, list | None]:
        """The current state against the recorded ones with the same scheduled set.

        Returns (bound, entry): bound is a lower bound on the best completion implied by a recorded state
        (None if none implies one), and entry the new record [signature, bound-or-None] (None: not recorded).
        A recorded state A with signature a and completion bound L_A bounds this one (signature b) by
        L_A + min_k (b_k - a_k), the completion being monotone and shift-equivariant in the signature. A
        recorded state still being explored (L_A unknown) prunes this one only if it is no worse anywhere."""
        f0, f1 = free[0], free[1]
        sig = [f0, f1]
        for j in range(n):  # per unscheduled node with a scheduled predecessor: the earliest start those allow
            if not sched[j] and npl[j] < len(preds[j]):
                r = ready[j]
                fm = f1 if member[j] else f0
                sig.append(r if r > fm else fm)
        lst = memo.get(mask)
        best = None
        if lst is not None:
            for old_sig, old_l in lst:
                delta = min(map(sub, sig, old_sig))
                if old_l is None:
                    if delta >= -EPS:
                        return -float("inf"), None
                else:
                    v = old_l + delta
                    if best is None or v > best:
                        best = v
            if best is not None and best >= state["ub"] - tol:
                return best, None
            entry = [sig, None]
            if len(lst) >= 12:
                lst.pop(0)
            lst.append(entry)
        else:
            entry = [sig, None]
            memo[mask] = [entry]
        memo_size[0] += 1
        if memo_size[0] > memo_cap:
            memo.clear()
            memo_size[0] = 0
        return best, entry

    def apply(k: int, f: float) -> list[float]:
        free[member[k]] = f
        sched[k] = True
        fin[k] = f
        saved = []
        for j in succs[k]:
            saved.append(ready[j])
            if ready[j] < f:
                ready[j] = f
            npl[j] -= 1
        return saved

    def undo(k: int, old_free: float, saved: list[float]) -> None:
        for j, old in zip(succs[k], saved):
            ready[j] = old
            npl[j] += 1
        sched[k] = False
        free[member[k]] = old_free

    def dfs(mask: int, n_done: int, cur: float, node_lb: float) -> float:
        """Explore the current partial schedule; return a lower bound on its best completion (valid if the
        search was not stopped)."""
        robot_open = need_v and all(k in z0set for k in seqs[1])
        # eligible nodes and their earliest starts; the earliest completion C* and its member m*
        best_c, m_star = float("inf"), -1
        elig: list[tuple[int, float]] = []
        for k in range(n):
            if sched[k] or npl[k]:
                continue
            if robot_open and member[k] == 1 and k not in vset and k not in z0set:
                continue
            m = member[k]
            s = ready[k] if ready[k] > free[m] else free[m]
            elig.append((k, s))
            c = s + d[k]
            if c < best_c - EPS or (c <= best_c + EPS and m != m_star and m == 0):
                best_c, m_star = c, m
        # (and the nodes completing at C* themselves: a zero-time one starts at C*, e.g. an assignment)
        children = [(k, s) for k, s in elig if member[k] == m_star and (s < best_c - EPS or s + d[k] <= best_c + EPS)]
        if not children:  # zero-duration corner cases: take the minimiser itself
            children = [min(((k, s) for k, s in elig if member[k] == m_star), key=lambda x: x[1] + d[x[0]])]
        unsched_topo = [k for k in topo if not sched[k]]
        last = n_done + 1 == n
        scored = []
        result = float("inf")  # min over the children of their bounds
        for k, s in children:
            state["nodes"] += 1
            f = s + d[k]
            ncur = cur if cur > f else f
            if last:
                if ncur < state["ub"] - tol:
                    seqs[member[k]].append(k)
                    state["ub"] = ncur
                    state["best"] = [list(seqs[0]), list(seqs[1])]
                    seqs[member[k]].pop()
                if ncur < result:
                    result = ncur
                continue
            m = member[k]
            old_free = free[m]
            saved = apply(k, f)
            implied, entry = lookup(mask | (1 << k))
            if entry is None:  # covered by a recorded state
                v = implied if implied > node_lb else node_lb
            else:
                lb = heads_bound([u for u in unsched_topo if u != k], ncur, state["ub"] - tol)
                if implied is not None and implied > lb:
                    lb = implied
                if lb < state["ub"] - tol:
                    scored.append((lb, f, k, s, entry))
                    v = float("inf")
                else:
                    entry[1] = lb
                    v = lb
            if v < result:
                result = v
            undo(k, old_free, saved)
        if (node_budget is not None and state["nodes"] > node_budget) or (
            deadline is not None and time.perf_counter() > deadline
        ):
            state["stop"] = True
            return -float("inf")
        if robot_open and m_star == 1 and pref:
            scored.sort(key=lambda x: (x[2] not in pref, x[0], x[1], x[2]))
        else:
            scored.sort(key=lambda x: (x[0], x[1], x[2]))
        for lb, f, k, s, entry in scored:
            if lb >= state["ub"] - tol:
                v = lb
            else:
                m = member[k]
                old_free = free[m]
                saved = apply(k, f)
                seqs[m].append(k)
                v = dfs(mask | (1 << k), n_done + 1, cur if cur > f else f, lb)
                seqs[m].pop()
                undo(k, old_free, saved)
                if state["stop"]:
                    return -float("inf")
                if v < lb:
                    v = lb
            entry[1] = v
            if v < result:
                result = v
        return result

    if n:
        dfs(0, 0, 0.0, root_lb)
    proven = not state["stop"]
    value = state["ub"]
    return BnbResult(value, state["best"], proven, state["nodes"], value if proven else root_lb)
