"""A member of a dispatch team as it follows dispatch (001 sections 3-6, 003 IV.F; 004 IV.A): a robot (the PR2, a
youBot) or, through a lab's human member, a person.

A ``Dispatch`` on ``command/<me>`` gives a subtask and its start window; the member starts it (after its reaction
time), acknowledges the start (``AckStart``) and the finish (``AckFinish``) on ``action/<me>``. Its body is the
world's (``agents.body.SkillClient``: a ``SkillRequest`` with its own id on ``skill/<me>``, the end the world's
``SkillDone`` / ``SkillFailed`` that names that id; a skill that runs past its limit, or an injected failure, is
cancelled where physics has it) or nominal (the planned time passes on the simulated clock). A ``fail_task`` fault
(``fault/<me>``) makes its current or next subtask fail.

A lab's member gives ``plan(d)`` (the skill, the seconds it asks its body for, the nominal time) and its
scenario's rules: ``keeps_windows`` (003 IV.F: a new Dispatch of a waiting subtask moves its window, and a start
comes by the window's latest start; else the member starts at the earliest start and a Dispatch it has is
ignored), ``nominal_fails_at_once`` (004: a nominal body's subtask fails as soon as the fault comes; else at its
end), ``acks_first`` (004: the start is acknowledged as the member sets out, before it asks its body; else once the
body has taken the request).
"""
from __future__ import annotations

import random
from typing import Callable, ClassVar

from protocols.messages import AckFinish, AckStart, Dispatch, Envelope, Rejection, Tick
from protocols.peer import Peer

from ..body import InjectedFaults, SkillClient


class DispatchMember(Peer):
    """What every member of a dispatch team does: follow dispatch, take the time, acknowledge."""

    kind = "dispatch-member"
    reaction_s = 0.0
    keeps_windows: ClassVar[bool] = True
    nominal_fails_at_once: ClassVar[bool] = False
    acks_first: ClassVar[bool] = False
    # a simulated person: (the lab's persona loader, the presets file the launcher gives); its persona's reaction_s
    persona_presets: ClassVar[tuple[Callable, str] | None] = None

    def setup(self) -> None:
        self.rng = random.Random(f"{self.settings.seed}:{self.name}")  # the member's own draws
        if self.persona_presets is not None:
            self.persona = self.load_persona(*self.persona_presets)
            self.reaction_s = self.persona.reaction_s
        self.faults = InjectedFaults()
        self.body = SkillClient(self, self._finish)
        self.queue: list[Dispatch] = []  # dispatched, not started yet
        self.current: Dispatch | None = None
        self.start_at: float | None = None
        self.done_at: float | None = None
        self.dt = 1.0
        if self.params.body == "world":
            self.watch_members()  # a world that goes takes the skill in progress with it (SkillClient.member)
        self.subscribe(self.keys.command(self.name), self.on_command)
        self.subscribe(self.keys.fault(self.name), self.on_fault)
        if self.params.body == "world":
            self.subscribe(self.keys.world_event, self.on_world)

    def load_persona(self, loader, presets_file: str):
        """A simulated person's persona: ``params.persona`` of the presets file ``params.personas`` (the launcher
        fills in ``presets_file``) with ``params.overrides``, by the lab's ``loader``."""
        p = self.params
        if not p.personas:
            raise ValueError(f"no presets file: give params.personas (the launcher fills in {presets_file})")
        return loader(p.persona, p.overrides, p.personas)

    # --- the lab's own ----------------------------------------------------------------------------
    def plan(self, d: Dispatch) -> tuple[str, float | None, float]:
        """(the skill, the seconds to ask the world's body for (None: as long as it needs), the nominal body's
        time) of dispatched subtask ``d``."""
        raise NotImplementedError

    # --- hearing --------------------------------------------------------------------------------
    def on_command(self, env: Envelope) -> None:
        body = env.body
        if isinstance(body, Dispatch) and body.member == self.name:
            self.dispatched(body)
        elif isinstance(body, Rejection):
            self.log.info("my %s was rejected: %s", body.of_kind, body.reason)
        else:
            self.on_other_command(env)

    def dispatched(self, d: Dispatch) -> None:
        known = self.current is not None and self.current.subtask == d.subtask or \
            any(q.subtask == d.subtask for q in self.queue)
        if not known:
            self.queue.append(d)
        elif self.keeps_windows:  # a new window for a subtask waiting to start
            if self.queue and self.queue[0].subtask == d.subtask:
                self.start_at = None
            self.queue = [q if q.subtask != d.subtask else d for q in self.queue]

    def on_other_command(self, env: Envelope) -> None:
        pass

    def on_fault(self, env: Envelope) -> None:
        self.faults.hear(env)
        if self.nominal_fails_at_once and self.faults.fail_next and self.current is not None \
                and self.params.body == "nominal":
            self._finish(*self.faults.outcome(False, ""))  # a nominal body: the running subtask fails now

    def on_member(self, member: str, alive: bool) -> None:
        self.body.member(member, alive)

    def on_world(self, env: Envelope) -> None:
        if self.current is not None:
            self.body.hear(env.body)

    # --- doing ----------------------------------------------------------------------------------
    def start_time(self, d: Dispatch) -> float:
        """When to start ``d``: after the reaction time from its earliest start (by its latest, keeping windows)."""
        t = max(d.earliest_start, self.now) + self.reaction_s
        return min(d.latest_start, t) if self.keeps_windows else t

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
                self.start_at = self.start_time(d)
            if self.now >= self.start_at - 1e-9:
                self.queue.pop(0)
                self.start_at = None
                self._start(d)
        self.on_work_tick(tick)

    def on_work_tick(self, tick: Tick) -> None:
        pass

    def _start(self, d: Dispatch) -> None:
        skill, ask, nominal = self.plan(d)
        acked = self.acks_first
        if acked:
            self._ack_start(d)
        if self.params.body == "world":
            why = self.body.start(skill, subtask=d.subtask, seconds=ask)
            if why:
                self.log.warning("%s refused by the body: %s", d.subtask, why)
                if not acked:
                    self._ack_start(d)
                self.current = d
                self._finish(False, why)
                return
            self.done_at = None
        else:
            self.done_at = self.now + nominal
        self.current = d
        self.log.info("start %s at %.1f", d.subtask, self.now)
        if not acked:
            self._ack_start(d)

    def _ack_start(self, d: Dispatch) -> None:
        self.publish(self.keys.action(self.name), AckStart(member=self.name, subtask=d.subtask))

    def _finish(self, ok: bool, detail: str) -> None:
        self.publish(self.keys.action(self.name),
                     AckFinish(member=self.name, subtask=self.current.subtask, ok=ok, detail=detail))
        self.current, self.done_at = None, None
