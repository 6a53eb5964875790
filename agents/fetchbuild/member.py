"""Members of the fetch/build team (001 sections 3-6, 003 IV) as they follow dispatch: the PR2 fetcher
(kind ``pr2``: fetches only) and, through ``agents.fetchbuild.participant``, the human members.

Each follows dispatch: a ``Dispatch`` on ``command/<me>`` gives a subtask and its start window; the
member starts within it, acknowledges the start (``AckStart``) and the finish (``AckFinish``) on
``action/<me>``. Its body is the world's (a ``SkillRequest`` query on ``skill/<me>``, the end a
``SkillDone`` or ``SkillFailed`` world event) or nominal: the drawn duration passes on the simulated clock.
Durations are drawn within [lb, ub] of the team's problem (``bounds``, which the launcher reads from the
problem file) from a seeded RNG (the persona's pace); a persona option, the ``overrun`` parameter or an
``overrun`` Fault makes one run past its upper bound."""
from __future__ import annotations

import math
import random

from protocols.messages import AckFinish, AckStart, Dispatch, Envelope, Rejection, Tick
from protocols.peer import Peer

from ..body import BodySettings, InjectedFaults, SkillClient


class MemberSettings(BodySettings, frozen=True, forbid_unknown_fields=True):
    bounds: dict[str, tuple[float, float, str]] = {}  # subtask -> (lb, ub, kind) for me, from the team's problem
    planner: str = "planner"
    overrun: tuple[str, ...] = ()  # subtasks this member runs past their upper bound
    overrun_nth: int = 0  # the n-th subtask this member does (1 = its first) runs past its upper bound; 0 = none
    overrun_factor: float = 1.4  # x the upper bound, for those
    robot_seconds: dict[str, float] = {}  # the PR2: its fetch times from the lab's motions ("fetchN" -> s)


class FetchBuildMember(Peer):
    """What every member of the team does: follow dispatch, take the time, acknowledge."""

    kind = "fb-member"
    settings_type = MemberSettings
    pace, pace_sd, reaction_s, overrun_p, overrun_factor = 0.5, 0.0, 0.0, 0.0, 1.4

    def setup(self) -> None:
        self.rng = random.Random(f"{self.settings.seed}:{self.name}")
        self.bounds = dict(self.params.bounds)
        if not self.bounds:
            raise ValueError(f"{self.name}: no subtask bounds; give params.bounds (the launcher reads them from the team's problem file)")
        self.faults = InjectedFaults()
        self.body = SkillClient(self, self._finish)
        self.done_count = 0
        self.queue: list[Dispatch] = []  # dispatched, not started yet
        self.current: Dispatch | None = None
        self.start_at: float | None = None
        self.done_at: float | None = None
        self.dt = 1.0
        if self.params.body == "world":
            self.watch_members()  # a world that goes takes the skill in progress with it (SkillClient.member)
        self.subscribe(self.keys.command(self.name), self.on_command)
        self.subscribe(self.keys.fault(self.name), self.faults.hear)
        if self.params.body == "world":
            self.subscribe(self.keys.world_event, self.on_world)

    # --- hearing --------------------------------------------------------------------------------
    def on_command(self, env: Envelope) -> None:
        body = env.body
        if isinstance(body, Dispatch) and body.member == self.name:
            if self.current is not None and self.current.subtask == body.subtask or \
                    any(d.subtask == body.subtask for d in self.queue):
                if self.queue and self.queue[0].subtask == body.subtask:
                    self.start_at = None
                self.queue = [d if d.subtask != body.subtask else body for d in self.queue]  # a new window
                return
            self.queue.append(body)
        elif isinstance(body, Rejection):
            self.log.info("my %s was rejected: %s", body.of_kind, body.reason)
        else:
            self.on_other_command(env)

    def on_other_command(self, env: Envelope) -> None:
        pass

    def on_member(self, member: str, alive: bool) -> None:
        self.body.member(member, alive)

    def on_world(self, env: Envelope) -> None:
        if self.current is not None:
            self.body.hear(env.body)

    # --- doing ----------------------------------------------------------------------------------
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

    def on_tick(self, tick: Tick) -> None:
        self.dt = tick.dt
        if self.body.busy:
            if self.faults.fail_next and not self.body.cancelling:  # fails mid-task: physics stops there
                self.faults.fail_next = False
                self.body.cancel("injected failure")
            self.body.tick()
        if self.current is not None and self.done_at is not None and self.now >= self.done_at - 1e-9:
            self._finish(*self.faults.outcome(True, ""))
        if self.current is None and self.queue:
            d = self.queue[0]
            if self.start_at is None:
                self.start_at = min(d.latest_start, max(d.earliest_start, self.now) + self.reaction_s)
            if self.now >= self.start_at - 1e-9:
                self.queue.pop(0)
                self.start_at = None
                self._start(d)
        self.on_work_tick(tick)

    def on_work_tick(self, tick: Tick) -> None:
        pass

    def _start(self, d: Dispatch) -> None:
        seconds = self.duration(str(d.subtask))
        kind = self.bounds.get(str(d.subtask), (0, 0, "fetch"))[2]
        if self.params.body == "world":
            lb = self.bounds.get(str(d.subtask), (0.0, 0.0, ""))[0]
            ask = max(lb - 2 * self.dt, seconds - 2 * self.dt, 0.0)  # the body starts a tick later, its end is heard one after
            why = self.body.start("build" if kind == "build" else "fetch", subtask=d.subtask, seconds=ask)
            if why:
                self.log.warning("%s refused by the body: %s", d.subtask, why)
                self.publish(self.keys.action(self.name), AckStart(member=self.name, subtask=d.subtask))
                self.current = d
                self._finish(False, why)
                return
            self.done_at = None
        else:
            self.done_at = self.now + seconds
        self.current = d
        self.log.info("start %s at %.1f for %.1f s", d.subtask, self.now, seconds)
        self.publish(self.keys.action(self.name), AckStart(member=self.name, subtask=d.subtask))

    def _finish(self, ok: bool, detail: str) -> None:
        self.publish(self.keys.action(self.name),
                     AckFinish(member=self.name, subtask=self.current.subtask, ok=ok, detail=detail))
        self.current, self.done_at = None, None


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
