"""What both world peers do: serve the skill interface of the bodies they simulate, step the physics to each
tick's time, publish every event it produced (as it is: the worlds name their bodies by member), the poses
soon after anything moved, and what a 3D viewer draws (``protocols.view``: the model, the frames of each tick).

The skill interface (``skill/<member>``): a SkillRequest is answered at once (accepted, or why not) and starts
at the first tick after it, so a lockstep run does not depend on when it arrived; its end, a SkillDone or
SkillFailed, names the request's id. A SkillCancel stops it where physics has it (confirmed by its SkillFailed,
reason "cancelled"); a cancel of a request that already ended publishes that end again, so the member hears
it whatever it missed. While the emergency stop is engaged no skill starts (requests are refused with the
reason) and the robots are held (``world.estop``)."""
from __future__ import annotations

from typing import ClassVar

from protocols.events import SkillDone, SkillFailed, ZoneViolation
from protocols.messages import EmergencyStop, Envelope, SkillCancel, SkillReply, SkillRequest, Tick
from protocols.peer import Peer
from protocols.view import ViewFrames

ENDED_KEPT = 64  # per member: the ends of its last requests, for cancels that come after the end


class LabPeer(Peer):
    """A world peer; the lab's own class gives ``world``, ``moves``, ``check`` and ``start``."""

    owns_time: ClassVar[bool] = True  # on the wall clock the launcher hands it the clock (PeerSettings.own_clock)
    moves: ClassVar[tuple[type, ...]] = ()  # events after which the poses are published at once
    next_state = 0.0  # simulated time of the next regular pose publication

    def __init__(self, settings) -> None:
        super().__init__(settings)
        # member -> request id -> its end (``_publish_end`` keeps every end that names its request)
        self.ended: dict[str, dict[int, SkillDone | SkillFailed]] = {}

    def serve_bodies(self, members) -> None:
        self.queued: list[tuple[SkillRequest, float]] = []  # accepted: start at the first tick after it
        self.serving: dict[str, SkillRequest] = {}  # member -> the request its latest skill serves
        self.estop = False
        for member in members:
            self.serve(self.keys.skill(member), self.on_skill)
        self.subscribe(self.keys.estop, self.on_estop)

    # ---- requests ----------------------------------------------------------------------------------------------
    def on_skill(self, env: Envelope) -> SkillReply:
        req = env.body
        if isinstance(req, SkillCancel):
            return self._cancel(env, req)
        if not isinstance(req, SkillRequest):
            return SkillReply(accepted=False, reason=f"a {env.kind} is neither a skill request nor a cancel")
        if self.estop:
            return SkillReply(accepted=False, id=req.id, reason="the emergency stop is engaged: no skill starts")
        reason = self.check(env, req)
        if reason:
            self.log.info("refused %s #%d of %s: %s", req.skill, req.id, req.member, reason)
            return SkillReply(accepted=False, id=req.id, reason=reason)
        self.queued.append((req, env.time))
        return SkillReply(accepted=True, id=req.id, expected_duration=self.expected(req))

    def _cancel(self, env: Envelope, c: SkillCancel) -> SkillReply:
        if env.sender != c.member:
            return SkillReply(accepted=False, id=c.id, reason=f"{env.sender!r} cannot cancel {c.member!r}'s skills")
        for q in self.queued:
            req = q[0]
            if req.member == c.member and req.id == c.id:  # not started: it ends here, as cancelled
                self.queued.remove(q)
                self._publish_end(SkillFailed(t=self.now, member=req.member, skill=req.skill, reason="cancelled",
                                              subtask=req.subtask, color=req.color, request=req.id))
                return SkillReply(accepted=True, id=c.id)
        running = self.world.running(c.member)
        if running is not None and running.request == c.id:
            self.world.cancel(c.member)  # its SkillFailed goes out with this tick's events
            return SkillReply(accepted=True, id=c.id)
        end = self.ended.get(c.member, {}).get(c.id)
        if end is not None:  # over already: say so again, the member may have missed it
            self.publish(self.keys.world_event, end)
            return SkillReply(accepted=False, id=c.id, reason=f"request {c.id} had ended ({end.kind})")
        return SkillReply(accepted=False, id=c.id, known=False, reason=f"no request {c.id} of {c.member} here")

    def start_due(self, tick: Tick) -> None:
        """Start what was accepted during an earlier tick (the same on every run), in member order."""
        if self.estop:
            return
        due = sorted((q for q in self.queued if q[1] < tick.time), key=lambda q: q[0].member)
        self.queued = [q for q in self.queued if q[1] >= tick.time]
        for req, _ in due:
            handle = self.start(req)
            if handle is not None:
                handle.request = req.id  # its end names the request it serves
                self.serving[req.member] = req

    # ---- the emergency stop --------------------------------------------------------------------------------------
    def on_estop(self, env: Envelope) -> None:
        if not isinstance(env.body, EmergencyStop) or env.body.engaged == self.estop:
            return
        self.estop = env.body.engaged
        self.world.emergency_stop(self.estop)
        self.log.warning("emergency stop %s by %s at t=%.2f%s", "engaged" if self.estop else "released", env.sender,
                         self.world.t, f": {env.body.reason}" if env.body.reason else "")

    # ---- each tick ------------------------------------------------------------------------------------------------
    def step_and_publish(self, tick: Tick) -> None:
        self.world.step(max(0.0, tick.time - self.world.t))
        moved = False
        for event in self.world.events():
            if isinstance(event, ZoneViolation):
                self.log.error("zone violation: %s (%s) in %s by %.3f m", event.member, event.part or event.other,
                               event.zone, event.depth)
            self._publish_end(event)
            moved |= isinstance(event, self.moves)
        if tick.time >= self.next_state or moved:
            self._publish_state()
            self.next_state = tick.time + self.params.state_every
        self._publish_view()

    def _publish_view(self) -> None:
        """The 3D view (``protocols.view``): the model when due, and the frames sampled during this tick."""
        model = self.world.view_model()
        if model is not None:
            self.publish(self.keys.view_model, model)
        frames = self.world.view_frames()
        if frames:
            self.publish(self.keys.view_frames, ViewFrames(frames=tuple(frames)))

    def _publish_end(self, event) -> None:
        """Publish a world event; a skill's end is also kept for cancels that come after it."""
        request = getattr(event, "request", None)
        if request is not None:
            kept = self.ended.setdefault(event.member, {})
            kept[request] = event
            if len(kept) > ENDED_KEPT:
                kept.pop(next(iter(kept)))
        self.publish(self.keys.world_event, event)

    # ---- the lab's own ---------------------------------------------------------------------------------------------
    def check(self, env: Envelope, req: SkillRequest) -> str:
        """Why this world refuses ``req`` ("" if it takes it)."""
        raise NotImplementedError

    def expected(self, req: SkillRequest) -> float:
        return 0.0

    def start(self, req: SkillRequest):
        """Start an accepted request's skill; its handle (None if it ended at once, its end published)."""
        raise NotImplementedError

    def _publish_state(self) -> None:
        raise NotImplementedError
