"""Tabu search on the makespan (no objective term; the preference bounds of eqs. 16-17 and the load cap
of the max-workload objective allowed), in the style of Mastrolilli & Gambardella (2000) for the
flexible job-shop, extended to the second order a subtask sits in (its unary resource, eqs. 12-13), to
windows and deadlines (eqs. 8-9), with the critical-block moves of Nowicki & Smutnicki's job-shop tabu
search (N5) and its successors (N6-style) on every member and resource order.

Each iteration computes heads and tails once and, for every critical subtask v, ranks moves by the
estimated longest path through the moved subtasks: v to the best position of M&G's range (after
every subtask that must precede it, before every one that must follow it) on each member allowed
to do it, v within its resource's order, both at once (joint: to another member; twin: on its own
member, moved in both orders, for two subtasks adjacent on a member and a station alike cannot pass
each other in one order alone), v swapped with a subtask of another member (load balance), and the
block moves (an N5 swap of such a pair made in both orders). The best few are timed exactly (cycles, windows
and deadlines checked) in that order: the first that shortens the schedule is taken at once, else
the best non-tabu one even if worse, a move that would put a subtask back where it came from being
tabu for a few iterations. After `stall` iterations without a new best, the search restarts from the
best with a few random moves.

With deadlines (eq. 9) the search is soft by default: every subtask gets a sink arc of weight
max(0, T - d_i) for the best makespan T found (kernels.search.retarget), so the longest path is
F = max(makespan, T + the largest lateness) and a move that makes a subtask late is worse by how late it
makes it, instead of being ruled out; only schedules on time become the best. A search may also start
from a schedule that misses deadlines (``repair_deadlines``): it then minimises the lateness first.

The loops are array code (the kernels package), compiled by numba; ``critical_tabu`` runs them in chunks
of iterations between looks at the clock. With ``max_iters`` the search is deterministic: the same
iterations, whatever the machine's speed.
"""
from __future__ import annotations

import math
import random
import time

import numpy as np

from .improve import Solution, make_solution
from .kernels import HAVE_NUMBA, moves, search, temporal
from .kernels.moves import INSERT, JOINT, REORDER, SWAP
from .model import INF, Compiled, is_integral


class Times:
    """Heads r, tails q (incl. own duration, windows ignored), durations p, makespan and the
    neighbours of every subtask on its member and resource orders (-1: none)."""
    __slots__ = ("cmax", "r", "q", "p", "mpred", "msucc", "rpred", "rsucc")

    def __init__(self, cmax, r, q, p, mpred, msucc, rpred, rsucc) -> None:
        self.cmax, self.r, self.q, self.p = cmax, r, q, p
        self.mpred, self.msucc, self.rpred, self.rsucc = mpred, msucc, rpred, rsucc


def problem_arrays(cp: Compiled) -> tuple:
    """The kernels' form of the problem (see the kernels package), built once per compiled problem."""
    got = getattr(cp, "_kernel_arrays", None)
    if got is not None:
        return got
    n, m = cp.n, cp.m
    dur = np.full((n, m), -1.0)
    cap_ptr = np.zeros(n + 1, dtype=np.int64)
    cap_idx = []
    for i in range(n):
        for a in cp.cap[i]:
            dur[i, a] = cp.dur[i][a]
            cap_idx.append(a)
        cap_ptr[i + 1] = len(cap_idx)

    def csr(lists):
        ptr = np.zeros(n + 1, dtype=np.int64)
        idx, w = [], []
        for i, out in enumerate(lists):
            for v, c in out:
                idx.append(v)
                w.append(c)
            ptr[i + 1] = len(idx)
        return ptr, np.array(idx, dtype=np.int64), np.array(w, dtype=float)

    ps = csr(cp.psucc)
    pp = csr(cp.ppred)
    wo = csr(cp.wout)
    pr = cp.problem.preferences
    part, pmask = -1, np.zeros(n, dtype=np.bool_)
    bounds = np.array([0.0, INF, 0.0, INF])
    if pr is not None and cp.pref is not None:
        part = cp.pref[0]
        for i in cp.pref[1]:
            pmask[i] = True
        bounds = np.array([pr.k_pref_lb, INF if pr.k_pref_ub is None else pr.k_pref_ub, pr.k_nonpref_lb,
                           INF if pr.k_nonpref_ub is None else pr.k_nonpref_ub], dtype=float)
    win = cp.win
    P = (n, m, cp.nmach, dur, cap_ptr, np.array(cap_idx, dtype=np.int64), np.array(cp.res, dtype=np.int64),
         np.array(cp.release, dtype=float), np.array(cp.deadline, dtype=float), ps[0], ps[1], ps[2],
         pp[0], pp[1], pp[2], wo[0], wo[1], wo[2], np.array([w[0] for w in win], dtype=np.int64),
         np.array([w[1] for w in win], dtype=np.int64), np.array([w[2] for w in win], dtype=float),
         float(cp.horizon), np.array([int(cp.has_windows), int(cp.has_deadlines), part, 0], dtype=np.int64),
         pmask, bounds, np.zeros(n))
    cp._kernel_arrays = P
    return P


def soft_arrays(P: tuple) -> tuple:
    """P with soft deadlines (flags[3]) and sink arcs of its own (``retarget`` writes them)."""
    flags = P[22].copy()
    flags[3] = 1
    return P[:22] + (flags,) + P[23:25] + (np.zeros(P[0]),)


def _state(cp: Compiled, assign, seqs) -> tuple:
    n, nmach = cp.n, cp.nmach
    A = np.zeros((3, n), dtype=np.int64)
    SEQ = np.zeros((3, nmach, n + 1), dtype=np.int64)
    SL = np.zeros((3, nmach), dtype=np.int64)
    A[0] = assign
    for k, s in enumerate(seqs):
        SEQ[0, k, :len(s)] = s
        SL[0, k] = len(s)
    return A, SEQ, SL, A[0].copy(), SEQ[0].copy(), SL[0].copy()


def _lists(cp: Compiled, A, SEQ, SL) -> tuple[list[int], list[list[int]]]:
    return [int(a) for a in A], [[int(x) for x in SEQ[k, :SL[k]]] for k in range(cp.nmach)]


def _new_tabu():
    if HAVE_NUMBA:
        from numba import types
        from numba.typed import Dict
        return Dict.empty(key_type=types.int64, value_type=types.int64)
    return {}


def network_times(cp: Compiled, assign, seqs) -> Times | None:
    """Times on the full temporal network (member and resource orders, windows, deadlines), or None when
    the orders are infeasible (kernels.temporal.times)."""
    P = problem_arrays(cp)
    A, SEQ, SL, _, _, _ = _state(cp, assign, seqs)
    n = cp.n
    p, r, q = np.zeros(n), np.zeros(n), np.zeros(n)
    ints = np.zeros((6, n), dtype=np.int64)
    stack = np.zeros(17 * n + len(cp.win) + 8, dtype=np.int64)
    c = temporal.times(P, A[0], SEQ[0], SL[0], p, r, q, ints[0], ints[5], ints[1], ints[2], ints[3], ints[4],
                       stack)
    if c < 0:
        return None
    return Times(float(c), r.tolist(), q.tolist(), p.tolist(), *(ints[k].tolist() for k in range(1, 5)))


def _mg_moves(cp: Compiled, assign, seqs, T: Times, rng: random.Random, blocks: bool = True) -> list[tuple]:
    """The candidate moves (estimate, tiebreak, kind, v, k, pos, x) of the current schedule, best first
    (kernels.moves.gen_moves)."""
    P = problem_arrays(cp)
    A, SEQ, SL, _, _, _ = _state(cp, assign, seqs)
    n, nmach = cp.n, cp.nmach
    ctl = np.array([0, 0, rng.randrange(1, 2 ** 31 - 1), 0, 0, 0, 0, 4], dtype=np.int64)
    arr = [np.array(x, dtype=float) for x in (T.r, T.p, T.q)]
    links = [np.array(x, dtype=np.int64) for x in (T.mpred, T.msucc, T.rpred, T.rsucc)]
    cand, cnt = moves.gen_moves(P, A[0], SEQ[0], SL[0], T.cmax, *arr, *links, np.zeros(n, dtype=np.int64),
                                np.zeros(n, dtype=np.int64), np.zeros((nmach, n + 1)), np.zeros((nmach, n + 1)),
                                np.zeros((16, moves.NC)), ctl, blocks, np.zeros(moves.MAXBLOCK, dtype=np.int64),
                                np.zeros(moves.MAXBLOCK))
    out = [(float(c[0]), float(c[1]), int(c[2]), int(c[3]), int(c[4]), int(c[5]), int(c[6])) for c in cand[:cnt]]
    out.sort()
    return out


def apply_mg_move(cp: Compiled, seqs, assign, kind, v, k, pos, x) -> tuple[list[int], list[list[int]]]:
    """The (assign, seqs) after a move of _mg_moves; the inputs are not changed."""
    P = problem_arrays(cp)
    A, SEQ, SL, _, _, _ = _state(cp, assign, seqs)
    moves.apply_move(P, A[0], SEQ[0], SL[0], kind, v, k, pos, x)
    return _lists(cp, A[0], SEQ[0], SL[0])


def critical_tabu(cp: Compiled, sol: Solution, deadline: float, lower_bound: float = 0.0,
                  rng: random.Random | None = None, top: int = 2, stall: int | None = None,
                  max_iters: int | None = None, load_cap: float | None = None, info: dict | None = None,
                  blocks: bool = True, attempts: int | None = None, soft: bool | None = None) -> Solution:
    """Tabu search on the makespan (no objective term) until ``deadline`` (a perf_counter time) or
    ``max_iters`` iterations; returns a Solution checked by graph.evaluate, never worse than `sol`.
    ``load_cap``: no member's work (expected durations) may exceed it (the max-workload objective keeps
    its optimum while the makespan improves). ``info``: "iterations" and "seconds" are added to it.
    ``attempts``: moves timed per iteration, per move of the `top` (infeasible ones included; default 4,
    16 with hard deadlines, which make many moves infeasible). ``soft`` (default: when the problem has
    deadlines): deadlines weigh in the objective instead of ruling moves out (kernels.search.retarget), so
    the search may pass through late schedules; only schedules on time are kept."""
    if sol.ev.makespan <= lower_bound + 1e-6:
        return sol
    found = _search(cp, sol.assign, sol.seqs, sol.ev.makespan, deadline, lower_bound, rng, top, stall,
                    max_iters, load_cap, info, blocks, attempts, soft)
    out = make_solution(cp, *found) if found is not None else None
    return out if out is not None and out.obj <= sol.obj + 1e-9 else sol


def repair_deadlines(cp: Compiled, assign, seqs, deadline: float, *, target: float, lower_bound: float = 0.0,
                     rng: random.Random | None = None, max_iters: int | None = None,
                     info: dict | None = None, late: list | None = None) -> Solution | None:
    """From orders that keep the windows but miss deadlines: the soft-deadline tabu search, which first
    minimises F = max(makespan, target + the largest lateness) (``target``: say the start's makespan without
    the deadlines; -inf: the makespan alone, the total lateness breaking ties) and, once a schedule is on
    time, its makespan; until ``deadline`` or ``max_iters``. The best schedule on time, or None; then
    ``late`` (if given) gets the best late (assign, seqs)."""
    found = _search(cp, assign, seqs, None, deadline, lower_bound, rng, max_iters=max_iters, info=info,
                    soft=True, target=target, late=late)
    return make_solution(cp, *found) if found is not None else None


def _search(cp, assign, seqs, value, deadline, lower_bound=0.0, rng=None, top=2, stall=None, max_iters=None,
            load_cap=None, info=None, blocks=True, attempts=None, soft=None, target=None, late=None):
    """The kernels' search from (assign, seqs), whose makespan is ``value`` (None: it misses deadlines);
    the best (assign, seqs) found, or None when a late start found nothing on time."""
    soft = cp.has_deadlines if soft is None else soft and cp.has_deadlines
    if attempts is None:
        attempts = 16 if cp.has_deadlines and not soft else 4
    rng = rng or random.Random(0)
    if HAVE_NUMBA and not _WARM:
        # the compiled kernels are loaded from numba's cache once per process (or compiled, the first time
        # ever): the search gets its time after that
        deadline += warm_up()
    t0 = time.perf_counter()
    P = problem_arrays(cp)
    theta = 0.5 if is_integral(cp) else 1e-6  # see kernels.search.retarget
    if soft:
        P = soft_arrays(P)
        search.retarget(P, float(value if value is not None else target if target is not None else cp.horizon),
                        theta)
    S = _state(cp, assign, seqs)
    W = search.workspace(cp.n, cp.nmach, len(cp.win))
    tabu = _new_tabu()
    stall = stall or max(200, 4 * cp.n)
    ctl = np.array([0, 0, rng.randrange(1, 2 ** 31 - 1), stall, top, int(blocks), 0, attempts], dtype=np.int64)
    fctl = np.array([math.inf if value is None else float(value), lower_bound,
                     math.inf if load_cap is None else float(load_cap), 0.0 if value is None else 1.0, theta])
    chunk = 4
    while True:
        todo = chunk if max_iters is None else min(chunk, max_iters - int(ctl[0]))
        if todo <= 0:
            break
        c0 = time.perf_counter()
        status = search.run(P, S, tabu, ctl, fctl, todo, W)
        now = time.perf_counter()
        if status != 0 or now >= deadline:
            break
        # chunks of about 5 ms between looks at the clock, never past the deadline by more than one
        per = (now - c0) / todo
        chunk = max(1, min(100000, int(min(0.005, deadline - now) / max(per, 1e-7))))
    if info is not None:
        info["iterations"] = info.get("iterations", 0) + int(ctl[0])
        info["seconds"] = info.get("seconds", 0.0) + time.perf_counter() - t0
    if fctl[3] == 0.0:
        if late is not None:
            late[:] = _lists(cp, S[3], S[4], S[5])
        return None
    return _lists(cp, S[3], S[4], S[5])


_WARM = False


def warm_up() -> float:
    """Compile the kernels (numba caches them on disk: later processes load them); returns seconds.
    Once per process: later calls return 0 at once."""
    global _WARM
    t0 = time.perf_counter()
    if HAVE_NUMBA and not _WARM:
        _WARM = True
        from .construct import serial_schedule
        from .generate import fetchbuild_instance
        from .model import compile_problem
        cp = compile_problem(fetchbuild_instance(3, 12, 0))
        got = serial_schedule(cp)
        if got is not None:
            critical_tabu(cp, make_solution(cp, got[0], got[1]), time.perf_counter() + 600.0, max_iters=3)
    return time.perf_counter() - t0


__all__ = ["critical_tabu", "repair_deadlines", "network_times", "apply_mg_move", "warm_up", "INSERT", "REORDER",
           "JOINT", "SWAP", "INF"]
