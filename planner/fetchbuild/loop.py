"""The fetch/build planner's decision loop (001 sections 3-6, 003 III-IV): the robot as the team's
scheduler and dispatcher. Pure: it takes decoded messages and the clock time and returns what to publish
(``Send``); the peer (``planner.fetchbuild.peer``) feeds it, a test feeds it scripts.

    start      ask the participant to allocate (manual / semi, or only its preference)   allocation.py
               or allocate alone (autonomous), and solve the first schedule
    asking     refuse an invalid or infeasible allocation with a reason, and ask again
    executing  dispatch each subtask with its start window; track starts and finishes;   dispatch.py
               reschedule on an overrun, a failure, a start or finish out of bounds
               freeze for the SAGAT probe at ``sagat_at`` and score the answers          probe.py
    done       every kit fetched and built: ``SessionEnd`` with the figures of 003       summary.py

Each tick runs, in order: the allocation phase (first tick, or the answer timeout), the overrun checks,
the SAGAT freeze, the end (waiting a little for the SAGAT answers), and dispatch.
"""
from __future__ import annotations

import logging

from planner.engine import Problem
from protocols.events import WORLD_EVENT_TYPES, ZoneViolation
from protocols.messages import AckFinish, AckStart, AllocationChoice, Dispatch, Envelope, SagatAnswer, Tick

from .allocation import Allocation
from .dispatch import Execution
from .liveness import Liveness
from .probe import SagatProbe
from .settings import FetchBuildPlannerSettings, Send, Session
from .summary import session_end


class FetchBuildLoop:
    """The planner's state: ``settings`` resolved (``FetchBuildPlannerSettings.resolved``), ``base`` the
    team's problem (``problem.load_problem``)."""

    def __init__(self, base: Problem, settings: FetchBuildPlannerSettings, seed: int = 0,
                 log: logging.Logger | None = None) -> None:
        if settings.authority is None or settings.preference is None:
            settings = settings.resolved({})
        self.session = Session(settings, base, seed, **({"log": log} if log is not None else {}))
        self.execution = Execution(self.session)
        self.allocation = Allocation(self.session, self.execution)
        self.probe = SagatProbe(self.session, self.execution)
        self.liveness = Liveness(self.session, self.execution)  # members that die and come back (issue 17)
        self.world_events: dict[str, int] = {}  # type tag -> how many
        self.zone_violations = 0
        self.ended = False
        self.began_at: float | None = None  # when the allocation phase started (003's rescheduling time)

    # --- what tests and the peer read -------------------------------------------------------------------
    @property
    def phase(self) -> str:
        return self.session.phase

    @property
    def members(self) -> list[str]:
        return self.session.members

    # --- incoming -------------------------------------------------------------------------------------------
    def on_action(self, env: Envelope, now: float) -> list[Send]:
        """A member's message on ``action/<member>``."""
        s = self.session
        s.now = now
        b = env.body
        if env.sender not in s.members:
            s.reject(env, f"{env.sender!r} is not a member of this team")
        elif getattr(b, "member", env.sender) != env.sender:
            s.reject(env, f"{env.sender} cannot speak for {b.member}")
        elif isinstance(b, AllocationChoice):
            self.allocation.on_choice(env, b)
        elif isinstance(b, SagatAnswer):
            self.probe.on_answer(env, b)
        elif isinstance(b, AckStart):
            if s.phase != "executing":
                s.reject(env, f"{b.subtask} was not dispatched to {env.sender}")
            else:
                self.execution.on_start(env, b)
        elif isinstance(b, AckFinish):
            self.execution.on_finish(env, b)
        else:
            s.reject(env, f"a {env.kind} is not expected here: members send AckStart, AckFinish, "
                          "AllocationChoice or SagatAnswer")
        return s.take()

    def on_world(self, env: Envelope, now: float) -> list[Send]:
        """A world event (``protocols.events``): counted by type for the summary."""
        self.session.now = now
        ev = env.body
        if not isinstance(ev, WORLD_EVENT_TYPES):
            return self.session.take()
        self.world_events[env.kind] = self.world_events.get(env.kind, 0) + 1
        self.liveness.on_world(ev, env.time)
        if isinstance(ev, ZoneViolation):
            self.zone_violations += 1
            self.session.log.error("zone violation reported by the world: %s in %s by %.3f m%s", ev.member, ev.zone,
                                   ev.depth, f" (near {ev.other})" if ev.other else "")
        return self.session.take()

    def on_member(self, member: str, alive: bool) -> None:
        """A member's liveliness token appeared or disappeared; acted on at the next tick."""
        self.liveness.hear(member, alive)

    # --- a restart (planner.dispatch.recovery) -----------------------------------------------------------------
    def recorded_dispatch(self, d: Dispatch) -> None:
        """What the dead planner told a member, from the recording: it stands unless since overtaken."""
        exe = self.execution
        if d.subtask not in exe.started and d.subtask not in exe.finished and d.member not in self.liveness.down:
            exe.dispatched[str(d.subtask)] = d

    def resume(self, why: str) -> list[Send]:
        """After a replay that did not end where the dead planner was: the rest rescheduled from what happened."""
        if self.session.phase == "executing" and not self.ended:
            self.execution.reschedule(why, "")
        return self.session.take()

    # --- the clock ------------------------------------------------------------------------------------------
    def on_tick(self, tick: Tick, now: float) -> list[Send]:
        s = self.session
        s.now, s.dt = now, tick.dt
        if not self.ended:
            self._step()
        return s.take()

    def _step(self) -> None:
        s, exe = self.session, self.execution
        self.liveness.apply(has_world=bool(self.world_events))
        if s.phase == "start":
            self.began_at = s.now
            self.allocation.start()
        elif s.phase == "asking":
            self.allocation.check_timeout()
        if s.phase != "executing":
            return
        exe.check_overruns()
        if self.probe.due():
            self.probe.freeze()
        if s.settings.sagat_ends and "score" in self.probe.result:
            return self._end("the SAGAT probe was answered and scored: the session ends here (001 6.2.1)")
        if exe.done:
            if self.probe.awaiting_answer():
                return
            return self._end()
        exe.dispatch_ready()

    def _end(self, reason: str = "every kit fetched and built") -> None:
        self.ended = True
        self.session.phase = "done"
        end = session_end(self.session, self.allocation, self.execution, self.probe, self.world_events,
                          self.zone_violations, began_at=self.began_at or 0.0, reason=reason)
        end.details["members_down"] = self.liveness.events
        self.session.end(end)
        self.session.log.info("done: assembly %.0f s, rescheduling %.1f s", end.details["assembly_time"],
                              end.details["rescheduling_time"])


__all__ = ["FetchBuildLoop"]
