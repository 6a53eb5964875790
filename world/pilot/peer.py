"""The pilot world peer (kind ``pilot-world``): the lab of 004 IV.A in SAPIEN physics as a member of the team
(``world.dispatch.peer``: it serves the bodies' skill interface, ``skill/<member>`` of Kooka, Burra and the human's
avatar, with cancels and the emergency stop, publishes every physical fact and the poses, and rebuilds the lab
from the recording after a restart). A request is answered at once: accepted with the expected duration, or
refused with the reason (``check``). It watches the team's liveliness: a member whose token goes is halted at the
next tick (``PilotWorld.halt``: its skill ends failed, its body is taken out of the way), so the world never goes
on moving a body whose mind is gone.
"""
from __future__ import annotations

import msgspec

from protocols.events import SkillFailed
from protocols.messages import Envelope, SkillRequest, Tick

from ..dispatch.peer import DispatchWorldPeer
from .lab import load_pilot_lab, parse_subtask


class PilotWorldSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    lab: str  # the lab scenario (the team file gives it, e.g. deploy/scenarios/pilot-lab.toml)
    robots: tuple[str, str] = ("kooka", "burra")  # the members whose bodies are the youBots (the lab's order)
    human: str = "human"
    state_every: float = 1.0
    view_every: float = 0.2  # simulated seconds between the 3D view's frames (world.view; 0: none)


class PilotWorldPeer(DispatchWorldPeer):
    kind, settings_type = "pilot-world", PilotWorldSettings
    wing = ("pilot", load_pilot_lab, "world.pilot.world:PilotWorld")

    def bodies(self) -> dict:
        return {"robots": tuple(self.params.robots), "human": self.params.human}

    def setup(self) -> None:
        super().setup()
        self.gone: list[str] = []  # members whose liveliness went, halted at the next tick
        self.watch_members()

    def on_member(self, member: str, alive: bool) -> None:
        if not alive and member in self.world.members():
            self.gone.append(member)

    # ---- requests ----------------------------------------------------------------------------------------------
    def check(self, env: Envelope, req: SkillRequest) -> str:
        if env.sender != req.member:
            return f"{env.sender!r} cannot move {req.member!r}'s body"
        try:
            kind, kit, step = parse_subtask(req.subtask)
        except ValueError as e:
            return str(e)
        if req.skill != kind:
            return f"a {req.skill} cannot do subtask {req.subtask!r}"
        b = 10 * kit + step
        reason = self.world.refusal(req.member, kind, b, req.seconds)
        if not reason and any(q.member == req.member for q, _ in self.queued):
            reason = f"{req.member} is busy with a skill starting at the next tick"
        if not reason and any(parse_subtask(q.subtask)[1:] == (kit, step) for q, _ in self.queued):
            reason = f"bin {b} is already being moved"
        return reason

    def expected(self, req: SkillRequest) -> float:
        return self.world.expected_seconds(req.member, req.subtask, req.seconds)

    def start(self, req: SkillRequest):
        kind, kit, step = parse_subtask(req.subtask)
        handle = getattr(self.world, kind)(req.member, 10 * kit + step, req.seconds, request=req.id)
        return None if handle.done else handle  # a refusal comes back as a SkillFailed naming the request

    def on_tick(self, tick: Tick) -> None:
        for member in self.gone:
            self.log.warning("%s went down at %.1f: its body is halted", member, tick.time)
            self.world.halt(member, f"{member} went down")
            for req, _ in [q for q in self.queued if q[0].member == member]:  # accepted, not started: ended too
                self._publish_end(SkillFailed(t=tick.time, member=member, skill=req.skill, subtask=req.subtask,
                                              reason=f"{member} went down before it started", request=req.id))
            self.queued = [q for q in self.queued if q[0].member != member]
        self.gone = []
        super().on_tick(tick)
