"""Allocation by decision authority (001 5.1, 003 III.A) and the preference setting (001 5.2), up to
the first schedule.

- manual: the participant gives every subtask a member; semi-autonomous: the participant picks its own
  subtasks and the robot allocates the rest; autonomous: the robot allocates everything, and with a
  positive or negative preference setting first asks for the participant's fetch-or-build preference
  (unless it is known). The participant is asked with an ``AllocationRequest`` and answers with an
  ``AllocationChoice``; its decision time counts in the rescheduling time (003 IV.I).
- An allocation that is invalid or leaves no feasible schedule is refused with a Rejection that says
  why, and asked again; after ``max_attempts`` refusals (or ``answer_timeout`` without an answer) the
  robot allocates instead. A preference setting that leaves no schedule is dropped (neutral).
- The first schedule is the engine's (Tercio, 001 section 4) with every subtask released when dispatch
  can first reach a member; its execution is ``dispatch.Execution``'s.
"""
from __future__ import annotations

import time

import msgspec

from planner.engine import Problem, ProblemError, with_authority, with_preference_setting
from protocols.messages import (AllocationChoice, AllocationItem, AllocationRequest, Envelope, MemberDurations,
                                Rejection)

from .dispatch import Execution
from .problem import starting_problem
from .settings import Session


class Allocation:
    """Who allocates the work, what the participant chose, and the first schedule."""

    def __init__(self, session: Session, execution: Execution) -> None:
        self.s = session
        self.exe = execution
        p = session.settings
        self.mode: str = p.authority
        self.setting: str = p.preference
        self.setting_applied = self.setting  # neutral where the setting left no schedule
        self.prefers = p.prefers
        self.attempt = 0
        self.asked_at = 0.0
        self.allocation: dict[str, str] = {}
        self.fallback = ""  # why the robot allocated, or planned without the setting
        self.decision_seconds = 0.0  # the participant's, in simulated seconds

    # --- asking ------------------------------------------------------------------------------------------
    def needs_participant(self) -> str | None:
        """The allocation mode to ask the participant for, or None when the robot allocates alone."""
        if self.mode in ("manual", "semi"):
            return self.mode
        if self.setting != "neutral" and self.prefers is None:
            return "preference"
        return None

    def start(self) -> None:
        """The session's first tick: ask the participant, or plan."""
        if self.needs_participant():
            self.ask()
        else:
            self.plan()

    def ask(self, note: str = "") -> None:
        s, p = self.s, self.s.settings
        mode = self.needs_participant()
        items = tuple(AllocationItem(subtask=t.id, kind=t.kind or "",
                                     durations=tuple(MemberDurations(m, d.expected) for m, d in t.durations.items()))
                      for t in s.base.subtasks) if mode != "preference" else ()
        s.command(p.participant, AllocationRequest(member=p.participant, mode=mode, items=items,
                                                   members=tuple(s.members), attempt=self.attempt, note=note))
        s.phase, self.asked_at = "asking", s.now

    def check_timeout(self) -> None:
        """No answer within ``answer_timeout``: the robot allocates."""
        s = self.s
        if s.phase == "asking" and s.now - self.asked_at > s.settings.answer_timeout:
            self.fallback = f"no allocation from the participant within {s.settings.answer_timeout:g} s"
            s.log.warning(self.fallback)
            self.plan(None, True)

    # --- the participant's answer ------------------------------------------------------------------------
    def on_choice(self, env: Envelope, b: AllocationChoice) -> None:
        s, p = self.s, self.s.settings
        if env.sender != p.participant:
            return s.reject(env, f"only the participant {p.participant} allocates work")
        if s.phase != "asking" or b.attempt != self.attempt:
            return s.reject(env, "no allocation was asked for" if s.phase != "asking"
                            else f"answers attempt {b.attempt}, the open request is attempt {self.attempt}")
        want = self.needs_participant()
        if b.mode != want:
            return s.reject(env, f"a {b.mode} allocation was sent, a {want} one was asked for")
        self.decision_seconds += max(0.0, env.time - self.asked_at)
        if b.prefers is not None:
            self.prefers = b.prefers
        if want == "preference":
            if b.prefers is None:
                self.attempt += 1
                s.reject(env, "say whether you prefer to fetch or to build")
                return self.ask("say whether you prefer to fetch or to build")
            return self.plan()
        problem_or_reason = self.allocated_problem(b)
        if isinstance(problem_or_reason, str):
            self.attempt += 1
            s.reject(env, problem_or_reason)
            if self.attempt >= p.max_attempts:
                self.fallback = f"after {self.attempt} refused allocations the robot allocated the work"
                s.log.warning(self.fallback)
                return self.plan(force_autonomous=True)
            return self.ask(problem_or_reason)
        self.allocation = dict(b.assignments)
        self.plan(problem_or_reason)

    def allocated_problem(self, b: AllocationChoice) -> Problem | str:
        """The problem with the participant's allocation, or the reason it cannot be used."""
        s, p = self.s, self.s.settings
        ids = set(s.subs)
        unknown = sorted(set(b.assignments) - ids)
        if unknown:
            return f"unknown subtasks {unknown}"
        if b.mode == "manual":
            missing = sorted(ids - set(b.assignments))
            if missing:
                return f"manual allocation must give every subtask a member; missing {missing}"
        else:
            others = sorted(t for t, m in b.assignments.items() if m != p.participant)
            if others:
                return f"in semi-autonomous allocation you pick only your own subtasks; {others} are not yours"
        for t, m in b.assignments.items():
            if m not in s.subs[t].durations:
                return f"{m} cannot do {t} (the robot only fetches)" if m == p.robot else f"{m} cannot do {t}"
        try:
            return with_authority(self._starting_problem(), b.mode, p.participant, dict(b.assignments))
        except ProblemError as e:
            return str(e)

    # --- planning ----------------------------------------------------------------------------------------
    def _starting_problem(self) -> Problem:
        """The base problem with every subtask released when dispatch can first reach a member."""
        s, p = self.s, self.s.settings
        h = p.handoff_seconds if p.handoff_seconds is not None else 2 * s.dt
        start = starting_problem(s.base, s.now + s.dt, h, p.duration_slack)
        return msgspec.structs.replace(start, objective=p.objective)  # 003 eq. 12 by default

    def _with_preference(self, p: Problem) -> Problem:
        if self.setting_applied == "neutral" or p.authority.mode != "autonomous":
            return p  # manual / semi: the participant allocated its own work
        participant = self.s.settings.participant
        kind = self.prefers or "build"
        preferred = [t.id for t in p.subtasks if t.kind == kind and participant in t.durations]
        return with_preference_setting(p, participant, preferred, self.setting_applied)

    def plan(self, allocated: Problem | None = None, force_autonomous: bool = False) -> None:
        """The first schedule, of the participant's allocation or the robot's; executing from now on."""
        s, ps = self.s, self.s.settings
        p = allocated if allocated is not None and not force_autonomous else \
            with_authority(self._starting_problem(), "autonomous", ps.participant)
        p = self._with_preference(p)
        t0 = time.perf_counter()
        for limit in (ps.solve_seconds, 4 * ps.solve_seconds):  # a busy machine: once more
            try:
                sched = s.solve(p, limit=limit)
                reason = "" if sched.makespan is not None else sched.message or sched.status
            except ProblemError as e:
                sched, reason = None, str(e)
            if not reason or "infeasible" in reason:
                break
        s.planner_seconds.append(time.perf_counter() - t0)
        if reason:
            if allocated is not None and not force_autonomous and self.attempt + 1 < ps.max_attempts:
                self.attempt += 1
                s.log.info("allocation leaves no schedule: %s", reason)
                s.command(ps.participant, Rejection(of_sender=ps.participant, of_seq=-1, of_kind="allocation_choice",
                                                    reason=f"no feasible schedule with this allocation: {reason}"))
                return self.ask(f"no feasible schedule with this allocation: {reason}")
            if p.preferences is not None:
                s.log.warning("no schedule under the %s preference setting (%s): planning without it",
                              self.setting, reason)
                self.fallback = f"the {self.setting} setting left no schedule: {reason}"
                self.setting_applied = "neutral"
                return self.plan(allocated, force_autonomous)
            if allocated is not None and not force_autonomous:
                self.fallback = f"no schedule with the participant's allocation ({reason}): robot allocated"
                return self.plan(None, True)
            raise RuntimeError(f"no schedule for the team: {reason}")
        self.exe.begin(p, sched)
        if not self.allocation:
            self.allocation = dict(self.exe.first_plan)
        s.phase = "executing"
        s.log.info("schedule: makespan %.0f s, max workload %.0f s (%s %s, %.2f s): %s", sched.makespan,
                   sched.max_workload, sched.objective_name, sched.status, s.planner_seconds[-1], sched.method)


__all__ = ["Allocation"]
