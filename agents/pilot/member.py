"""Members of the pilot team (004 IV.A) as they follow dispatch: the youBots (kind ``youbot``: Kooka fetches, Burra
builds kit 2 and may fetch) and, through ``agents.pilot.human``, the human builder.

A ``Dispatch`` on ``command/<me>`` gives a subtask ("fetch13": bring bin 13 to bench1; "build13": build step 3 of
kit 1); the member starts it at the window's start (after its reaction time), acknowledges the start (``AckStart``)
and the end (``AckFinish``) on ``action/<me>``. Its body is the world's (a ``SkillRequest`` on ``skill/<me>``; the end
is the world's ``SkillDone`` / ``SkillFailed``) or nominal (the expected time passes on the simulated clock). A
``fail_task`` fault (``fault/<me>``) makes its current or next subtask end failed: 004's malfunction of Kooka."""
from __future__ import annotations

from protocols.events import SkillDone, SkillEnd
from protocols.messages import AckFinish, AckStart, Dispatch, Envelope, Rejection, SkillRequest, Tick
from protocols.peer import Peer

from ..body import BodySettings, InjectedFaults


class PilotMemberSettings(BodySettings, frozen=True, forbid_unknown_fields=True, kw_only=True):
    seconds: dict[str, float] = {}  # subtask -> s, for the nominal body (the launcher gives the lab's for a youBot)


class PilotMember(Peer):
    kind = "pilot-member"
    settings_type = PilotMemberSettings
    reaction_s = 0.0

    def setup(self) -> None:
        self.faults = InjectedFaults()
        self.queue: list[Dispatch] = []
        self.current: Dispatch | None = None
        self.start_at: float | None = None
        self.done_at: float | None = None
        self.dt = 1.0
        self.subscribe(self.keys.command(self.name), self.on_command)
        self.subscribe(self.keys.fault(self.name), self.on_fault)
        if self.params.body == "world":
            self.subscribe(self.keys.world_event, self.on_world)

    def on_fault(self, env: Envelope) -> None:
        self.faults.hear(env)
        if self.faults.fail_next and self.current is not None and self.params.body == "nominal":
            self._finish(False, "")  # a nominal body: the running subtask fails now

    def on_command(self, env: Envelope) -> None:
        b = env.body
        if isinstance(b, Dispatch) and b.member == self.name:
            if (self.current is None or self.current.subtask != b.subtask) and all(d.subtask != b.subtask for d in self.queue):
                self.queue.append(b)
        elif isinstance(b, Rejection):
            self.log.info("my %s was rejected: %s", b.of_kind, b.reason)
        else:
            self.on_other_command(env)

    def on_other_command(self, env: Envelope) -> None:
        pass

    def on_world(self, env: Envelope) -> None:
        ev = env.body
        if isinstance(ev, SkillEnd) and ev.member == self.name and self.current is not None \
                and str(ev.subtask) == str(self.current.subtask):
            self._finish(isinstance(ev, SkillDone), "" if isinstance(ev, SkillDone) else ev.reason)

    def seconds_for(self, subtask: str) -> float | None:
        """How long I mean to take (None: as long as my body needs)."""
        return None

    def on_tick(self, tick: Tick) -> None:
        self.dt = tick.dt
        if self.current is not None and self.done_at is not None and self.now >= self.done_at - 1e-9:
            self._finish(True, "")
        if self.current is None and self.queue:
            d = self.queue[0]
            if self.start_at is None:
                self.start_at = max(d.earliest_start, self.now) + self.reaction_s
            if self.now >= self.start_at - 1e-9:
                self.queue.pop(0)
                self.start_at = None
                self._start(d)
        self.on_work_tick(tick)

    def on_work_tick(self, tick: Tick) -> None:
        pass

    def _start(self, d: Dispatch) -> None:
        sid = str(d.subtask)
        seconds = self.seconds_for(sid)
        self.current = d
        self.publish(self.keys.action(self.name), AckStart(member=self.name, subtask=d.subtask))
        if self.params.body == "world":
            reply = self.request(self.keys.skill(self.name), SkillRequest(
                member=self.name, skill=sid.rstrip("0123456789"), subtask=sid, seconds=seconds),
                timeout=self.params.skill_timeout)
            if reply is None or not getattr(reply.body, "accepted", False):
                why = "no answer from the body" if reply is None else getattr(reply.body, "reason", reply.kind)
                self.log.warning("%s refused by the body: %s", sid, why)
                self._finish(False, why)
                return
            self.done_at = None
        else:
            nominal = seconds if seconds is not None else self.params.seconds.get(sid, 0.0)
            self.done_at = self.now + max(nominal, self.dt)
        self.log.info("start %s at %.1f", sid, self.now)

    def _finish(self, ok: bool, detail: str) -> None:
        ok, detail = self.faults.outcome(ok, detail)
        self.publish(self.keys.action(self.name), AckFinish(member=self.name, subtask=self.current.subtask, ok=ok,
                                                            detail=detail))
        self.current, self.done_at = None, None


class YouBotMember(PilotMember):
    """Kooka or Burra: a youBot's mind. Its body's motions set its times."""

    kind = "youbot"


__all__ = ["PilotMember", "YouBotMember", "PilotMemberSettings"]
