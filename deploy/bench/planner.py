"""Benchmark of the kitting planner's decision latency (belief update + allocation + scheduling).

Seeded episodes: a random colour pattern, a random partially completed board, a random belief history; then
decision steps driven by a crude random simulation of both members (placements, mistakes, assignments,
fixes, members busy mid-subtask), each step planned with the previous step's result as warm start. Every
step's schedule is also solved by CP-SAT (ortools) on the same tau_new as an independent reference.

    python -c "from deploy.bench.planner import run; print(run())"
"""

from __future__ import annotations

import random
import time
from typing import Callable

import numpy as np

from planner.kitting.belief import BeliefState, ErrorObs, FollowObs
from planner.kitting.planner import (
    R1_SELECT, R2_ASSIGN, R3_RETURN, R4_PERFORM, R5_CANCEL, R6_REJECT, BoardState, Busy, PlannerParams, decide,
)
from protocols.kitting import FIX, HUMAN, PLACE, ROBOT, SUBTASK_IDS, chain_predecessor

DRAW_ORDER = ("green", "pink", "orange", "blue")  # the order the bench's patterns were drawn in (same instances)

TARGET_P95_MS = 100.0
TARGET_PROVEN_SHARE = 0.99  # #20 (was 0.95)

S_INIT, S_ARC, S_ARI, S_MIS, S_AH, S_OK = (
    "initial", "assigned_robot_correct", "assigned_robot_incorrect", "misplaced", "assigned_human", "placed_correct",
)


def cpsat_makespan(nodes, robot_must_start: bool, time_limit_s: float = 10.0) -> tuple[float, bool]:
    """Reference optimum of the same scheduling problem (eqs. 15-23) with CP-SAT, in milliseconds resolution.
    Returns (makespan in seconds re-evaluated exactly from CP-SAT's member orders, proven optimal)."""
    from ortools.sat.python import cp_model

    n = len(nodes)
    if n == 0:
        return 0.0, True
    scale = 1000
    d = [int(round(nd.duration * scale)) for nd in nodes]
    horizon = sum(d) + 1
    m = cp_model.CpModel()
    s = [m.NewIntVar(0, horizon, f"s{i}") for i in range(n)]
    iv = {HUMAN: [], ROBOT: []}
    for i, nd in enumerate(nodes):
        iv[nd.member].append(m.NewIntervalVar(s[i], d[i], s[i] + d[i], f"iv{i}"))
        if nd.in_progress:
            m.Add(s[i] == 0)
        for p in nd.preds:
            m.Add(s[i] >= s[p] + d[p])
    busy = {nd.member: i for i, nd in enumerate(nodes) if nd.in_progress}
    for i, nd in enumerate(nodes):
        b = busy.get(nd.member)
        if b is not None and b != i:
            m.Add(s[i] >= s[b] + d[b])
    for mem in (HUMAN, ROBOT):
        m.AddNoOverlap(iv[mem])
    if robot_must_start and ROBOT not in busy:
        # eqs. 21-22 as the planner reads 000 Appendix B: V holds the robot's placements free to start now
        # (never an assignment or a fix); with none, the constraint does not apply
        v = [i for i, nd in enumerate(nodes) if nd.member == ROBOT and not nd.preds and nd.kind == PLACE]
        if v:
            lits = [m.NewBoolVar(f"b{i}") for i in v]
            for lit, i in zip(lits, v):
                m.Add(s[i] == 0).OnlyEnforceIf(lit)
            m.AddBoolOr(lits)
    z = m.NewIntVar(0, horizon, "z")
    for i in range(n):
        m.Add(z >= s[i] + d[i])
    m.Minimize(z)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = time_limit_s
    solver.parameters.num_workers = 2
    st = solver.Solve(m)
    if st not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return float("inf"), False
    # exact float makespan of CP-SAT's member orders (removes the rounding of durations)
    starts = [solver.Value(x) for x in s]
    return _semi_active_makespan(nodes, starts), st == cp_model.OPTIMAL


def _semi_active_makespan(nodes, starts) -> float:
    order = sorted(range(len(nodes)), key=lambda i: (starts[i], starts[i] + nodes[i].duration, i))
    finish = [0.0] * len(nodes)
    free = {HUMAN: 0.0, ROBOT: 0.0}
    start = [0.0] * len(nodes)
    for i in order:  # CP-SAT starts respect precedence, so this order is a topological order
        nd = nodes[i]
        t = max([free[nd.member]] + [finish[p] for p in nd.preds])
        start[i] = t
        finish[i] = t + nd.duration
        free[nd.member] = finish[i]
    return max(finish)


# -- a crude random simulation of the team, to produce realistic decision steps -----------------------------
def _random_board(rng: random.Random) -> tuple[BoardState, BeliefState]:
    pattern = tuple(rng.choice(DRAW_ORDER) for _ in SUBTASK_IDS)
    states = {i: S_INIT for i in SUBTASK_IDS}
    fill = rng.random()
    for w in range(4):
        k = sum(rng.random() < fill for _ in range(5))
        for spot in range(k):
            states[w * 5 + spot + 1] = S_OK
        nxt = w * 5 + k + 1
        if k < 5:
            r = rng.random()
            if r < 0.15:
                states[nxt] = S_MIS
            elif r < 0.25:
                states[nxt] = S_ARC
            elif r < 0.3:
                states[nxt] = S_ARI
        for i in range(w * 5 + k + 1, w * 5 + 6):
            if states[i] == S_INIT and rng.random() < 0.2:
                states[i] = S_AH
    belief = BeliefState.initial()
    for _ in range(rng.randrange(0, 12)):
        belief = belief.observe(rng.choice(list(FollowObs)), rng.choice([None, ErrorObs.CORRECT, ErrorObs.CORRECT,
                                                                         ErrorObs.ERROR]))
    return BoardState(pattern, states), belief


def _startable(states, i):
    p = chain_predecessor(i)
    return states[i] != S_OK and (p is None or states[p] == S_OK)


def _simulate_event(rng: random.Random, board: BoardState, result, p_err: float):
    """Apply one event (the robot's action, or a random human action); return (board, observations)."""
    states = dict(board.states)
    busy = dict(board.busy)
    obs: list[tuple] = []
    a = result.action
    robot_turn = rng.random() < 0.5
    if busy and rng.random() < 0.5:  # someone finishes what they are doing
        member = rng.choice(sorted(busy))
        b = busy.pop(member)
        if b.kind == FIX:
            states[b.subtask] = S_INIT
        elif member == ROBOT:
            states[b.subtask] = S_OK
        else:
            wrong = rng.random() < p_err
            states[b.subtask] = S_MIS if wrong else S_OK
            obs.append((None, ErrorObs.ERROR if wrong else ErrorObs.CORRECT))
    elif robot_turn and a.subtask is not None:
        i = a.subtask
        if a.code in (R1_SELECT, R4_PERFORM) and ROBOT not in busy:
            busy[ROBOT] = Busy(i, PLACE, None)
        elif a.code == R3_RETURN and ROBOT not in busy:
            busy[ROBOT] = Busy(i, FIX, None)
        elif a.code == R2_ASSIGN:
            states[i] = S_AH
        elif a.code in (R5_CANCEL, R6_REJECT):
            states[i] = S_INIT
    elif HUMAN not in busy:
        cands = [i for i in SUBTASK_IDS if _startable(states, i) and states[i] != S_MIS
                 and all(b.subtask != i for b in busy.values())]
        if cands:
            i = rng.choice(cands)
            r = rng.random()
            if r < 0.25 and states[i] == S_INIT:  # H2: assign to the robot
                states[i] = S_ARI if rng.random() < p_err else S_ARC
                obs.append((FollowObs.ASSIGN_TO_ROBOT, None))
            elif r < 0.35 and states[i] == S_AH:  # refrain
                states[i] = S_INIT
                obs.append((FollowObs.REFRAIN_ROBOT_ASSIGNMENT, None))
            elif states[i] in (S_INIT, S_AH):
                busy[HUMAN] = Busy(i, PLACE, rng.uniform(0.1, 1.0) * 8.0)
                if states[i] == S_AH:
                    obs.append((FollowObs.PERFORM_ROBOT_ASSIGNMENT, None))
    # keep the board consistent: nothing busy on a placed spot
    busy = {m: b for m, b in busy.items() if states[b.subtask] != S_OK and (b.kind != FIX or states[b.subtask] == S_MIS)}
    return BoardState(board.pattern, states, busy), obs


def run(progress: Callable[[str], None] | None = None, quick: bool = False, *, episodes: int | None = None,
        steps_per_episode: int = 15, seed: int = 20240501, reference: bool = True) -> dict:
    episodes = episodes if episodes is not None else (5 if quick else 40)
    rng = random.Random(seed)
    params = PlannerParams()
    lat_ms: list[float] = []
    cpu_ms: list[float] = []  # process CPU time of the same steps: tells the algorithm from a loaded machine
    proven: list[bool] = []
    gaps: list[float] = []
    ref_unproven = 0
    milp_steps = 0
    total = episodes * steps_per_episode
    done = 0
    for _ in range(episodes):
        board, belief = _random_board(rng)
        p_err = rng.choice([0.0, 0.05, 0.2])
        previous = None
        pending_obs: list[tuple] = []
        for _ in range(steps_per_episode):
            if all(board.states[i] == S_OK for i in SUBTASK_IDS):
                break
            t0, c0 = time.perf_counter(), time.process_time()
            belief, result = decide(board, belief, pending_obs, params, previous)
            lat_ms.append((time.perf_counter() - t0) * 1000.0)
            cpu_ms.append((time.process_time() - c0) * 1000.0)
            proven.append(result.proven_optimal)
            if result.schedule is not None and result.schedule.status not in ("bound", "empty"):
                milp_steps += 1
            if reference and result.schedule is not None:
                ref, ref_opt = cpsat_makespan(result.tau_new, ROBOT not in board.busy)
                ref_unproven += 0 if ref_opt else 1
                if ref > 0:
                    gaps.append((result.makespan - ref) / ref)
            previous = result
            board, pending_obs = _simulate_event(rng, board, result, p_err)
            done += 1
            if progress is not None and done % 50 == 0:
                progress(f"{done}/{total} decision steps, p95 so far {np.percentile(lat_ms, 95):.1f} ms")
    lat = np.array(lat_ms)
    return {
        "steps": int(lat.size),
        "p50_ms": float(np.percentile(lat, 50)),
        "p95_ms": float(np.percentile(lat, 95)),
        "max_ms": float(lat.max()),
        "p50_cpu_ms": float(np.percentile(cpu_ms, 50)),
        "p95_cpu_ms": float(np.percentile(cpu_ms, 95)),
        "max_cpu_ms": float(max(cpu_ms)),
        "proven_optimal_share": float(np.mean(proven)),
        "max_gap_vs_reference": float(max(gaps)) if gaps else None,
        "steps_needing_milp": milp_steps,
        "reference_unproven": ref_unproven,
        "seed": seed,
        "targets": {"p95_ms": f"<= {TARGET_P95_MS:g}", "proven_optimal_share": f">= {TARGET_PROVEN_SHARE:g}",
                    "max_gap_vs_reference": "<= 0.01"},
    }


if __name__ == "__main__":
    print(run())
