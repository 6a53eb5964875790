"""Members of the fetch/build team (001 sections 3-6, 003 IV) as they follow dispatch: the PR2 fetcher
(kind ``pr2``: fetches only) and, through ``agents.fetchbuild.participant``, the human members.

Each follows dispatch as every dispatch team's member does (``agents.dispatch.member``: a ``Dispatch`` gives a
subtask and its start window, the member starts within it, a new Dispatch moves the window; its body is the
world's, through ``SkillClient``, or nominal). Durations are drawn within [lb, ub] of the team's problem
(``bounds``, which the launcher reads from the problem file) from a seeded RNG (the persona's pace); a persona
option, the ``overrun`` parameter or an ``overrun`` Fault makes one run past its upper bound."""
from __future__ import annotations

import math

from protocols.messages import Dispatch

from ..body import BodySettings
from ..dispatch.member import DispatchMember


class MemberSettings(BodySettings, frozen=True, forbid_unknown_fields=True):
    bounds: dict[str, tuple[float, float, str]] = {}  # subtask -> (lb, ub, kind) for me, from the team's problem
    planner: str = "planner"
    overrun: tuple[str, ...] = ()  # subtasks this member runs past their upper bound
    overrun_nth: int = 0  # the n-th subtask this member does (1 = its first) runs past its upper bound; 0 = none
    overrun_factor: float = 1.4  # x the upper bound, for those
    robot_seconds: dict[str, float] = {}  # the PR2: its fetch times from the lab's motions ("fetchN" -> s)


class FetchBuildMember(DispatchMember):
    """What every member of the team does: follow dispatch, take the time, acknowledge."""

    kind = "fb-member"
    settings_type = MemberSettings
    pace, pace_sd, reaction_s, overrun_p, overrun_factor = 0.5, 0.0, 0.0, 0.0, 1.4

    def setup(self) -> None:
        self.bounds = dict(self.params.bounds)
        if not self.bounds:
            raise ValueError(f"{self.name}: no subtask bounds; give params.bounds (the launcher reads them from the team's problem file)")
        self.done_count = 0
        super().setup()

    def duration(self, subtask: str) -> float:
        """The time this subtask takes this member: within [lb, ub] at the persona's pace, or past ub."""
        lb, ub, _ = self.bounds.get(subtask, (0.0, 0.0, ""))
        share = min(1.0, max(0.0, self.rng.gauss(self.pace, self.pace_sd))) if self.pace_sd > 0 else self.pace
        d = lb + share * (ub - lb)
        self.done_count += 1
        nth = self.params.overrun_nth > 0 and self.done_count == self.params.overrun_nth
        told = subtask in self.params.overrun or nth or self.faults.overrun_next  # by the team file or a fault
        over = told or (self.overrun_p > 0 and self.rng.random() < self.overrun_p)
        if over:
            self.faults.overrun_next = False
            factor = self.params.overrun_factor if told else self.overrun_factor
            d = ub * factor
        # end on a tick: never below lb, and within ub unless overrunning
        d = math.ceil(d / self.dt - 1e-9) * self.dt
        if over:
            return max(d, lb)
        if d > ub:  # the upper bound is not on a tick: the last tick within it, if any
            d = math.floor(ub / self.dt + 1e-9) * self.dt
        return max(d, lb)

    def plan(self, d: Dispatch) -> tuple[str, float, float]:
        sid = str(d.subtask)
        seconds = self.duration(sid)
        lb, _, kind = self.bounds.get(sid, (0.0, 0.0, "fetch"))
        ask = max(lb - 2 * self.dt, seconds - 2 * self.dt, 0.0)  # the body starts a tick later, its end is heard one after
        return ("build" if kind == "build" else "fetch"), ask, seconds


class PR2Member(FetchBuildMember):
    """The PR2: fetches only, at its own fixed speed (or the lab's motions)."""

    kind = "pr2"
    settings_type = MemberSettings

    def setup(self) -> None:
        super().setup()
        self.pace, self.pace_sd = 1.0, 0.0
        # [s, ceil(s)], as the planner takes them: the clock ticks in whole seconds
        for sid, s in self.params.robot_seconds.items():
            if sid in self.bounds:
                self.bounds[sid] = (s, math.ceil(s - 1e-9), "fetch")
