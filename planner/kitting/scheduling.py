"""The schedule of tau_new (000 eqs. 5-9 and Appendix B, eqs. 15-23): the instance (instance.py), a heuristic
(heuristic.py), the exact branch and bound (bnb.py) and the MILP with HiGHS (milp.py), run in that order here.

    min z                                                                                         (15)
    s_j >= f_i                          for every precedence edge i -> j of tau_new               (16)
    s_i >= f_j - M_ij (1 - o_ij),  s_j >= f_i - M_ji o_ij    per member, pairs of unordered nodes (17-20)
    s_i <= M b_i (i in V),  sum_{i in V} b_i <= |V| - 1      the robot starts one of V at time 0  (21-22)
    z >= f_i                                                                                      (23)
with f_i = s_i + d_i (eq. 8).

The naive model (M = sum of durations, an order binary for every same-member pair) is far too slow
(measured in the design notes). The one of milp.py is strengthened as follows; every item keeps all schedules of
makespan <= UB, so it keeps an optimal one:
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
Since the exact branch and bound of bnb.py proves most steps in milliseconds, it runs first
(after a lighter heuristic); the MILP only gets the time the search leaves. With a node budget (lockstep: every
shipped team file) the MILP never runs: the branch and bound decides, proven or stopped on its budget, and
ScheduleResult.method says which (also in the planner's Schedule message). The search runs on
the time-reversed problem first (s'_i = C - f_i: every edge turned round, the robot's V node of eqs. 21-22 and a
subtask in progress last on their member), then forward on what budget is left; see exact_search.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Mapping, Sequence

from protocols.kitting import HUMAN, ROBOT, ScheduledTask

from ..status import SolveStatus
from .bnb import branch_and_bound
from .heuristic import heuristic
from .instance import EPS, Instance, reversed_instance
from .milp import solve_milp_schedule


@dataclass(frozen=True)
class ScheduleParams:
    """Solver settings (all *chosen* here; the paper only says "a time limit" and "warm start")."""

    time_limit_s: float = 0.08
    node_limit: int | None = None  # set for reproducible runs (lockstep): stop on work, not on time
    heuristic_restarts: int = 20  # random priority weightings besides the fixed ones
    local_search_passes: int = 30
    perturbation_iters: int = 40  # priority-space search steps after the list schedules
    seed: int = 0
    # exact branch and bound (bnb.py) after the heuristic; with node_limit set it stops after
    # node_limit * bnb_nodes_per_limit_node search nodes (deterministic), otherwise at time_limit_s
    use_bnb: bool = True
    bnb_nodes_per_limit_node: int = 20
    # the search's budget (nodes or time): bnb_forward_probe of it for a short forward search, bnb_reverse_share
    # of the rest for the time-reversed problem, the remainder forward again (see exact_search; share 0: forward only)
    bnb_forward_probe: float = 0.1
    bnb_reverse_share: float = 0.8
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
    status: SolveStatus  # BOUND (the heuristic met the lower bound), OPTIMAL, TIME_LIMIT, OTHER, INFEASIBLE, EMPTY
    solve_s: float
    heuristic_makespan: float
    milp_s: float = 0.0
    n_order_binaries: int = 0
    sequences: dict[str, tuple[tuple[str, int], ...]] = field(default_factory=dict)  # member -> node keys
    method: str = ""  # what produced the schedule: METHOD_BOUND, METHOD_BNB, METHOD_MILP or METHOD_MILP_ONLY


# what produced a schedule (ScheduleResult.method, the Schedule message's ``method``); proven_optimal says the rest
METHOD_BOUND = "list schedule (met the lower bound)"
METHOD_BNB = "branch and bound"  # proven, or stopped on its node budget (lockstep) or time
METHOD_MILP = "branch and bound, then the HiGHS MILP"  # on the time the search left (not with a node budget)
METHOD_MILP_ONLY = "HiGHS MILP"  # use_bnb off


def exact_search(inst: Instance, ub: float, seqs: list[list[int]], params: ScheduleParams,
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
                                 deadline=t_end, before_v=inst.Z0)
            used += r.nodes
            if r.seqs is not None:
                ev = inst.evaluate(r.seqs)
                if ev is not None and ev[0] < ub - EPS:
                    ub, seqs = ev[0], r.seqs
            if r.proven:
                return ub, seqs, True
            continue
        if rev_order is None:
            first = next((i for i in seqs[1] if i in inst.V), None)
            rev_order = sorted(((reversed_instance(inst, v), v) for v in (inst.V or [None])),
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
        return ScheduleResult(True, (), 0.0, 0.0, True, SolveStatus.EMPTY, time.perf_counter() - t0, 0.0,
                              method=METHOD_BOUND)
    inst = Instance(nodes, robot_must_start)
    prev_idx = None
    if previous:
        key_to_i = {nd.key: i for i, nd in enumerate(inst.nodes)}
        prev_idx = [[key_to_i[k] for k in previous.get(mname, ()) if k in key_to_i] for mname in (HUMAN, ROBOT)]
    ub, seqs = heuristic(inst, prev_idx, restarts=params.heuristic_restarts,
                          perturbation_iters=params.perturbation_iters,
                          local_search_passes=params.local_search_passes, seed=params.seed)
    if seqs is None:
        return ScheduleResult(False, (), float("inf"), inst.lb, False, SolveStatus.INFEASIBLE, time.perf_counter() - t0,
                              float("inf"))
    heur = ub
    status, proven, milp_s, n_o = SolveStatus.BOUND, True, 0.0, 0
    method = METHOD_BOUND
    lower = inst.lb
    if ub > inst.lb + max(EPS, 1e-7 * ub):
        proven = False
        status = SolveStatus.TIME_LIMIT
        deadline = t0 + params.time_limit_s
        if params.use_bnb:
            method = METHOD_BNB
            budget = None if params.node_limit is None else params.node_limit * params.bnb_nodes_per_limit_node
            ub, seqs, found_proof = exact_search(inst, ub, seqs, params, budget, deadline)
            if found_proof:
                proven, status, lower = True, SolveStatus.OPTIMAL, ub
        t_left = deadline - time.perf_counter()
        # with a node budget the search's budget is the work limit: no MILP after it (it would cost seconds)
        if not proven and params.milp_fallback and (
            not params.use_bnb or (params.node_limit is None and t_left > 0.005)
        ):
            out = solve_milp_schedule(inst, ub, seqs, params.node_limit, max(t_left, 0.005))
            method = METHOD_MILP if params.use_bnb else METHOD_MILP_ONLY
            if out is not None:
                res, n_o = out
                milp_s = res.solve_s
                if res.x is not None:
                    s = res.x[:inst.n]
                    cand = [sorted((i for i in range(inst.n) if inst.member[i] == m),
                                   # rounded: a zero-time node and one starting at the same time must not
                                   # swap on the solver's noise
                                   key=lambda i: (round(s[i], 6), round(s[i] + inst.d[i], 6), i)) for m in (0, 1)]
                    ev = inst.evaluate(cand)
                    if ev is not None and ev[0] < ub - EPS:
                        ub, seqs = ev[0], cand
                proven = res.proven_optimal or res.bound >= ub - 1e-6 * max(1.0, ub)
                lower = ub if proven else max(lower, res.bound)
                status = SolveStatus.OPTIMAL if proven else res.status
    val, start = inst.evaluate(seqs)
    entries = tuple(
        ScheduleEntry(nd.kind, nd.subtask, nd.member, start[i], start[i] + inst.d[i]) for i, nd in enumerate(inst.nodes)
    )
    sequences = {mname: tuple(inst.nodes[i].key for i in seqs[m]) for m, mname in enumerate((HUMAN, ROBOT))}
    return ScheduleResult(True, entries, val, min(lower, val), proven, status, time.perf_counter() - t0, heur, milp_s,
                          n_o, sequences, method)
