"""The pilot world peer (kind ``pilot-world``): the lab of 004 IV.A in SAPIEN physics as a member of the team.

It steps physics with the clock, serves the bodies' skill interface (``skill/<member>``: Kooka, Burra and the human's
avatar), and publishes every physical fact (``world/event``) and the poses (``world/state``). A request is answered
at once: accepted with the expected duration, or refused with the reason; an accepted skill starts at the first tick
after the request, so a lockstep run does not depend on when it came. It watches the team's liveliness: a member
whose token goes is halted at the next tick (``PilotWorld.halt``: its skill ends failed, its body is taken out of
the way), so the world never goes on moving a body whose mind is gone.
"""
from __future__ import annotations

import math

import msgspec

from protocols.events import KitBuilt, KitFetched, SkillFailed
from protocols.messages import Envelope, Pose, SkillReply, SkillRequest, Tick, WorldState

from ..lab_peer import LabPeer
from .lab import load_pilot_lab, parse_subtask


class PilotWorldSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    lab: str  # the lab scenario (the team file gives it, e.g. deploy/scenarios/pilot-lab.toml)
    robots: tuple[str, str] = ("kooka", "burra")  # the members whose bodies are the youBots (the lab's order)
    human: str = "human"
    state_every: float = 1.0


class PilotWorldPeer(LabPeer):
    kind = "pilot-world"
    settings_type = PilotWorldSettings
    moves = (KitFetched, KitBuilt)

    def setup(self) -> None:
        from .world import PilotWorld  # SAPIEN is imported by the world peer only

        p = self.params
        self.lab = load_pilot_lab(p.lab)
        self.world = PilotWorld(self.lab, seed=self.settings.seed, robots=tuple(p.robots), human=p.human)
        self.queued: list[tuple[SkillRequest, float]] = []
        self.gone: list[str] = []  # members whose liveliness went, halted at the next tick
        for member in self.world.members():
            self.serve(self.keys.skill(member), self.on_skill)
        self.watch_members()

    def on_member(self, member: str, alive: bool) -> None:
        if not alive and member in self.world.members():
            self.gone.append(member)

    def on_skill(self, env: Envelope) -> SkillReply:
        req = env.body
        if not isinstance(req, SkillRequest):
            return SkillReply(accepted=False, reason=f"a {env.kind} is not a skill request")
        if env.sender != req.member:
            return SkillReply(accepted=False, reason=f"{env.sender!r} cannot move {req.member!r}'s body")
        try:
            kind, kit, step = parse_subtask(req.subtask)
        except ValueError as e:
            return SkillReply(accepted=False, reason=str(e))
        if req.skill != kind:
            return SkillReply(accepted=False, reason=f"a {req.skill} cannot do subtask {req.subtask!r}")
        b = 10 * kit + step
        reason = self.world.refusal(req.member, kind, b, req.seconds)
        if not reason and any(q.member == req.member for q, _ in self.queued):
            reason = f"{req.member} is busy with a skill starting at the next tick"
        if not reason and any(parse_subtask(q.subtask)[1:] == (kit, step) for q, _ in self.queued):
            reason = f"bin {b} is already being moved"
        if reason:
            self.log.info("refused %s of %s: %s", req.subtask, req.member, reason)
            return SkillReply(accepted=False, reason=reason)
        self.queued.append((req, env.time))
        return SkillReply(accepted=True, expected_duration=self.world.expected_seconds(req.member, req.subtask, req.seconds))

    def on_tick(self, tick: Tick) -> None:
        for member in self.gone:
            self.log.warning("%s went down at %.1f: its body is halted", member, tick.time)
            self.world.halt(member, f"{member} went down")
            for req, _ in [q for q in self.queued if q[0].member == member]:  # accepted, not started: ended too
                self._publish_end(SkillFailed(t=tick.time, member=member, skill=req.skill, subtask=req.subtask,
                                              reason=f"{member} went down before it started", request=req.id))
            self.queued = [q for q in self.queued if q[0].member != member]
        self.gone = []
        due = [q for q in self.queued if q[1] < tick.time]
        self.queued = [q for q in self.queued if q[1] >= tick.time]
        for req, _ in sorted(due, key=lambda q: q[0].member):
            kind, kit, step = parse_subtask(req.subtask)
            getattr(self.world, kind)(req.member, 10 * kit + step, req.seconds)  # a refusal: a SkillFailed event
        self.step_and_publish(tick)

    def _publish_state(self) -> None:
        snap = self.world.poses()
        poses = [Pose(n, x, y, 0.0, yaw) for n, (x, y, yaw) in snap["robots"].items()]
        hx, hy, hh = snap["human"]
        poses.append(Pose(self.params.human, hx, hy, 0.0, hh))
        for k, (x, y, z, qw, _qx, _qy, qz) in snap["bins"].items():
            poses.append(Pose(f"bin{k}", x, y, z, 2 * math.atan2(qz, qw)))
        self.publish(self.keys.world_state, WorldState(poses=tuple(poses)))

    def teardown(self) -> None:
        self.log.info("pilot world: %.1f s simulated, %d zone violations", self.world.t, self.world.monitor.violations)
