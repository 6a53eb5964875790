"""Executing the schedule (003 IV.F, 001 section 4): dispatch each subtask with its start window, track
what the members report, and reschedule the rest when the schedule no longer holds.

The flexible schedule is the engine's simple temporal network (the ``Dispatcher``) rebuilt from what has
happened: done work as it was, running work at least until now, the rest no earlier than the next tick.
A member is sent its next subtask (``Dispatch``) once it is free and what the subtask waits for (its
predecessors, and the one before it in the member's order) is done. The start window keeps every
constraint even if the member takes its upper bound.

Rescheduling (started work keeps its member and start; dispatched, unstarted work keeps its member) is
triggered by a start outside its window, a finish past the upper bound or outside the window, a failure,
a member running past its upper bound (it is then expected to need ``overrun_margin`` of it more), or a
subtask that can no longer start in time. When no schedule keeps every window (003 eq. 9), the windows
of started fetches are dropped and the rest is kept as tight as possible.
"""
from __future__ import annotations

import math
import time

import msgspec

from planner.engine import Dispatcher, EngineResult, Problem, ProblemError, check, remaining_problem
from protocols import sagat as SA
from protocols.messages import AckFinish, AckStart, Dispatch, Envelope, Schedule, ScheduledSubtask

from .settings import Session


class Execution:
    """The schedule in force and what has happened under it."""

    def __init__(self, session: Session) -> None:
        self.s = session
        self.problem: Problem | None = None  # with authority and preferences: what the team must satisfy
        self.current: Problem | None = None  # what the dispatcher runs (after a reschedule: the remaining)
        self.schedule: EngineResult | None = None
        self.disp: Dispatcher | None = None
        self.plan_t0 = 0.0  # when the first schedule releases its first subtask
        self.started: dict[str, tuple[str, float]] = {}  # subtask -> (member, start)
        self.finished: dict[str, float] = {}
        self.dispatched: dict[str, Dispatch] = {}
        self.overran: dict[str, float] = {}  # subtask past its upper bound -> when it is now expected to end
        self.failures: list[dict] = []
        self.reschedules: list[dict] = []
        self.schedules: list[dict] = []
        self.first_plan: dict[str, str] = {}

    # --- the first schedule -----------------------------------------------------------------------------
    def begin(self, p: Problem, sched: EngineResult) -> None:
        self.problem = p
        self.plan_t0 = min((t.release for t in p.subtasks), default=0.0)
        self.adopt(p, sched)
        self.first_plan = {a.subtask: a.member for a in sched.assignments}

    @property
    def done(self) -> bool:
        return len(self.finished) == len(self.s.subs)

    # --- what the members report ------------------------------------------------------------------------
    def on_start(self, env: Envelope, b: AckStart) -> None:
        sid = str(b.subtask)
        d = self.dispatched.get(sid)
        if d is None or d.member != env.sender:
            return self.s.reject(env, f"{sid} was not dispatched to {env.sender}")
        if sid in self.started:
            return self.s.reject(env, f"{sid} has started already ({self.started[sid][0]} at {self.started[sid][1]:g})")
        self.started[sid] = (env.sender, env.time)
        if not self.rebuild():
            self.reschedule(f"{sid} started at {env.time:g}, outside its window "
                            f"[{d.earliest_start:g}, {d.latest_start:g}]", sid)

    def on_finish(self, env: Envelope, b: AckFinish) -> None:
        sid = str(b.subtask)
        if sid not in self.started or self.started[sid][0] != env.sender:
            return self.s.reject(env, f"{sid} is not being done by {env.sender}")
        if sid in self.finished:
            return self.s.reject(env, f"{sid} is finished already")
        if not b.ok:  # it failed: the subtask is to be done again
            self.failures.append({"subtask": sid, "member": env.sender, "at": env.time, "detail": b.detail})
            del self.started[sid]
            self.dispatched.pop(sid, None)
            self.overran.pop(sid, None)
            self.reschedule(f"{sid} failed ({b.detail})", sid)
            return
        self.finished[sid] = env.time
        m, s0 = self.started[sid]
        dur = env.time - s0
        ub = self.s.subs[sid].durations[m].ub
        if not self.rebuild():
            self.reschedule(f"{sid} finished at {env.time:g} after {dur:g} s"
                            + (f" (upper bound {ub:g} s)" if dur > ub + 1e-9 else ", outside its window"), sid)

    def check_overruns(self) -> None:
        """Reschedule for every member now past the upper bound of what it is doing, or past the end expected
        of it since it overran: a started subtask's end moves only when the member runs past it (not at every
        tick of an overrun, which would push it later and later while the member works on)."""
        s = self.s
        for sid, (m, s0) in list(self.started.items()):
            if sid in self.finished:
                continue
            ub = self.current.subtasks[self._index(sid)].durations[m].ub
            due = self.overran.get(sid, s0 + ub)
            if s.now > due + 1e-9:
                first = sid not in self.overran
                self.overran[sid] = s.now + s.settings.overrun_margin * s.subs[sid].durations[m].ub
                self.reschedule(f"{m} ran past the upper bound of {sid} ({ub:g} s)" + ("" if first else " again"), sid)

    # --- the flexible schedule --------------------------------------------------------------------------
    def _expected_finish(self) -> dict[str, float]:
        """When each running subtask that overran is now expected to end."""
        return {sid: max(end, self.s.now) for sid, end in self.overran.items()
                if sid not in self.finished and sid in self.started}

    def rebuild(self) -> bool:
        """The dispatcher's network from what has happened: done work as it was, the rest at its upper
        bound, nothing unstarted before the next tick. False when the schedule no longer holds."""
        s = self.s
        expect = self._expected_finish()
        for pessimistic in (True, False):
            # first every unfinished subtask at its upper bound (windows that hold whatever the members
            # take); when that cannot hold (the engine plans expected times), the bounds as intervals
            p_d = remaining_problem(self.current, self.started, self.finished, s.now, s.now + s.dt, expect,
                                    pessimistic=pessimistic)
            self.disp = Dispatcher(p_d, self.schedule, slack=s.settings.dispatch_slack)
            for sid, (m, s0) in self.started.items():
                self.disp.record(sid, "start", s0)
                if sid in self.finished:
                    self.disp.record(sid, "finish", self.finished[sid])
            if self.disp.consistent:
                return True
        return False

    def adopt(self, p: Problem, sched: EngineResult) -> None:
        """Run ``sched`` of ``p`` from now on, and publish it."""
        self.current, self.schedule = p, sched
        if not self.rebuild():
            self.s.log.warning("the adopted schedule does not hold what has happened")
        errs = check(p, sched.assignments)
        self.schedules.append({"at": self.s.now, "makespan": sched.makespan, "status": sched.status,
                               "objective": sched.objective_name, "max_workload": sched.max_workload,
                               "lower_bound": sched.lower_bound, "method": sched.method,
                               "check_errors": errs,
                               "assignments": [msgspec.structs.asdict(a) for a in sched.assignments]})
        self.s.schedule(Schedule(
            entries=tuple(ScheduledSubtask(subtask=a.subtask, member=a.member, start=max(0.0, a.start),
                                           finish=max(0.0, a.finish), label=SA.paper_label(a.subtask))
                          for a in sched.assignments),
            makespan=max(0.0, sched.makespan), proven_optimal=sched.status == "optimal",
            solve_ms=sched.solve_seconds * 1000.0, method=f"{sched.objective_name}: {sched.method}"))

    def reschedule(self, why: str, subtask: str) -> None:
        """A new schedule of the rest (started work keeps member and start, dispatched work its member),
        checked with the engine's checker; dispatched members get their new windows."""
        s = self.s
        s.log.info("rescheduling at %.0f: %s", s.now, why)
        expect = self._expected_finish()
        pinned = {sid: d.member for sid, d in self.dispatched.items() if sid not in self.started}
        p2 = remaining_problem(self.problem, self.started, self.finished, s.now, s.now + s.dt, expect, pinned=pinned)
        t0 = time.perf_counter()
        relaxed = ""
        try:
            sched = s.solve(p2, rescheduling=True)
            ok = sched.makespan is not None
        except ProblemError as e:
            ok, relaxed = False, str(e)
        if not ok:  # the windows cannot all hold any more: keep the rest as tight as possible without them
            late = [w for w in p2.windows if w.from_start in self.started]
            p2 = msgspec.structs.replace(p2, windows=[w for w in p2.windows if w not in late])
            relaxed = relaxed or "no schedule keeps every window"
            try:
                sched = s.solve(p2, rescheduling=True)
            except ProblemError as e:
                sched, relaxed = None, f"{relaxed}; without the windows of started work: {e}"
        s.planner_seconds.append(time.perf_counter() - t0)
        if sched is None or sched.makespan is None:
            # nothing schedules the rest: the schedule in force stays (its dispatches stand), and it is said
            why_not = relaxed if sched is None else f"{relaxed}; {sched.message or sched.status}"
            s.log.error("rescheduling at %.0f (%s) found no schedule; the current one stays: %s", s.now, why,
                        why_not)
            self.reschedules.append({"at": s.now, "reason": why, "subtask": subtask, "makespan": None,
                                     "status": "no schedule", "solve_seconds": time.perf_counter() - t0,
                                     "check_errors": [], "relaxed": why_not, "moved": [], "kept_current": True})
            return
        before = dict(self.first_plan)
        self.adopt(p2, sched)
        for sid, m in pinned.items():  # dispatched, not started: the member gets the new window
            est, lst = self._safe_window(sid, m)
            earliest = max(est, s.now + s.dt, 0.0)
            d = Dispatch(member=m, subtask=sid, earliest_start=round(earliest, 6),
                         latest_start=round(max(lst, earliest), 6),
                         expected_finish=round(earliest + p2.subtasks[self._index(sid)].durations[m].expected, 6))
            self.dispatched[sid] = d
            s.command(m, d)
        moved = sorted(a.subtask for a in sched.assignments
                       if a.subtask not in self.started and before.get(a.subtask) != a.member)
        self.reschedules.append({"at": s.now, "reason": why, "subtask": subtask, "makespan": sched.makespan,
                                 "status": sched.status, "solve_seconds": sched.solve_seconds,
                                 "check_errors": self.schedules[-1]["check_errors"], "relaxed": relaxed,
                                 "moved": moved})
        s.log.info("rescheduled at %.0f (%s): makespan %.0f%s", s.now, why, sched.makespan,
                   f"; relaxed: {relaxed}" if relaxed else "")

    # --- dispatching ------------------------------------------------------------------------------------
    def _enabled(self, sid: str) -> bool:
        for e in self.current.precedence:
            if e.after == sid and e.before not in self.finished:
                return False
        for order in self.schedule.orders.values():
            if sid in order:
                k = order.index(sid)
                if k > 0 and order[k - 1] not in self.finished:
                    return False
        return True

    def dispatch_ready(self, again: bool = True) -> None:
        """Send every free member its next subtask once what it waits for is done (a subtask that can no
        longer start in time is rescheduled first, once)."""
        s = self.s
        busy = {d.member for sid, d in self.dispatched.items() if sid not in self.finished}
        for m in s.members:
            if m in busy:
                continue
            nxt = next((sid for sid in self.schedule.orders.get(m, []) if sid not in self.started), None)
            if nxt is None or nxt in self.dispatched or not self._enabled(nxt):
                continue
            est, lst = self._safe_window(nxt, m)
            earliest = max(est, s.now + s.dt, 0.0)
            if lst + 1e-9 < s.now + s.dt and again:
                self.reschedule(f"{nxt} can no longer start by {lst:g}", nxt)
                return self.dispatch_ready(again=False)
            expected = self.current.subtasks[self._index(nxt)].durations[m].expected
            d = Dispatch(member=m, subtask=nxt, earliest_start=round(earliest, 6),
                         latest_start=round(max(lst, earliest), 6), expected_finish=round(earliest + expected, 6))
            self.dispatched[nxt] = d
            s.command(m, d)

    def _safe_window(self, sid: str, member: str) -> tuple[float, float]:
        """The start window that keeps every constraint even if the member takes its upper bound (the
        STN's latest start assumes the lower bound; a member's duration is not the planner's to choose)."""
        i = self._index(sid)
        est, lst = self.disp.window(sid)
        latest_finish = self.disp.lst[2 + 2 * i]
        return est, min(lst, latest_finish - self.current.subtasks[i].durations[member].ub)

    def _index(self, sid: str) -> int:
        return next(i for i, t in enumerate(self.current.subtasks) if t.id == sid)

    def record(self, finished_only: bool = False) -> list[dict]:
        """The executed rows ``{subtask, member, start, finish}`` (finish None while running); with
        ``finished_only`` in order of start."""
        if finished_only:
            return [{"subtask": sid, "member": m, "start": t0, "finish": self.finished[sid]}
                    for sid, (m, t0) in sorted(self.started.items(), key=lambda kv: (kv[1][1], kv[0]))
                    if sid in self.finished]  # (a session ended early, after the SAGAT probe, has work running)
        return [{"subtask": sid, "member": m, "start": t0, "finish": self.finished.get(sid)}
                for sid, (m, t0) in self.started.items()]


__all__ = ["Execution"]
