"""The max-workload objective of 003 eq. 12 (also 001 eq. 14 as printed): minimise the largest amount of
work (expected durations C) given to any one agent, subject to eqs. 1-11: the allocation must have a
schedule that meets every temporal and resource constraint. With an objective term of 001 (eq. 15,
alpha; eqs. 18-19, utilization) the workload takes the place of the makespan in it:
alpha * W - (1 - alpha) * #preferred + weight * |U_target - U|.

The objective depends on the allocation alone, so the search is over allocations: the allocation MILP
with the workload model (allocation.py: eq. 12 / 14, the preference rows 16-17, and the relaxation of
eqs. 7-9 that every schedulable allocation meets) gives the allocations best first, each with a no-good
cut for the next (Tercio's next-best allocations); each is tested for a schedule, by the fast
sequencer and, where it fails on a small instance, by the exact sequence search with the allocation
fixed (exact_sequence.py), which also proves that none exists. The first schedulable allocation at the
MILP's optimum is optimal when every allocation cut before it was proven to have no schedule: exact
where the instance is small (and the MILP solves to optimality), a search over next-best allocations
otherwise. The allocations the MILP gives at the same workload are sequenced too (Tercio's iterations),
and the makespan of the best is then improved without raising the objective: by the tabu search with no
member's work above the optimum (critical_tabu.py's load cap), or with the allocation fixed when an
objective term counts the allocation's preferred subtasks or utilization.
"""
from __future__ import annotations

import copy
import math
import random
import time

from .allocation import AllocationMILP
from .critical_tabu import critical_tabu
from .exact_sequence import branch_and_bound, small_enough
from .graph import EPS, pref_ok
from .improve import Solution, make_solution
from .model import Compiled, ProblemError
from .sequencer import sequence


def workloads(cp: Compiled, assign: list[int]) -> list[float]:
    """Each member's work: the sum of the expected durations of its subtasks (003 eq. 12)."""
    load = [0.0] * cp.m
    for i, a in enumerate(assign):
        load[a] += cp.dur[i][a]
    return load


def workload_value(cp: Compiled, assign: list[int]) -> float:
    """The objective: the largest workload W, with the terms of eqs. 15, 18-19 where the problem has them."""
    w = max(workloads(cp, assign))
    pr = cp.problem.preferences
    if pr is None or cp.pref is None:
        return w
    part, preferred = cp.pref
    z = w
    if pr.alpha is not None:
        npref = sum(1 for i in preferred if assign[i] == part)
        z = pr.alpha * w - (1.0 - pr.alpha) * npref
    if pr.utilization_target is not None:
        util = sum(cp.lb[i][part] for i in range(cp.n) if assign[i] == part)
        z += pr.utilization_weight * abs(pr.utilization_target - util)
    return z


def secondary_iterations(cp: Compiled) -> int:
    """The default budget of the makespan search at the optimal workload: 20 iterations per subtask, at
    least 1000 (a few hundredths of a second on the papers' problem)."""
    return max(1000, 20 * cp.n)


def _terms(cp: Compiled) -> bool:
    pr = cp.problem.preferences
    return pr is not None and (pr.alpha is not None or pr.utilization_target is not None)


def fixed_allocation(cp: Compiled, assign: list[int]) -> Compiled:
    """``cp`` with every subtask's member fixed to ``assign`` (for the sequencing searches)."""
    out = copy.copy(cp)
    out.cap = [[a] for a in assign]
    out.mind = [cp.dur[i][a] for i, a in enumerate(assign)]
    out._kernel_arrays = None
    return out


class WorkloadResult:
    """The best solution found, the objective's value and lower bound, whether it is proven optimal,
    the allocation iterations, and what produced it (``method``)."""

    def __init__(self, sol: Solution | None, value: float, lower_bound: float, proven: bool, iterations: int,
                 method: str, search_iterations: int = 0, search_seconds: float = 0.0) -> None:
        self.sol, self.value, self.lower_bound, self.proven = sol, value, lower_bound, proven
        self.iterations, self.method = iterations, method
        self.search_iterations, self.search_seconds = search_iterations, search_seconds


def solve_workload(cp: Compiled, t0: float, deadline: float, rng: random.Random, iterations: int = 25,
                   improve: bool = True, integral: bool = True, max_iters: int | None = None,
                   max_nodes: int | None = None, past_optimum: bool = False) -> WorkloadResult:
    """Minimise the max-workload objective (see the module docstring) until ``deadline``; ``iterations``:
    the allocations at the optimal workload that are sequenced (Tercio's 25); ``max_iters``: the tabu
    search's iteration budget for the makespan at the optimal workload (default ``secondary_iterations``:
    a budget of work, not of time, so that the schedule does not depend on the machine's speed); ``max_nodes``:
    the exact sequence searches' budget of nodes (None: time only; each allocation's gets a fifth of it).
    ``past_optimum``: Tercio as 003 IV.E ran it: the allocations in the MILP's order go on past the optimal
    workload, ``iterations`` of them are sequenced, and the one of least makespan is kept; its makespan is then
    improved with the allocation fixed (the objective "tercio_workload")."""
    if max_iters is None:
        max_iters = secondary_iterations(cp)
    small = small_enough(cp)
    milp = AllocationMILP(cp, model="workload", temporal=True)
    terms = _terms(cp)
    span = max(0.0, deadline - time.perf_counter())
    lb = -math.inf
    best: Solution | None = None
    best_w = math.inf
    all_cuts_proven = True  # every allocation cut before the incumbent was proven to have no schedule
    proven = False
    it = tried = 0
    exact_used = False
    while time.perf_counter() < deadline and tried < 10 * max(iterations, 1) + 200:
        left = deadline - time.perf_counter()
        # with integral durations (and no objective term) the workload is an integer: a gap below one proves it
        # each solve may take all the time left: the first one's optimum is the proof, and an unfinished MILP
        # would make the answer depend on the machine's speed (the loop ends by count, not by time)
        assign = milp.solve(time_limit=max(0.02, left),
                            gap=0.0 if small else 1e-4, abs_gap=0.99 - milp.tie_max if integral and not terms else None)
        bound_now = milp.last_bound
        if tried == 0:
            b = milp.lower_bound()
            if b == math.inf:
                raise ProblemError("the allocation relaxation (eqs. 4-9, 12, 16-17) is infeasible: no assignment "
                                   "of members meets the deadlines, windows and preference bounds", "allocation")
            lb = b if not integral or terms or not math.isfinite(b) else math.ceil(b - 1e-6)
        if assign is None:
            break
        tried += 1
        w = workload_value(cp, assign)
        # this allocation is the best not yet cut (up to the MILP's gap); optimal when every cut one has no schedule
        optimal_now = (w <= math.ceil(bound_now - 1e-6) + 1e-9) if integral and not terms else \
            (w <= bound_now + milp.tie_max + 1e-6 * max(1.0, abs(w)))  # within the tie-break's weight
        if best is not None and w > best_w + EPS and not past_optimum:
            break  # the next-best allocations are worse: the iterations at the optimum are done
        sol = None
        ev, seqs = sequence(cp, assign)
        if ev is not None:
            sol = make_solution(cp, assign, seqs)
        elif small:
            # no order by the fast sequencer: the exact search finds one or proves there is none
            exact_used = True
            fa = fixed_allocation(cp, assign)
            found = (branch_and_bound(fa, min(deadline, time.perf_counter() + 0.2 * span), integral=integral)
                     if max_nodes is None else branch_and_bound(fa, deadline, integral=integral, max_nodes=max_nodes // 5))
            if found.assign is not None:
                sol = make_solution(cp, found.assign, found.seqs)
            elif not found.proven:
                all_cuts_proven = False
        else:
            all_cuts_proven = False
        if sol is not None and pref_ok(cp, sol.assign):
            it += 1
            if best is None:
                best, best_w = sol, w
                proven = optimal_now and all_cuts_proven
                if proven:
                    lb = max(lb, w)
            elif sol.ev.makespan < best.ev.makespan - EPS:
                best, best_w = sol, w
            if it >= iterations:
                break
        milp.exclude(assign)
    if best is None:
        return WorkloadResult(None, math.inf, lb, False, it, "max-workload allocation MILP (003 eq. 12): no "
                              "schedulable allocation found")
    if past_optimum:
        proven = False  # the least makespan of the allocations tried: neither objective is proven
        how = (f"Tercio as in 003 IV.E: {it} schedulable allocation(s) of the allocation MILP of 003 eq. 12, best "
               "workload first, sequenced by Tercio's sequencer, the one of least makespan kept")
    else:
        how = ("exact: the allocation MILP of 003 eq. 12 solved to optimality, each allocation before it proven "
               "unschedulable" if proven else
               "search over next-best allocations of the allocation MILP of 003 eq. 12 (not proven)")
        how += f"; {it} schedulable allocation(s) at the best workload sequenced by Tercio's sequencer"
    if exact_used:
        how += " and the exact sequence search"
    n_search, secs = 0, 0.0
    if improve and time.perf_counter() < deadline:
        # the makespan, without raising the objective
        info: dict = {}
        if terms or past_optimum:
            fa = fixed_allocation(cp, best.assign)
            start = make_solution(fa, best.assign, best.seqs)
            found = critical_tabu(fa, start, deadline, lower_bound=0.0, rng=rng, max_iters=max_iters, info=info)
            how += "; makespan improved by the critical-path tabu search with the allocation fixed"
        else:
            found = critical_tabu(cp, best, deadline, lower_bound=0.0, rng=rng, max_iters=max_iters,
                                  load_cap=best_w + 1e-9, info=info)
            how += "; makespan improved by the critical-path tabu search with no workload above the optimum"
        n_search, secs = info.get("iterations", 0), info.get("seconds", 0.0)
        sol = make_solution(cp, found.assign, found.seqs)
        if sol is not None and workload_value(cp, sol.assign) <= best_w + 1e-6 and pref_ok(cp, sol.assign) \
                and sol.ev.makespan < best.ev.makespan - EPS:
            best = sol
        if small and time.perf_counter() < deadline:
            fa = fixed_allocation(cp, best.assign)
            found = branch_and_bound(fa, deadline, incumbent=best.ev.makespan, integral=integral, max_nodes=max_nodes)
            if found.assign is not None:
                sol = make_solution(cp, found.assign, found.seqs)
                if sol is not None and sol.ev.makespan < best.ev.makespan - EPS:
                    best = sol
            if found.proven:
                how += "; the makespan is optimal for the allocation (exact sequence search)"
    return WorkloadResult(best, workload_value(cp, best.assign), lb, proven, it, how, n_search, secs)


__all__ = ["solve_workload", "workloads", "workload_value", "fixed_allocation", "WorkloadResult"]
