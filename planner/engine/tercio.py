"""The Tercio loop (001 section 5): allocation MILP -> fast sequencer with schedulability test ->
next-best allocation, `iterations` times (25 by default) within a share of the time, keeping the best
schedule; then improvement for the remaining time: on the makespan, the critical-path tabu search
(critical_tabu.py; with workers > 1 a portfolio of processes, portfolio.py), with an objective term the
tabu search with ruin-and-recreate kicks (improve.py). Small instances go to the exact searches
(exact_sequence.py, exact_allocation.py) first; with deadlines the problem without them is searched
and its schedule repaired (relax_repair.py) before the incumbent's own search. Returns the best
schedule with its lower bound (an ``EngineResult``); status OPTIMAL when the two meet, and ``method``
says what produced the schedule.

The allocation MILP (allocation.py), ``allocation=``: "relaxation" (default), our makespan relaxation
(every finish time and each member's head + load + tail bounded by z: its optimum bounds the makespan);
"eq14", 001 eq. 14 as printed (the min-max workload allocation). The problem's ``objective``:
"makespan" (001), or "max_workload" (003 eq. 12: the largest amount of work given to any one agent,
subject to eqs. 1-11; workload.py), whose schedule then has the least makespan the search finds
without raising the workload; or "tercio_workload" (003 IV.E as run: the allocation MILP under eq. 12 gives
allocations best first, Tercio sequences 25 of them, past the optimal workload too, and keeps the least makespan)."""
from __future__ import annotations

import gc
import math
import random
import time
from typing import Iterator

import msgspec

from ..status import SolveStatus
from .allocation import AllocationMILP, static_heads_tails
from .exact_allocation import allocation_branch_and_bound
from .exact_sequence import branch_and_bound, small_enough
from .graph import objective, pref_ok
from .improve import Solution, make_solution, tabu_search
from .model import Compiled, Problem, ProblemError, compile_problem, is_integral
from .portfolio import portfolio_tabu
from .relax_repair import relax_and_repair, relaxed
from .construct import repaired_schedule, serial_schedule
from .critical_tabu import warm_up
from .sequencer import latest_starts, sequence
from .stn import flexible_windows
from .workload import solve_workload, workloads

REPAIR_SHARE = 0.6  # with deadlines: of the improvement's time (or iterations) for relax_repair.py
# With a budget of search iterations, each exact search's budget of nodes (about 2 s of the sequence search for
# the lockstep planners' 2000 iterations on this machine; without it a fetch/build reschedule's search for the proof
# of its makespan ran into the 60 s guard)
EXACT_NODES_PER_ITERATION = 25
# The planners' budget of search iterations in lockstep, so that a record does not depend on the machine (about
# 0.1-0.2 s of search on this machine; its time limit then only guards against a hang)
LOCKSTEP_ITERATIONS = 2000
# And of a reschedule in lockstep: a reschedule answers a failure or an overrun while the team waits, so its budget
# is the reschedule's time limit's worth (0.3-0.5 s); 2000 iterations' exact search took up to 4 s for a fetch/build
# robot killed early in the fault study (#29's target: failure to new schedule p95 <= 0.5 s)
LOCKSTEP_RESCHEDULE_ITERATIONS = 250
RESCHEDULE_NODES_PER_ITERATION = 2  # and its exact searches' nodes per iteration (a proof is a bonus there)
# and its Tercio iterations (each an allocation MILP and its sequencings: 25 took 0.4 s of a pilot reschedule, 1.7 s
# on a busy machine)
RESCHEDULE_TERCIO_ITERATIONS = 5
GUARD_SECONDS = 60.0
WORKLOAD_ALTERNATIVES = 3  # max_workload: allocations at the optimal workload sequenced before the tabu search
ALLOCATION_MODELS = {"relaxation": "the makespan-relaxation allocation MILP (ours)",
                     "eq14": "the allocation MILP of 001 eq. 14 as printed (min-max workload)"}


class Assignment(msgspec.Struct):
    subtask: str
    member: str
    start: float
    finish: float
    earliest_start: float | None = None  # start window of the flexible schedule
    latest_start: float | None = None
    min_duration: float | None = None
    max_duration: float | None = None


class EngineResult(msgspec.Struct):
    """The engine's schedule of a problem (not the wire's ``protocols.messages.Schedule``)."""

    status: SolveStatus  # OPTIMAL (makespan equals the lower bound), FEASIBLE, INFEASIBLE, UNKNOWN
    makespan: float | None
    lower_bound: float
    solve_seconds: float
    assignments: list[Assignment] = []
    objective: float | None = None
    problem: str = ""
    iterations: int = 0  # Tercio iterations (allocations sequenced)
    message: str = ""
    orders: dict[str, list[str]] = {}  # member / resource -> subtask ids in order
    objective_name: str = "makespan"  # the problem's objective: "makespan" or "max_workload" (003 eq. 12)
    max_workload: float | None = None  # the largest member's work (expected durations) in the schedule
    workloads: dict[str, float] = {}  # every member's work
    method: str = ""  # what produced the schedule (the exact search, Tercio's loop, the tabu search ...)
    search_iterations: int = 0  # iterations of the improvement search
    search_seconds: float = 0.0


def static_lower_bound(cp: Compiled) -> float:
    head, tail = static_heads_tails(cp)
    return max(head[i] + tail[i] for i in range(cp.n))


def _sequence_variants(cp, assign, rng, k_random: int, deadline: float | None = None) -> list:
    out = []
    if cp.has_deadlines:  # earliest deadline first: the deadlines' latest starts as priorities
        ev, seqs = sequence(cp, assign, deadline=deadline, urgency=latest_starts(cp, assign))
        if ev is not None:
            out.append((ev, seqs))
    for tw in (0.0, 0.5):
        ev, seqs = sequence(cp, assign, tail_weight=tw, deadline=deadline)
        if ev is not None:
            out.append((ev, seqs))
    for _ in range(k_random):
        ev, seqs = sequence(cp, assign, rng=rng, greed=0.5, tail_weight=rng.random() * 0.5, deadline=deadline)
        if ev is not None:
            out.append((ev, seqs))
    return out


def greedy_allocations(cp: Compiled, rng: random.Random, count: int) -> Iterator[list[int]]:
    """Fallback allocations: each subtask to a random capable member biased to the fastest."""
    for _ in range(count):
        load = [0.0] * cp.m
        assign = []
        for i in range(cp.n):
            opts = sorted(cp.cap[i], key=lambda a: load[a] + cp.dur[i][a] * (1 + rng.random()))
            a = opts[0]
            assign.append(a)
            load[a] += cp.dur[i][a]
        yield assign


def solve(problem: Problem | Compiled, time_limit: float = 10.0, iterations: int = 25, seed: int = 0,
          improve: bool = True, alloc_share: float | None = None, workers: int = 1,
          allocation: str = "relaxation", search_iterations: int | None = None,
          nodes_per_iteration: int = EXACT_NODES_PER_ITERATION) -> EngineResult:
    """Schedule `problem` within `time_limit` seconds. `workers` > 1 runs the makespan case's tabu
    search as a portfolio of that many processes (portfolio.py). ``allocation``: the allocation MILP's
    model ("relaxation" or "eq14", see the module docstring). ``search_iterations``: a budget of work:
    the improvement search stops after this many iterations, and Tercio's `iterations` run to the end
    (each allocation MILP with the time left), so the schedule does not depend on the machine's speed
    as long as the work fits in the time limit (which still bounds it); each exact search then expands at most
    ``nodes_per_iteration`` nodes per iteration of that budget (a reschedule's: RESCHEDULE_NODES_PER_ITERATION).
    The first solve of a process loads the compiled kernels (numba's on-disk cache, about 0.5 s here; compiled the
    first time ever) before its clock starts, as an import would: the time limit is the solve's."""
    if allocation not in ALLOCATION_MODELS:
        raise ValueError(f"allocation must be one of {sorted(ALLOCATION_MODELS)}, got {allocation!r}")
    warm_up()
    # the search makes many short-lived lists and no reference cycles: a collector pause would only
    # overrun the time limit
    collecting = gc.isenabled()
    gc.disable()
    t0 = time.perf_counter()
    nodes = None if search_iterations is None else nodes_per_iteration * max(1, search_iterations)
    try:
        cp = problem if isinstance(problem, Compiled) else compile_problem(problem)
        if cp.problem.objective in ("max_workload", "tercio_workload"):
            schedule = _solve_workload(cp, t0, time_limit, iterations, seed, improve, search_iterations, nodes)
        else:
            schedule = _solve(cp, time_limit, iterations, seed, improve, alloc_share, workers, allocation,
                              search_iterations, nodes)
        schedule.solve_seconds = time.perf_counter() - t0  # all of it, the schedule's build included
        return schedule
    finally:
        if collecting:
            gc.enable()


def _deadline(t0: float, time_limit: float) -> float:
    # the last move and the schedule's build finish within the limit, with room for a pause of the
    # machine (20-40 ms seen with two workers on two cores)
    return t0 + time_limit - min(max(0.03 * time_limit, 0.06), 0.1 * time_limit)


def _solve_workload(cp, t0, time_limit, iterations, seed, improve, search_iterations, nodes) -> EngineResult:
    rng = random.Random(seed)
    # the allocations at the optimal workload sequenced: a few (each is a MILP solve with a no-good cut); the
    # tabu search with the workload cap explores the allocations at that workload after them
    tercio = cp.problem.objective == "tercio_workload"  # 003 IV.E: Tercio's iterations, the least makespan kept
    r = solve_workload(cp, t0, _deadline(t0, time_limit), rng,
                       iterations=iterations if tercio else min(iterations, WORKLOAD_ALTERNATIVES),
                       improve=improve, integral=is_integral(cp), max_iters=search_iterations,
                       max_nodes=nodes, past_optimum=tercio)
    if r.sol is None:
        return EngineResult(status=SolveStatus.UNKNOWN, makespan=None, lower_bound=float(r.lower_bound),
                            solve_seconds=time.perf_counter() - t0, problem=cp.problem.name, iterations=r.iterations,
                            message="no schedule found: " + r.method, objective_name=cp.problem.objective,
                            method=r.method)
    out = build_schedule(cp, r.sol, r.lower_bound, time.perf_counter() - t0, r.iterations, plain=False,
                         value=r.value, method=r.method)
    out.search_iterations, out.search_seconds = r.search_iterations, round(r.search_seconds, 6)
    if not r.proven:
        out.status = SolveStatus.FEASIBLE
    return out


def _solve(cp, time_limit, iterations, seed, improve, alloc_share, workers, allocation="relaxation",
           search_iterations=None, nodes=None) -> EngineResult:
    t0 = time.perf_counter()
    deadline = _deadline(t0, time_limit)
    rng = random.Random(seed)
    plain = cp.problem.preferences is None or (cp.problem.preferences.alpha is None and
                                                  cp.problem.preferences.utilization_target is None)
    lb = static_lower_bound(cp) if plain else -math.inf
    best: Solution | None = None
    how: list[str] = []
    if improve and cp.problem.preferences is None and small_enough(cp) and time_limit >= 1.0:
        # small instance: the exact allocation-first search (exact_allocation.py) runs first; when it finishes,
        # its schedule is optimal and the MILP / sequencer loop is not needed
        found = allocation_branch_and_bound(cp, t0 + 0.8 * time_limit, integral=is_integral(cp), lower_bound=lb,
                                            max_nodes=nodes)
        if found.assign is not None:
            sol = make_solution(cp, found.assign, found.seqs)
            if sol is not None:
                if found.proven:
                    return build_schedule(cp, sol, max(lb, sol.obj), time.perf_counter() - t0, 0, plain,
                                          method="exact allocation-first branch and bound (exact_allocation.py), "
                                                 "proven optimal before any Tercio iteration")
                best = sol
                how.append("exact allocation-first branch and bound (stopped at its share of the time)")
    if alloc_share is None:
        # the makespan case gains more from the tabu search than from further next-best allocations
        alloc_share = 0.1 if plain else 0.35
    milp = AllocationMILP(cp) if allocation == "relaxation" else AllocationMILP(cp, model="workload",
                                                                                temporal=False)
    it = 0
    first_alloc = None
    seeded = best
    t1 = time.perf_counter()
    # with a budget of search iterations the whole solve is a budget of work: Tercio's `iterations` run to
    # the end, each MILP with the time that is left (their answers then do not depend on the machine's speed)
    budgeted = search_iterations is not None
    alloc_deadline = deadline if budgeted else t1 + alloc_share * (deadline - t1)
    first_limit = max(0.05, min(0.15 * time_limit, 30.0))
    gap = 1e-4 if cp.n * cp.m <= 100 else 1e-2
    while it < iterations and time.perf_counter() < alloc_deadline:
        if budgeted:
            limit = max(0.02, deadline - time.perf_counter())
        else:
            limit = first_limit if it == 0 else max(0.02, min(alloc_deadline - time.perf_counter(),
                                                              0.05 * time_limit))
        assign = milp.solve(time_limit=limit, gap=gap if it == 0 else max(gap, 2e-2))
        if it == 0:
            first_alloc = assign
            b = milp.lower_bound()
            if b == math.inf:
                raise ProblemError("the allocation relaxation (eqs. 4-9, 14, 16-17) is infeasible: no "
                                   "assignment of members meets the deadlines, windows and preference bounds",
                                   "allocation")
            lb = max(lb, b)
            if is_integral(cp) and plain:
                lb = math.ceil(lb - 1e-6)
        if assign is None:
            break
        it += 1
        for ev, seqs in _sequence_variants(cp, assign, rng, 2 if cp.n <= 200 else 0,
                                           deadline if best is not None else None):
            obj = objective(cp, assign, ev.makespan)
            if best is None or obj < best.obj - 1e-9:
                best = Solution(assign, seqs, ev, obj)
        if best is not None and best.obj <= lb + 1e-6:
            break
        if all(len(c) == 1 for c in cp.cap):
            break  # one allocation only (a job shop, a manual allocation): no next-best one to try
        milp.exclude(assign)
    if best is not seeded:
        how.append(f"Tercio: {ALLOCATION_MODELS[allocation]} + the sequencer, {it} iteration(s)")
    if (best is None or cp.has_deadlines) and time.perf_counter() < deadline:
        # allocation decided on the way (construct.py): what tight deadlines leave to the sequencer
        for k in range(8 if best is None else 2):
            if time.perf_counter() > deadline:
                break
            rule = ("finish", "deadline")[k % 2]
            got = (repaired_schedule(cp, rule, rng=rng, deadline=deadline) if k < 2 else
                   serial_schedule(cp, rule, rng, noise=0.5))
            if got is None or not pref_ok(cp, got[0]):
                continue
            obj = objective(cp, got[0], got[2].makespan)
            if best is None or obj < best.obj - 1e-9:
                if best is None or best is seeded:
                    how.append("a serial schedule (construct.py: allocation decided on the way)")
                best = Solution(got[0], got[1], got[2], obj)
    info: dict = {}
    if improve and plain and cp.has_deadlines and relaxed(cp) is not None and time.perf_counter() < deadline:
        # tight deadlines: the problem without them searched first, then its schedule repaired
        # (relax_repair.py); the incumbent's own search below gets the rest
        now = time.perf_counter()
        share = None if search_iterations is None else int(REPAIR_SHARE * search_iterations)
        found = relax_and_repair(cp, best, now + REPAIR_SHARE * (deadline - now), lb, rng, max_iters=share,
                                 info=info, allocation=first_alloc)
        if found is not None and (best is None or found.obj < best.obj - 1e-9):
            best = found
            how.append("relaxation and repair of the deadlines (relax_repair.py)")
        if search_iterations is not None:
            search_iterations = max(1, search_iterations - info.get("iterations", 0))
    if best is None:
        # fall back on greedy allocations before declaring failure
        for assign in greedy_allocations(cp, rng, 50):
            if time.perf_counter() > deadline:
                break
            if not pref_ok(cp, assign):
                continue
            for ev, seqs in _sequence_variants(cp, assign, rng, 1, deadline):
                obj = objective(cp, assign, ev.makespan)
                if best is None or obj < best.obj:
                    best = Solution(assign, seqs, ev, obj)
            if best is not None:
                how.append("greedy allocations + the sequencer (no MILP allocation sequenced)")
                break
    if best is None:
        return EngineResult(status=SolveStatus.UNKNOWN, makespan=None, lower_bound=float(lb),
                        solve_seconds=time.perf_counter() - t0, problem=cp.problem.name, iterations=it,
                        message="no schedule found: the sequencer's schedulability test rejected every "
                                "allocation tried (windows/stations too tight?)")
    if improve and plain and small_enough(cp) and best.obj > lb + 1e-6 and time.perf_counter() < deadline:
        # small instance: exact branch and bound (exact_sequence.py), seeded with the incumbent
        integral = is_integral(cp)
        bb_deadline = time.perf_counter() + 0.6 * max(0.0, deadline - time.perf_counter())
        found = branch_and_bound(cp, bb_deadline, incumbent=best.obj, integral=integral, lower_bound=lb,
                                 max_nodes=nodes)
        if found.assign is not None and pref_ok(cp, found.assign):
            sol = make_solution(cp, found.assign, found.seqs)
            if sol is not None and sol.obj < best.obj - 1e-9:
                best = sol
                how.append("exact sequence search (exact_sequence.py) improved it")
        if found.proven and pref_ok(cp, best.assign) and cp.problem.preferences is None:
            lb = max(lb, best.obj)
            how.append("exact sequence search proved it optimal")
    if improve and best.obj > lb + 1e-6 and time.perf_counter() < deadline:
        before = best.obj
        if plain:
            best = portfolio_tabu(cp, best, deadline, lb, rng, workers, max_iters=search_iterations, info=info)
            what = "critical-path tabu search"
        else:  # an objective term (eqs. 15, 18-19): moves off the critical path count too
            best = tabu_search(cp, best, deadline, lower_bound=-math.inf, rng=rng, max_iters=search_iterations,
                               info=info)
            what = "tabu search with ruin-and-recreate (objective terms)"
        n = info.get("iterations", 0)
        how.append(f"{what}, {n} iterations" + (" (improved it)" if best.obj < before - 1e-9 else ""))
    out = build_schedule(cp, best, lb, time.perf_counter() - t0, it, plain, method="; ".join(how))
    out.search_iterations, out.search_seconds = info.get("iterations", 0), round(info.get("seconds", 0.0), 6)
    return out


def build_schedule(cp: Compiled, sol: Solution, lb: float, secs: float, it: int,
                   plain: bool = True, value: float | None = None, method: str = "") -> EngineResult:
    """lower_bound bounds the makespan; with an objective term (eqs. 15, 18-19) or the max-workload
    objective it bounds the objective (``value``, by default the solution's)."""
    ev = sol.ev
    win = flexible_windows(cp, sol.assign, sol.seqs, ev.makespan)
    asg = []
    for i in sorted(range(cp.n), key=lambda i: (ev.start[i], cp.ids[i])):
        a = sol.assign[i]
        es, ls = win[i] if win is not None else (None, None)
        asg.append(Assignment(cp.ids[i], cp.members[a], round(ev.start[i], 9),
                              round(ev.start[i] + ev.dur[i], 9), es, ls, cp.lb[i][a], cp.ub[i][a]))
    names = cp.members + cp.resources
    orders = {names[k]: [cp.ids[i] for i in seq] for k, seq in enumerate(sol.seqs) if seq}
    obj = sol.obj if value is None else value
    status = SolveStatus.OPTIMAL if (ev.makespan if plain else obj) <= lb + 1e-6 else SolveStatus.FEASIBLE
    loads = workloads(cp, sol.assign)
    return EngineResult(status=status, makespan=round(ev.makespan, 9), lower_bound=float(lb), solve_seconds=secs,
                        assignments=asg, objective=obj, problem=cp.problem.name, iterations=it,
                        orders=orders, objective_name=cp.problem.objective, max_workload=round(max(loads), 9),
                        workloads={a: round(w, 9) for a, w in zip(cp.members, loads)}, method=method)
