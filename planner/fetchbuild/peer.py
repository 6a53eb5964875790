"""The planner peer of the fetch/build team (001 sections 3-6, 003 III-IV): the robot as the team's
scheduler and dispatcher.

1. Loads the team's problem (deploy/problems/fetchbuild.json; kits the scenario says are already
   fetched drop their fetch; the PR2's fetch times come from the lab's motions when a ``lab`` is given
   and ``world.fetchbuild_durations`` exists).
2. Applies the decision authority (manual / semi / autonomous, 001 5.1) and the preference setting
   (positive / neutral / negative, 001 5.2; applied where the robot allocates the participant's work,
   i.e. under autonomous authority) from its params or the team's scenario_params. Under manual and
   semi-autonomous authority it asks the participant (``AllocationRequest``) and waits for its answer
   (``AllocationChoice``); under autonomous authority with a preference setting it asks only for the
   participant's fetch-or-build preference. An allocation that is invalid or leaves no feasible
   schedule is refused with a Rejection that says why, and asked again.
3. Solves with the engine (Tercio) into a flexible schedule and dispatches each subtask with its start
   window (``Dispatch``), in each member's order, once what it waits for is done (the engine's
   ``Dispatcher`` keeps the windows consistent with what has happened).
4. Tracks ``AckStart`` / ``AckFinish``; when a member runs past its upper bound, or an event leaves the
   flexible schedule's bounds, it reschedules the rest (started work keeps its member and start) and
   checks the new schedule with the engine's checker.
5. At ``sagat_at`` it freezes the session for the SAGAT probe (``SagatFreeze`` to the participant),
   records the truth and scores the participant's ``SagatAnswer`` (eqs. 1-2 of 001).
6. When every kit is fetched and built: ``SessionEnd`` with the figures of 003 (assembly, rescheduling
   and idle time, FIWA, utilization) and the SA score, in ``details`` (summary.json's top level) and the
   scalar ones in ``figures``.
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import msgspec

from protocols.messages import (AckFinish, AckStart, AllocationChoice, AllocationItem, AllocationRequest, Dispatch,
                                Envelope, MemberDurations, SagatAnswer, SagatFreeze, Schedule, ScheduledSubtask,
                                SessionEnd, Tick, WorldEvent)
from protocols.peer import Peer

from . import fetchbuild_measures as M
from protocols import sagat as SA
from .engine import (Dispatcher, Duration, Problem, ProblemError, check, read_problem, solve, with_authority,
                     with_preference_setting)
from .engine.stn import remaining_problem

REPO = Path(__file__).resolve().parent.parent
PROBLEM_FILE = REPO / "deploy" / "problems" / "fetchbuild.json"
MODES = ("manual", "semi", "autonomous")
SETTINGS = ("positive", "neutral", "negative")


class FetchBuildPlannerSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    problem: str = str(PROBLEM_FILE)
    participant: str = "subject"
    robot: str = "robot"
    assistant: str = "assistant"
    authority: str | None = None  # default: scenario_params.authority, else autonomous
    preference: str | None = None  # default: scenario_params.preference, else neutral
    prefers: str | None = None  # the participant's preferred kind, if known without asking
    prefetched: tuple[str, ...] | None = None  # kits fetched before the session (default: scenario_params)
    sagat_at: float | None = None  # s into execution (default: scenario_params.sagat_at); None = no probe
    lab: str = ""  # a lab scenario: the PR2's fetch times from its motions (world.fetchbuild_durations)
    solve_seconds: float = 2.0  # the engine's time limit for the first schedule (it stops once proven)
    reschedule_seconds: float = 0.3  # and for a reschedule
    dispatch_slack: float = 60.0  # seconds beyond the promised makespan the flexible schedule may use
    overrun_margin: float = 0.15  # a member past its upper bound is expected to need this share of it more
    duration_slack: float = 0.0  # s added to every upper bound (a world body's start and end lag a tick each)
    handoff_seconds: float | None = None  # s each subtask is planned longer for dispatch latency (None: 2 ticks)
    max_attempts: int = 3  # allocations refused before the robot allocates instead
    answer_timeout: float = 1200.0  # simulated seconds to wait for the participant's allocation


def _prefetched_problem(p: Problem, fetched: set[str]) -> Problem:
    if not fetched:
        return p
    unknown = fetched - {t.id for t in p.subtasks}
    if unknown:
        raise ValueError(f"prefetched: unknown subtasks {sorted(unknown)}")
    return msgspec.structs.replace(
        p, subtasks=[t for t in p.subtasks if t.id not in fetched],
        precedence=[e for e in p.precedence if e.before not in fetched and e.after not in fetched],
        windows=[w for w in p.windows if w.from_start not in fetched and w.to_finish not in fetched],
        deadlines=[d for d in p.deadlines if d.subtask not in fetched])


def with_robot_seconds(p: Problem, robot: str, seconds: dict[str, float]) -> Problem:
    subs = []
    for t in p.subtasks:
        if robot in t.durations and t.id in seconds:
            s = float(seconds[t.id])
            up = float(math.ceil(s - 1e-9))  # the clock ticks in whole seconds
            t = msgspec.structs.replace(t, durations={**t.durations, robot: Duration(s, up, up)})
        subs.append(t)
    return msgspec.structs.replace(p, subtasks=subs)


def with_handoff(p: Problem, handoff: float, slack: float = 0.0) -> Problem:
    """Every subtask planned ``handoff`` seconds longer (expected and upper bound: the time from a member's
    finish to the next start it enables, through the planner's dispatch) and ``slack`` more upper bound
    (a world body's start and end lag a tick each)."""
    if handoff <= 0 and slack <= 0:
        return p
    return msgspec.structs.replace(p, subtasks=[msgspec.structs.replace(t, durations={
        m: Duration(d.lb, d.ub + handoff + slack, d.expected + handoff) for m, d in t.durations.items()})
        for t in p.subtasks])


class FetchBuildPlanner(Peer):
    kind = "fetchbuild-planner"
    settings_type = FetchBuildPlannerSettings

    # --- setting up -------------------------------------------------------------------------------------
    def setup(self) -> None:
        p, sc = self.params, self.settings.scenario
        self.mode = p.authority or sc.get("authority", "autonomous")
        self.setting = p.preference or sc.get("preference", "neutral")
        if self.mode not in MODES:
            raise ValueError(f"authority must be one of {MODES}, got {self.mode!r}")
        if self.setting not in SETTINGS:
            raise ValueError(f"preference must be one of {SETTINGS}, got {self.setting!r}")
        fetched = p.prefetched if p.prefetched is not None else sc.get("prefetched")
        if fetched is None and p.lab:
            try:
                from world.fetchbuild_lab import load_fetchbuild_lab
                fetched = [f"fetch{k}" for k in load_fetchbuild_lab(p.lab).prefetched]
            except ImportError:
                fetched = None
        fetched = {k if str(k).startswith("fetch") else f"fetch{k}" for k in (fetched or ())}
        self.sagat_at = p.sagat_at if p.sagat_at is not None else sc.get("sagat_at")
        base = _prefetched_problem(read_problem(p.problem), fetched)
        self.robot_seconds_from = ""
        if p.lab:
            from agents.fetchbuild_member import lab_robot_seconds
            try:
                secs = lab_robot_seconds(p.lab)
            except ImportError:
                self.log.warning("lab %s given but world.fetchbuild_durations is missing: problem times used", p.lab)
            else:
                base = with_robot_seconds(base, p.robot, secs)
                self.robot_seconds_from = p.lab
        self.base = base
        self.members = list(base.members)
        for m in (p.participant, p.robot, p.assistant):
            if m not in self.members:
                raise ValueError(f"{m!r} is not a member of the problem ({', '.join(self.members)})")
        self.subs = {t.id: t for t in base.subtasks}
        self.prefers = p.prefers
        self.setting_applied = self.setting  # neutral where the setting left no schedule
        self.phase = "start"  # start -> asking -> executing -> done
        self.attempt = 0
        self.asked_at = 0.0
        self.allocation: dict[str, str] = {}
        self.allocation_fallback = ""
        self.decision_seconds = 0.0  # the participant's, in simulated seconds
        self.planner_seconds: list[float] = []  # the engine's, wall seconds
        self.problem: Problem | None = None  # with authority and preferences: what the team must satisfy
        self.current: Problem | None = None  # what the dispatcher runs (after a reschedule: the remaining)
        self.schedule = None
        self.disp: Dispatcher | None = None
        self.started: dict[str, tuple[str, float]] = {}
        self.finished: dict[str, float] = {}
        self.dispatched: dict[str, Dispatch] = {}
        self.overran: dict[str, float] = {}  # subtask -> when it passed its upper bound
        self.failures: list[dict] = []
        self.engine_errors: list[str] = []
        self.reschedules: list[dict] = []
        self.schedules: list[dict] = []
        self.first_plan: dict[str, str] = {}
        self.events: dict[str, int] = {}
        self.zone_violations = 0
        self.sagat: dict[str, Any] = {}
        self.sagat_sent = False
        self.ended = False
        self.dt = 1.0
        for m in self.members:
            self.subscribe(self.keys.action(m), self.on_action)
        self.subscribe(self.keys.world_event, self.on_world)
        self.log.info("authority %s, preference %s, %d subtasks%s", self.mode, self.setting, len(self.subs),
                      f", prefetched {sorted(fetched)}" if fetched else "")

    # --- incoming -------------------------------------------------------------------------------------------
    def on_action(self, env: Envelope) -> None:
        b = env.body
        if env.sender not in self.members:
            return self.reject(env, f"{env.sender!r} is not a member of this team")
        if getattr(b, "member", env.sender) != env.sender:
            return self.reject(env, f"{env.sender} cannot speak for {b.member}")
        if isinstance(b, AllocationChoice):
            return self.on_choice(env, b)
        if isinstance(b, SagatAnswer):
            return self.on_sagat_answer(env, b)
        if isinstance(b, AckStart):
            return self.on_start(env, b)
        if isinstance(b, AckFinish):
            return self.on_finish(env, b)
        return self.reject(env, f"a {env.kind} is not expected here: members send AckStart, AckFinish, "
                                "AllocationChoice or SagatAnswer")

    def on_world(self, env: Envelope) -> None:
        ev = env.body
        if isinstance(ev, WorldEvent):
            self.events[ev.event] = self.events.get(ev.event, 0) + 1
            if ev.event == "zone_violation":
                self.zone_violations += 1
                self.log.error("zone violation reported by the world: %s %s", ev.member, ev.detail)

    def on_start(self, env: Envelope, b: AckStart) -> None:
        sid = str(b.subtask)
        d = self.dispatched.get(sid)
        if self.phase != "executing" or d is None or d.member != env.sender:
            return self.reject(env, f"{sid} was not dispatched to {env.sender}")
        if sid in self.started:
            return self.reject(env, f"{sid} has started already ({self.started[sid][0]} at {self.started[sid][1]:g})")
        self.started[sid] = (env.sender, env.time)
        if not self._rebuild():
            self._reschedule(f"{sid} started at {env.time:g}, outside its window "
                             f"[{d.earliest_start:g}, {d.latest_start:g}]", sid)

    def on_finish(self, env: Envelope, b: AckFinish) -> None:
        sid = str(b.subtask)
        if sid not in self.started or self.started[sid][0] != env.sender:
            return self.reject(env, f"{sid} is not being done by {env.sender}")
        if sid in self.finished:
            return self.reject(env, f"{sid} is finished already")
        if not b.ok:  # it failed: the subtask is to be done again
            self.failures.append({"subtask": sid, "member": env.sender, "at": env.time, "detail": b.detail})
            del self.started[sid]
            self.dispatched.pop(sid, None)
            self.overran.pop(sid, None)
            self._reschedule(f"{sid} failed ({b.detail})", sid)
            return
        self.finished[sid] = env.time
        m, s0 = self.started[sid]
        dur = env.time - s0
        ub = self.subs[sid].durations[m].ub
        if not self._rebuild():
            self._reschedule(f"{sid} finished at {env.time:g} after {dur:g} s"
                             + (f" (upper bound {ub:g} s)" if dur > ub + 1e-9 else ", outside its window"), sid)

    # --- allocation -------------------------------------------------------------------------------------------
    def _needs_participant(self) -> str | None:
        if self.mode in ("manual", "semi"):
            return self.mode
        if self.setting != "neutral" and self.prefers is None:
            return "preference"
        return None

    def _ask(self, note: str = "") -> None:
        mode = self._needs_participant()
        items = tuple(AllocationItem(subtask=t.id, kind=t.kind or "",
                                     durations=tuple(MemberDurations(m, d.expected) for m, d in t.durations.items()))
                      for t in self.base.subtasks) if mode != "preference" else ()
        self.publish(self.keys.command(self.params.participant), AllocationRequest(
            member=self.params.participant, mode=mode, items=items, members=tuple(self.members),
            attempt=self.attempt, note=note))
        self.phase, self.asked_at = "asking", self.now

    def on_choice(self, env: Envelope, b: AllocationChoice) -> None:
        if env.sender != self.params.participant:
            return self.reject(env, f"only the participant {self.params.participant} allocates work")
        if self.phase != "asking" or b.attempt != self.attempt:
            return self.reject(env, "no allocation was asked for" if self.phase != "asking"
                               else f"answers attempt {b.attempt}, the open request is attempt {self.attempt}")
        want = self._needs_participant()
        if b.mode != want:
            return self.reject(env, f"a {b.mode} allocation was sent, a {want} one was asked for")
        self.decision_seconds += max(0.0, env.time - self.asked_at)
        if b.prefers is not None:
            self.prefers = b.prefers
        if want == "preference":
            if b.prefers is None:
                self.attempt += 1
                self.reject(env, "say whether you prefer to fetch or to build")
                return self._ask("say whether you prefer to fetch or to build")
            return self._plan()
        problem_or_reason = self._allocated_problem(b)
        if isinstance(problem_or_reason, str):
            self.attempt += 1
            self.reject(env, problem_or_reason)
            if self.attempt >= self.params.max_attempts:
                self.allocation_fallback = f"after {self.attempt} refused allocations the robot allocated the work"
                self.log.warning(self.allocation_fallback)
                return self._plan(force_autonomous=True)
            return self._ask(problem_or_reason)
        self.allocation = dict(b.assignments)
        self._plan(problem_or_reason)

    def _allocated_problem(self, b: AllocationChoice):
        """The problem with the participant's allocation, or the reason it cannot be used."""
        ids = set(self.subs)
        unknown = sorted(set(b.assignments) - ids)
        if unknown:
            return f"unknown subtasks {unknown}"
        if b.mode == "manual":
            missing = sorted(ids - set(b.assignments))
            if missing:
                return f"manual allocation must give every subtask a member; missing {missing}"
        else:
            others = sorted(s for s, m in b.assignments.items() if m != self.params.participant)
            if others:
                return f"in semi-autonomous allocation you pick only your own subtasks; {others} are not yours"
        for s, m in b.assignments.items():
            if m not in self.subs[s].durations:
                return f"{m} cannot do {s} (the robot only fetches)" if m == self.params.robot else f"{m} cannot do {s}"
        try:
            return with_authority(self._starting_problem(), b.mode, self.params.participant, dict(b.assignments))
        except ProblemError as e:
            return str(e)

    def _starting_problem(self) -> Problem:
        """The base problem with every subtask released when dispatch can first reach a member."""
        rel = self.now + self.dt
        h = self.params.handoff_seconds if self.params.handoff_seconds is not None else 2 * self.dt
        p = with_handoff(self.base, h, self.params.duration_slack)
        return msgspec.structs.replace(p, subtasks=[msgspec.structs.replace(t, release=max(t.release, rel))
                                                    for t in p.subtasks])

    def _with_preference(self, p: Problem) -> Problem:
        if self.setting_applied == "neutral" or p.authority.mode != "autonomous":
            return p  # manual / semi: the participant allocated its own work
        kind = self.prefers or "build"
        preferred = [t.id for t in p.subtasks if t.kind == kind and self.params.participant in t.durations]
        return with_preference_setting(p, self.params.participant, preferred, self.setting_applied)

    def _plan(self, allocated: Problem | None = None, force_autonomous: bool = False) -> None:
        p = allocated if allocated is not None and not force_autonomous else \
            with_authority(self._starting_problem(), "autonomous", self.params.participant)
        p = self._with_preference(p)
        t0 = time.perf_counter()
        for limit in (self.params.solve_seconds, 4 * self.params.solve_seconds):  # a busy machine: once more
            try:
                sched = self._solve(p, limit)
                reason = "" if sched.makespan is not None else sched.message or sched.status
            except ProblemError as e:
                sched, reason = None, str(e)
            if not reason or "infeasible" in reason:
                break
        self.planner_seconds.append(time.perf_counter() - t0)
        if reason:
            if allocated is not None and not force_autonomous and self.attempt + 1 < self.params.max_attempts:
                self.attempt += 1
                self.log.info("allocation leaves no schedule: %s", reason)
                self.publish(self.keys.command(self.params.participant), _rejection(
                    self.params.participant, "allocation_choice", f"no feasible schedule with this allocation: {reason}"))
                return self._ask(f"no feasible schedule with this allocation: {reason}")
            if p.preferences is not None:
                self.log.warning("no schedule under the %s preference setting (%s): planning without it",
                                 self.setting, reason)
                self.allocation_fallback = f"the {self.setting} setting left no schedule: {reason}"
                self.setting_applied = "neutral"
                return self._plan(allocated, force_autonomous)
            if allocated is not None and not force_autonomous:
                self.allocation_fallback = f"no schedule with the participant's allocation ({reason}): robot allocated"
                return self._plan(None, True)
            raise RuntimeError(f"no schedule for the team: {reason}")
        self.problem = p
        self.plan_t0 = min((t.release for t in p.subtasks), default=0.0)
        self._adopt(p, sched)
        self.first_plan = {a.subtask: a.member for a in sched.assignments}
        if not self.allocation:
            self.allocation = dict(self.first_plan)
        self.phase = "executing"
        self.log.info("schedule: makespan %.0f s (%s, %.2f s)", sched.makespan, sched.status, self.planner_seconds[-1])

    def _solve(self, p: Problem, limit: float):
        """The engine's schedule; an engine failure other than an infeasible problem is logged and
        reported as ProblemError, so the session goes on (the allocation is refused, or relaxed)."""
        try:
            return solve(p, time_limit=limit, seed=self.settings.seed)
        except ProblemError:
            raise
        except Exception as e:  # noqa: BLE001 - a solver bug must not end the team's session
            self.log.exception("the engine failed on %s (%s authority)", p.name, p.authority.mode)
            self.engine_errors.append(f"{type(e).__name__}: {e}")
            raise ProblemError(f"the engine failed: {type(e).__name__}: {e}", "engine") from None

    def _rebuild(self) -> bool:
        """The dispatcher's network from what has happened: done work as it was, the rest at its upper
        bound, nothing unstarted before the next tick. False when the schedule no longer holds."""
        expect = {s: self.now + self.params.overrun_margin * self.subs[s].durations[self.started[s][0]].ub
                  for s in self.overran if s not in self.finished and s in self.started}
        for pessimistic in (True, False):
            # first every unfinished subtask at its upper bound (windows that hold whatever the members
            # take); when that cannot hold (the engine plans expected times), the bounds as intervals
            p_d = remaining_problem(self.current, self.started, self.finished, self.now, self.now + self.dt, expect,
                                    pessimistic=pessimistic)
            self.disp = Dispatcher(p_d, self.schedule, slack=self.params.dispatch_slack)
            for sid, (m, s0) in self.started.items():
                self.disp.record(sid, "start", s0)
                if sid in self.finished:
                    self.disp.record(sid, "finish", self.finished[sid])
            if self.disp.consistent:
                return True
        return False

    def _adopt(self, p: Problem, sched) -> None:
        self.current, self.schedule = p, sched
        if not self._rebuild():
            self.log.warning("the adopted schedule does not hold what has happened")
        errs = check(p, sched.assignments)
        self.schedules.append({"at": self.now, "makespan": sched.makespan, "status": sched.status,
                               "check_errors": errs,
                               "assignments": [msgspec.structs.asdict(a) for a in sched.assignments]})
        self.publish(self.keys.schedule, Schedule(
            entries=tuple(ScheduledSubtask(subtask=a.subtask, member=a.member, start=max(0.0, a.start),
                                           finish=max(0.0, a.finish), label=SA.paper_label(a.subtask))
                          for a in sched.assignments),
            makespan=max(0.0, sched.makespan), proven_optimal=sched.status == "optimal",
            solve_ms=sched.solve_seconds * 1000.0))

    def _reschedule(self, why: str, subtask: str) -> None:
        self.log.info("rescheduling at %.0f: %s", self.now, why)
        expect = {s: self.now + self.params.overrun_margin * self.subs[s].durations[self.started[s][0]].ub
                  for s in self.overran if s not in self.finished and s in self.started}
        pinned = {s: d.member for s, d in self.dispatched.items() if s not in self.started}
        p2 = remaining_problem(self.problem, self.started, self.finished, self.now, self.now + self.dt, expect,
                               pinned=pinned)
        t0 = time.perf_counter()
        relaxed = ""
        try:
            sched = self._solve(p2, self.params.reschedule_seconds)
            ok = sched.makespan is not None
        except ProblemError as e:
            ok, relaxed = False, str(e)
        if not ok:  # the windows cannot all hold any more: keep the rest as tight as possible without them
            late = [w for w in p2.windows if w.from_start in self.started]
            p2 = msgspec.structs.replace(p2, windows=[w for w in p2.windows if w not in late])
            relaxed = relaxed or "no schedule keeps every window"
            sched = self._solve(p2, self.params.reschedule_seconds)
        self.planner_seconds.append(time.perf_counter() - t0)
        before = dict(self.first_plan)
        self._adopt(p2, sched)
        for s, m in pinned.items():  # dispatched, not started: the member gets the new window
            est, lst = self._safe_window(s, m)
            earliest = max(est, self.now + self.dt, 0.0)
            d = Dispatch(member=m, subtask=s, earliest_start=round(earliest, 6), latest_start=round(max(lst, earliest), 6),
                         expected_finish=round(earliest + p2.subtasks[self._index(s)].durations[m].expected, 6))
            self.dispatched[s] = d
            self.publish(self.keys.command(m), d)
        self.reschedules.append({"at": self.now, "reason": why, "subtask": subtask, "makespan": sched.makespan,
                                 "status": sched.status, "solve_seconds": sched.solve_seconds,
                                 "check_errors": self.schedules[-1]["check_errors"], "relaxed": relaxed,
                                 "moved": sorted(a.subtask for a in sched.assignments
                                                 if a.subtask not in self.started and before.get(a.subtask) != a.member)})
        self.log.info("rescheduled at %.0f (%s): makespan %.0f%s", self.now, why, sched.makespan,
                      f"; relaxed: {relaxed}" if relaxed else "")

    # --- dispatching --------------------------------------------------------------------------------------------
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

    def _dispatch_ready(self, again: bool = True) -> None:
        busy = {d.member for s, d in self.dispatched.items() if s not in self.finished}
        for m in self.members:
            if m in busy:
                continue
            nxt = next((s for s in self.schedule.orders.get(m, []) if s not in self.started), None)
            if nxt is None or nxt in self.dispatched or not self._enabled(nxt):
                continue
            est, lst = self._safe_window(nxt, m)
            earliest = max(est, self.now + self.dt, 0.0)
            if lst + 1e-9 < self.now + self.dt and again:
                self._reschedule(f"{nxt} can no longer start by {lst:g}", nxt)
                return self._dispatch_ready(again=False)
            d = Dispatch(member=m, subtask=nxt, earliest_start=round(earliest, 6),
                         latest_start=round(max(lst, earliest), 6),
                         expected_finish=round(earliest + self.current.subtasks[self._index(nxt)].durations[m].expected, 6))
            self.dispatched[nxt] = d
            self.publish(self.keys.command(m), d)

    def _safe_window(self, sid: str, member: str) -> tuple[float, float]:
        """The start window that keeps every constraint even if the member takes its upper bound (the
        STN's latest start assumes the lower bound; a member's duration is not the planner's to choose)."""
        i = self._index(sid)
        est, lst = self.disp.window(sid)
        latest_finish = self.disp.lst[2 + 2 * i]
        return est, min(lst, latest_finish - self.current.subtasks[i].durations[member].ub)

    def _index(self, sid: str) -> int:
        return next(i for i, t in enumerate(self.current.subtasks) if t.id == sid)

    # --- SAGAT ---------------------------------------------------------------------------------------------------
    def _freeze(self) -> None:
        self.sagat_sent = True
        at = self.now
        planned = {a.subtask: a.member for a in self.schedule.assignments}
        without = None
        try:
            p3 = remaining_problem(self.problem, self.started, self.finished, at, at + self.dt,
                                   drop_member=self.params.robot)
            s3 = self._solve(p3, self.params.reschedule_seconds)
            if s3.makespan is not None:
                without = {a.subtask: a.member for a in s3.assignments}
        except ProblemError as e:
            self.log.info("SAGAT question 17: no schedule without the robot (%s)", e)
        record = [{"subtask": s, "member": m, "start": t0, "finish": self.finished.get(s)}
                  for s, (m, t0) in self.started.items()]
        self.sagat = {"at": at, "truth": SA.truth(record, planned, at, self.members, without)}
        self.publish(self.keys.command(self.params.participant), SagatFreeze(
            member=self.params.participant, at=at, questions=tuple(sorted(self.sagat["truth"])),
            members=tuple(self.members)))
        self.log.info("SAGAT freeze at %.0f s", at)

    def on_sagat_answer(self, env: Envelope, b: SagatAnswer) -> None:
        if env.sender != self.params.participant:
            return self.reject(env, "only the participant answers the SAGAT probe")
        if not self.sagat or "score" in self.sagat or abs(b.at - self.sagat["at"]) > 1e-6:
            return self.reject(env, "no SAGAT probe is open at that time")
        responses: dict[int, dict[str, set[str]]] = {}
        for r in b.responses:
            responses.setdefault(r.question, {}).setdefault(r.agent, set()).update(r.tasks)
        truth = self.sagat["truth"]
        score, per = SA.sa_score(responses, truth, self.members)
        lab = lambda d: {a: sorted(SA.paper_label(t) for t in ts) for a, ts in d.items()}  # noqa: E731
        self.sagat.update(score=score, per_question={str(q): v for q, v in per.items()},
                          truth={str(q): lab(v) for q, v in truth.items()},
                          responses={str(q): lab(v) for q, v in responses.items()}, answered_at=env.time)
        self.log.info("SAGAT: SA score %d %s", score, per)

    # --- the clock -----------------------------------------------------------------------------------------------
    def on_tick(self, tick: Tick) -> None:
        self.dt = tick.dt
        if self.ended:
            return
        if self.phase == "start":
            if self._needs_participant():
                self._ask()
            else:
                self._plan()
        elif self.phase == "asking" and self.now - self.asked_at > self.params.answer_timeout:
            self.allocation_fallback = f"no allocation from the participant within {self.params.answer_timeout:g} s"
            self.log.warning(self.allocation_fallback)
            self._plan(None, True)
        if self.phase != "executing":
            return
        for sid, (m, s0) in list(self.started.items()):
            ub = self.current.subtasks[self._index(sid)].durations[m].ub if sid not in self.finished else math.inf
            if sid not in self.finished and self.now - s0 > ub + 1e-9:
                first = sid not in self.overran
                self.overran.setdefault(sid, self.now)
                self._reschedule(f"{m} ran past the upper bound of {sid} ({ub:g} s)"
                                 + ("" if first else " again"), sid)
        if self.sagat_at is not None and not self.sagat_sent and self.now - self.plan_t0 >= float(self.sagat_at):
            self._freeze()
        if len(self.finished) == len(self.subs):
            if self.sagat and "score" not in self.sagat and self.now - self.sagat["at"] < 30.0:
                return  # the answers are on their way
            return self._end()
        self._dispatch_ready()

    # --- the end ----------------------------------------------------------------------------------------------------
    def _end(self) -> None:
        self.ended, self.phase = True, "done"
        record = [{"subtask": s, "member": m, "start": t0, "finish": self.finished[s]}
                  for s, (m, t0) in sorted(self.started.items(), key=lambda kv: (kv[1][1], kv[0]))]
        members = self.members
        idle = M.idle_time(record, members)
        util = M.utilization(record, members)
        fiwa = M.fiwa(record, self.base.precedence, members)
        resched = M.rescheduling_time(self.decision_seconds, self.planner_seconds)
        res_of = {t.id: t.resource for t in self.base.subtasks}
        overlaps = M.station_overlaps(record, res_of)
        late = M.window_violations(record, self.base.windows)
        errors = check(msgspec.structs.replace(self.problem, deadlines=[]), record)
        details: dict[str, Any] = {
            "assembly_time": M.assembly_time(record), "rescheduling_time": resched, "idle_time": idle,
            "fiwa": fiwa[self.params.participant], "fiwa_by_member": fiwa, "utilization": util,
            "authority": self.mode, "preference": self.setting, "prefers": self.prefers,
            "preference_applied": self.setting_applied if self.mode == "autonomous" else "not applicable",
            "participant_decision_seconds": self.decision_seconds, "planner_seconds": sum(self.planner_seconds),
            "allocation": self.allocation, "allocation_attempts": self.attempt + 1,
            "allocation_fallback": self.allocation_fallback, "planned_makespan": self.schedules[0]["makespan"] - self.plan_t0,
            "executed": record, "reschedules": self.reschedules, "schedules": self.schedules, "failures": self.failures, "engine_errors": self.engine_errors,
            "station_overlaps": overlaps, "window_violations": late, "check_errors": errors,
            "kits_built": sum(1 for t in self.base.subtasks if t.kind == "build" and t.id in self.finished),
            "world_events": self.events, "zone_violations": self.zone_violations,
            "robot_seconds_from": self.robot_seconds_from,
        }
        figures = {"assembly_time": details["assembly_time"], "rescheduling_time": resched,
                   "fiwa": float(details["fiwa"]), "planned_makespan": float(details["planned_makespan"]),
                   "reschedules": float(len(self.reschedules))}
        figures.update({f"idle_time_{m}": v for m, v in idle.items()})
        figures.update({f"utilization_{m}": v for m, v in util.items()})
        if "score" in self.sagat:
            details["sa_score"] = self.sagat["score"]
            details["sagat"] = self.sagat
            figures["sa_score"] = float(self.sagat["score"])
        elif self.sagat:
            details["sagat"] = {k: v for k, v in self.sagat.items() if k != "truth"} | {"answered": False}
        self.publish(self.keys.session, SessionEnd(reason="every kit fetched and built", figures=figures,
                                                   details=details))
        self.log.info("done: assembly %.0f s, rescheduling %.1f s", details["assembly_time"], resched)


def _rejection(member: str, kind: str, reason: str):
    from protocols.messages import Rejection
    return Rejection(of_sender=member, of_seq=-1, of_kind=kind, reason=reason)


__all__ = ["FetchBuildPlanner", "FetchBuildPlannerSettings", "remaining_problem", "with_robot_seconds"]
