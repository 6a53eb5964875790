"""What a simulated member moves with: the world's body (physics, through ``skill/<member>``,
the keys a real robot's driver serves too) or a stand-in that takes the scenario's nominal time;
and the faults a team file injects into a member's work."""
from __future__ import annotations

from typing import Callable, Literal

import msgspec

from protocols.events import SkillDone, SkillEnd
from protocols.kitting import KittingTiming
from protocols.messages import Envelope, Fault, SkillCancel, SkillRequest


class BodySettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    body: Literal["world", "nominal"] = "nominal"  # the world's physics, or nominal durations
    timing: KittingTiming = msgspec.field(default_factory=KittingTiming)  # for the nominal body
    skill_timeout: float = 30.0  # wall seconds to wait for the body's reply to a request (not its end)
    # Simulated seconds a skill may run before the member gives up on it and cancels it: well above the slowest
    # skill of the labs (about a minute, waits at the light and at stations included), or 3x the body's estimate.
    skill_limit_s: float = 300.0
    world: str = "world"  # the member whose physics is the body: when it goes, the skill in progress is gone too


class InjectedFaults:
    """The faults of a team file's plan a member acts on (``fault/<member>``): ``fail_task`` makes the current
    (or next) subtask fail: a world body's skill is cancelled where physics has it (``SkillClient``), a nominal
    one ends failed; ``overrun`` makes the next one run past its upper bound."""

    def __init__(self) -> None:
        self.fail_next = False
        self.overrun_next = False

    def hear(self, env: Envelope) -> None:
        if isinstance(env.body, Fault):
            if env.body.fault == "fail_task":
                self.fail_next = True
            elif env.body.fault == "overrun":
                self.overrun_next = True

    def outcome(self, ok: bool, detail: str) -> tuple[bool, str]:
        """How the subtask ends: as the body said, or failed if a failure was injected."""
        if self.fail_next:
            self.fail_next = False
            return False, "injected failure"
        return ok, detail


class SkillClient:
    """A member's side of the skill interface (``skill/<me>``): one skill at a time, each request with its own id,
    its end the world's SkillDone or SkillFailed that names that id (``on_end(ok, detail)``).

    A member never decides alone that a skill is over: when it gives up (no end within ``skill_limit_s`` of
    simulated time, no reply to the request, an injected failure) it cancels the request and waits for the
    world's confirmation, so its report and the world's physics never disagree. If the world finished the skill
    before the cancel came, that end (done) is what the member reports."""

    def __init__(self, peer, on_end: Callable[[bool, str], None]):
        self.peer, self.on_end = peer, on_end
        self._ids = peer.settings.restarted << 32  # a restarted member's ids do not meet its last life's
        self.current: SkillRequest | None = None
        self.deadline = 0.0
        self.cancelling = ""  # why we cancel ("" while not cancelling)
        self._retry_at = 0.0

    @property
    def busy(self) -> bool:
        return self.current is not None

    def start(self, skill: str, **fields) -> str:
        """Ask the body; "" when it runs (or its fate is being settled), else the body's reason for refusing."""
        peer = self.peer
        self._ids += 1
        req = SkillRequest(member=peer.name, skill=skill, id=self._ids, **fields)
        reply = peer.request(peer.keys.skill(peer.name), req, timeout=peer.params.skill_timeout)
        if reply is not None and not getattr(reply.body, "accepted", False):
            return getattr(reply.body, "reason", "") or reply.kind
        self.current = req
        expected = getattr(reply.body, "expected_duration", 0.0) if reply is not None else 0.0
        self.deadline = peer.now + max(peer.params.skill_limit_s, 3.0 * expected)
        if reply is None:  # the world may or may not have it: settle it (next tick) before doing anything else
            self.cancelling = f"no reply from the body within {peer.params.skill_timeout:g} s"
            self._retry_at = peer.now
        return ""

    def cancel(self, why: str) -> None:
        if self.current is None:
            return
        peer = self.peer
        self.cancelling = why
        self._retry_at = peer.now + 5.0
        reply = peer.request(peer.keys.skill(peer.name), SkillCancel(member=peer.name, id=self.current.id),
                             timeout=peer.params.skill_timeout)
        if reply is not None and getattr(reply.body, "known", True) is False:
            self._end(False, f"{why}; the body never had the request")  # nothing will come from the world
        elif reply is None:
            peer.log.warning("no reply to the cancel of request %d: asking again", self.current.id)

    def hear(self, ev) -> None:
        """A world event: the end of our current request, if it names it."""
        if isinstance(ev, SkillEnd) and self.current is not None and ev.member == self.peer.name \
                and ev.request == self.current.id:
            if isinstance(ev, SkillDone):
                self._end(True, "")
            else:  # a cancel we asked for says why we asked
                self._end(False, self.cancelling or ev.reason if ev.reason == "cancelled" else ev.reason)

    def member(self, member: str, alive: bool) -> None:
        """A liveliness change (the member's ``watch_members``): a world that goes takes the skill in progress
        with it (a restarted world rebuilds the lab from the recording, without it), so it ends failed here."""
        if member == self.peer.params.world and not alive and self.current is not None:
            self._end(False, f"the world ({member}) went away during {self.current.skill} #{self.current.id}")

    def tick(self) -> None:
        """Give up on a skill that runs past its limit; ask again about a cancel nobody answered."""
        now = self.peer.now
        if self.current is None:
            return
        if not self.cancelling and now > self.deadline:
            self.peer.log.warning("%s #%d has not ended after %.0f s: cancelling it", self.current.skill,
                                  self.current.id, now - (self.deadline - self.peer.params.skill_limit_s))
            self.cancel(f"{self.current.skill} did not end within {self.peer.params.skill_limit_s:g} s")
        elif self.cancelling and now >= self._retry_at:
            self.cancel(self.cancelling)

    def _end(self, ok: bool, detail: str) -> None:
        self.current, self.cancelling = None, ""
        self.on_end(ok, detail)
