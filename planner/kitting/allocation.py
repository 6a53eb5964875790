"""Task allocation MILP (000 eqs. 1-4, 10, 11-14), solved with HiGHS.

q_i = 1: subtask i goes to the human, q_i = 0: to the robot. Minimise z (eq. 11) subject to

    z - sum_i q_i (t_i^h p_f + c_f (1 - p_f) + c_v x_i^robot) >= L_h                              (12)
    z - sum_i (1 - q_i) (t_i^r + p_e c_e + c_v x_i^human)     >= L_r                              (13)
    sum_{i in U} q_i <= |U| - 1                     (robot gets one subtask it can start now)   (14)
    no-good cut for each excluded allocation X_bar                        (constraint 3 of eq. 1-4)

The costs are eq. 10 in expectation over the belief (it is linear in alpha_f and alpha_e, so the expectation
uses p_f = E[alpha_f], p_e = E[alpha_e]). L_h, L_r are work already committed that the allocation cannot move
(a subtask in progress, the robot's fixes of misplaced blocks); the paper has none, adding them keeps z the
real min-max load. A small tie-break (``tie_break`` x total cost) picks, among min-max-optimal allocations, one
that does not load the non-bottleneck member with needless work; identical subtasks (same costs, same U
membership) are ordered by a symmetry-breaking row (q_a >= q_b for a < b) unless no-good cuts are present.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from ..highs_milp import RowBuilder, solve_milp
from ..status import SolveStatus
from protocols.kitting import HUMAN, ROBOT


@dataclass(frozen=True)
class AllocationParams:
    """Constants of eq. 10 and the solver settings. The paper gives no values for c_f, c_e, c_v; all *chosen*.

    - c_f = 30 s: penalty for giving a subtask to a human who prefers to lead (eq. 10). *chosen*: about three
      far-table trips of the human, so that a leading human (alpha_f -> 0) costs more than the robot's far trip.
    - c_e = 30 s: penalty for the robot doing a subtask the human could be guided through (eq. 10). *chosen*.
    - c_v = 5 s: switch penalty for reallocating a subtask already allocated to the other member. *chosen*.
    - tie_break = 1e-3: weight of the total cost in the objective, below any makespan difference. *chosen*.
    - time_limit_s = 0.05, symmetry_breaking = True.
    """

    c_f: float = 30.0
    c_e: float = 30.0
    c_v: float = 5.0
    tie_break: float = 1e-3
    time_limit_s: float = 0.05
    node_limit: int | None = None  # set for reproducible runs (lockstep): stop on work, not on time
    symmetry_breaking: bool = True


@dataclass(frozen=True)
class OpenSubtask:
    """One subtask to allocate. ``allocated_to`` is the member it is already allocated to (x^human / x^robot
    of eq. 10), or None. ``robot_can_start_now`` marks the set U of eq. 14."""

    subtask: int
    t_human: float
    t_robot: float
    allocated_to: str | None = None
    robot_can_start_now: bool = False


@dataclass(frozen=True)
class AllocationResult:
    allocation: dict[int, str]  # subtask -> member
    objective: float  # z of eq. 11 (max expected cost)
    human_cost: float
    robot_cost: float
    proven_optimal: bool
    status: SolveStatus
    solve_s: float
    feasible: bool = True
    costs: dict[int, tuple[float, float]] = field(default_factory=dict)  # subtask -> (C(human), C(robot))


def expected_costs(
    item: OpenSubtask, p_follow: float, p_error: float, params: AllocationParams
) -> tuple[float, float]:
    """E[C_tau_i(human)], E[C_tau_i(robot)] of eq. 10 under the belief means."""
    c_h = item.t_human * p_follow + params.c_f * (1.0 - p_follow) + (params.c_v if item.allocated_to == ROBOT else 0.0)
    c_r = item.t_robot + p_error * params.c_e + (params.c_v if item.allocated_to == HUMAN else 0.0)
    return c_h, c_r


def solve_allocation(
    items: Sequence[OpenSubtask],
    p_follow: float,
    p_error: float,
    params: AllocationParams | None = None,
    *,
    human_fixed_load: float = 0.0,
    robot_fixed_load: float = 0.0,
    exclude: Sequence[Mapping[int, str]] = (),
    warm_start: Mapping[int, str] | None = None,
) -> AllocationResult:
    """Solve eqs. 11-14 (Algorithm 1 line 9). ``exclude`` lists allocations found unschedulable (no-goods)."""
    t0 = time.perf_counter()
    params = params or AllocationParams()
    items = sorted(items, key=lambda it: it.subtask)
    n = len(items)
    ids = [it.subtask for it in items]
    costs = {it.subtask: expected_costs(it, p_follow, p_error, params) for it in items}
    ch = np.array([costs[i][0] for i in ids])
    cr = np.array([costs[i][1] for i in ids])
    if n == 0:
        return AllocationResult({}, max(human_fixed_load, robot_fixed_load), human_fixed_load, robot_fixed_load,
                                True, SolveStatus.OPTIMAL, time.perf_counter() - t0, True, {})
    zi = n  # column of z
    # objective: z + tie_break * (sum q ch + sum (1-q) cr)  (the constant tie_break * sum cr is dropped)
    cost = np.concatenate([params.tie_break * (ch - cr), [1.0]])
    col_lo = np.zeros(n + 1)
    col_hi = np.concatenate([np.ones(n), [np.inf]])
    integer = np.concatenate([np.ones(n, dtype=bool), [False]])
    rows = RowBuilder()
    allq = np.arange(n)
    rows.add(np.append(allq, zi), np.append(-ch, 1.0), lo=human_fixed_load)  # eq. 12
    rows.add(np.append(allq, zi), np.append(cr, 1.0), lo=float(cr.sum()) + robot_fixed_load)  # eq. 13
    u = [k for k, it in enumerate(items) if it.robot_can_start_now]
    if u:
        rows.add(u, np.ones(len(u)), hi=len(u) - 1)  # eq. 14
    pos = {sid: k for k, sid in enumerate(ids)}
    n_cuts = 0
    for bad in exclude:
        if set(bad) != set(ids):
            continue  # an exclusion for another problem (other remaining subtasks) cuts nothing here
        to_h = [pos[s] for s, m in bad.items() if m == HUMAN]
        to_r = [pos[s] for s, m in bad.items() if m != HUMAN]
        # sum_{i: bar=human} (1 - q_i) + sum_{i: bar=robot} q_i >= 1
        rows.add(to_r + to_h, [1.0] * len(to_r) + [-1.0] * len(to_h), lo=1.0 - len(to_h))
        n_cuts += 1
    if params.symmetry_breaking and n_cuts == 0:
        classes: dict[tuple, list[int]] = {}
        for k, it in enumerate(items):
            classes.setdefault((round(ch[k], 9), round(cr[k], 9), it.robot_can_start_now), []).append(k)
        for members in classes.values():
            for a, b in zip(members, members[1:]):
                rows.add([a, b], [1.0, -1.0], lo=0.0)  # q_a >= q_b
    warm = None
    if warm_start is not None and set(warm_start) == set(ids):
        q = np.array([1.0 if warm_start[i] == HUMAN else 0.0 for i in ids])
        z = max(human_fixed_load + float(q @ ch), robot_fixed_load + float((1 - q) @ cr))
        warm = np.append(q, z)
    res = solve_milp(cost, col_lo, col_hi, integer, *rows.arrays(), time_limit_s=params.time_limit_s,
                     node_limit=params.node_limit,
                     warm_start=warm)
    if res.x is None:
        return AllocationResult({}, float("inf"), float("inf"), float("inf"), False, res.status,
                                time.perf_counter() - t0, False, costs)
    q = np.round(res.x[:n]).astype(int)
    alloc = {sid: (HUMAN if q[k] == 1 else ROBOT) for k, sid in enumerate(ids)}
    hc = human_fixed_load + float(q @ ch)
    rc = robot_fixed_load + float((1 - q) @ cr)
    return AllocationResult(alloc, max(hc, rc), hc, rc, res.proven_optimal, res.status,
                            time.perf_counter() - t0, True, costs)
