"""Tight deadlines (eq. 9) by relaxation and repair. Deadlines split the schedules that meet them into
islands the tabu search has trouble crossing, and the schedule it is started from (a serial schedule
that had to meet them on the way) is seldom a good one. The best schedule of the same problem without
its deadlines is often a short repair away from one that meets them. So: first the critical-path tabu
search on the makespan alone, the deadlines' total lateness breaking its ties (a schedule on time that
turns up is taken, and the search goes on from it with the deadlines soft); if none turned up, the
soft-deadline search (critical_tabu.repair_deadlines: the largest lateness weighed in makespan units)
from its best schedule, aiming at a makespan 5% above it. On the bench's contrast instances
(planner.engine.generate.contrast_instance) this found schedules that the search from the
deadline-feasible start did not reach in ten times the time, and schedules where every construction
of Tercio's loop missed a deadline.

Where the problem has stations (unary resources), a second start comes first, with a share of the time:
the bottleneck start (construct.serial_schedule, rule "bottleneck": each station kept busy, its subtasks
on their fastest members, the longest tail first), repaired directly. Contrast instances are often bound
by a station's work (10 x 100 seed 2: 442 s of station work under an optimum near 474 s), and the
other starts spread the station's subtasks over slower members (10 x 100 seed 2 at 20,000 iterations:
480 s without it, 472-477 s with it).
"""
from __future__ import annotations

import math
import random
import time

import msgspec

from .construct import serial_schedule
from .critical_tabu import repair_deadlines
from .graph import evaluate
from .improve import Solution, make_solution
from .model import Compiled, compile_problem
from .sequencer import latest_starts, sequence

TARGET_SLACK = 1.05  # the repair aims at the relaxed schedule's makespan plus 5%
BOTTLENECK_SHARE = 0.15  # of the time (or iterations): the repair of the bottleneck start, when there is one
RELAXED_SHARE = 0.35  # of the time (or iterations) for the search on the makespan alone; the rest repairs


def relaxed(cp: Compiled) -> Compiled | None:
    """cp without the deadlines that leave room (compiled once per problem), or None when none does.
    A deadline at its subtask's release plus its longest duration pins the subtask where it is (a
    reschedule's started work, replan.remaining_problem): that one is kept."""
    got = getattr(cp, "_without_deadlines", False)
    if got is False:
        p = cp.problem
        by_id = {t.id: t for t in p.subtasks}
        pins = [d for d in p.deadlines
                if d.finish_by <= by_id[d.subtask].release + max(x.ub for x in by_id[d.subtask].durations.values())
                + 1e-9]
        got = None if len(pins) == len(p.deadlines) else compile_problem(msgspec.structs.replace(p, deadlines=pins))
        cp._without_deadlines = got
    return got


def relax_and_repair(cp: Compiled, start: Solution | None, deadline: float, lower_bound: float,
                     rng: random.Random, max_iters: int | None = None, info: dict | None = None,
                     allocation: list[int] | None = None) -> Solution | None:
    """A schedule meeting every deadline found from the problem without them (see the module docstring),
    or None. The relaxed search begins from the shortest of: ``start`` (a schedule that keeps the
    windows), Tercio's sequencer on ``allocation`` without the deadlines, a serial schedule of the
    relaxed problem (its allocation sequenced when it breaks a window). Without ``start`` (nothing on
    time yet) the least late of them is repaired first, with half the time. Before them, the bottleneck
    start (a station's work first) is repaired with BOTTLENECK_SHARE of it. ``max_iters``: the
    iterations of all the searches together (deterministic)."""
    free = relaxed(cp)
    if free is None:
        return None  # every deadline pins its subtask: nothing to relax
    starts = [make_solution(free, start.assign, start.seqs) if start is not None else None]
    if allocation is not None:
        ev, seqs = sequence(free, allocation, urgency=None)
        starts.append(make_solution(free, allocation, seqs) if ev is not None else None)
    alloc: list[int] = []
    got = serial_schedule(free, alloc=alloc)
    if got is None and alloc:
        # the serial scheme broke a window: its allocation ordered by the sequencer, earliest deadline first
        ev, seqs = sequence(free, alloc, urgency=latest_starts(cp, alloc))
        got = (alloc, seqs) if ev is not None else None
    starts.append(make_solution(free, got[0], got[1]) if got is not None else None)
    starts = [x for x in starts if x is not None]
    neck = serial_schedule(free, rule="bottleneck") if free.resources else None
    if not starts and neck is None:
        return None
    found = None
    if neck is not None:
        # the stations kept busy with their fastest members: repaired directly, with a share of the time
        now = time.perf_counter()
        part = None if max_iters is None else max(1, int(BOTTLENECK_SHARE * max_iters))
        own = random.Random()
        own.setstate(rng.getstate())  # (the searches after it draw what they would have drawn without it)
        found = repair_deadlines(cp, neck[0], neck[1], now + BOTTLENECK_SHARE * max(0.0, deadline - now),
                                 lower_bound=lower_bound, rng=own, max_iters=part, info=info,
                                 target=neck[2].makespan)
        if max_iters is not None:
            max_iters = max(1, max_iters - part)
        if not starts:
            return found
    if start is None:
        # nothing on time yet: first the repair of the start that misses its deadlines by the least
        # (a serial schedule often misses one or two), with half the time
        near = min(starts, key=lambda x: (_lateness(cp, x), x.obj))
        now = time.perf_counter()
        half = None if max_iters is None else max(1, max_iters // 2)
        got = repair_deadlines(cp, near.assign, near.seqs, now + 0.5 * max(0.0, deadline - now),
                               lower_bound=lower_bound, rng=rng, max_iters=half, info=info, target=near.obj)
        found = _shorter(found, got)
        if max_iters is not None:
            max_iters = max(1, max_iters - half)
    sol = min(starts, key=lambda x: x.obj)
    now = time.perf_counter()
    split = now + RELAXED_SHARE * max(0.0, deadline - now)
    first = None if max_iters is None else max(1, int(RELAXED_SHARE * max_iters))
    # the makespan without the deadlines, their total lateness breaking its ties (a schedule on time that
    # turns up on the way is taken, and the search goes on from it with the deadlines soft)
    late: list = []
    got = repair_deadlines(cp, sol.assign, sol.seqs, split, lower_bound=lower_bound, rng=rng, max_iters=first,
                           info=info, target=-math.inf, late=late)
    rest = None if max_iters is None else max(1, max_iters - first)
    if got is None and late:
        mk = evaluate(free, late[0], late[1]).makespan
        got = repair_deadlines(cp, late[0], late[1], deadline, lower_bound=lower_bound, rng=rng, max_iters=rest,
                               info=info, target=TARGET_SLACK * mk)
    return _shorter(found, got)


def _shorter(a: Solution | None, b: Solution | None) -> Solution | None:
    return a if b is None or a is not None and a.obj <= b.obj else b


def _lateness(cp: Compiled, sol: Solution) -> float:
    ev = sol.ev
    return max((ev.start[i] + ev.dur[i] - cp.deadline[i] for i in range(cp.n)), default=0.0)


__all__ = ["relax_and_repair", "relaxed", "TARGET_SLACK"]
