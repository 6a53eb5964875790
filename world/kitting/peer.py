"""The world peer: the kitting lab in SAPIEN physics as a member of the team.

It steps physics with the clock, serves the skill interface of the simulated bodies
(``skill/<member>``: the Fetch and the participant's avatar), and publishes every
physical fact (``world/event``) and the poses (``world/state``). A request is
answered at once (accepted, or why not); the skill starts at the next tick, so a
lockstep run does not depend on when the request arrived."""
from __future__ import annotations

import msgspec

from protocols.actions import COLORS
from protocols.messages import Envelope, Pose, SkillReply, SkillRequest, Tick, WorldEvent, WorldState
from protocols.peer import Peer

from . import events as E
from .lab import DEFAULT_SCENARIO, N_SPOTS, load_lab

SKILLS = {"robot": ("pick_and_place", "return_block", "navigate"), "human": ("place", "remove")}


class WorldSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    lab: str = str(DEFAULT_SCENARIO)  # the scenario file of the lab
    robot: str = "fetch"  # the member whose body is the simulated Fetch
    human: str = "participant"  # the member whose body is the avatar
    state_every: float = 1.0  # simulated seconds between pose publications


class WorldPeer(Peer):
    kind = "world"
    settings_type = WorldSettings

    def setup(self) -> None:
        from .kitting_world import KittingWorld  # SAPIEN is imported by the world peer only

        p = self.params
        self.world = KittingWorld(load_lab(p.lab), seed=self.settings.seed)
        self.bodies = {p.robot: "robot", p.human: "human"}
        self.members = {"robot": p.robot, "human": p.human}
        self.queued: list[tuple[str, SkillRequest, float]] = []  # accepted: start at the first tick after it
        self.running: dict[str, SkillRequest] = {}  # body -> the request its skill serves
        self.next_state = 0.0
        self.violations = 0
        for member in self.bodies:
            self.serve(self.keys.skill(member), self.on_skill)

    def on_skill(self, env: Envelope) -> SkillReply:
        req = env.body
        if not isinstance(req, SkillRequest):
            return SkillReply(accepted=False, reason=f"a {env.kind} is not a skill request")
        body = self.bodies.get(req.member)
        if body is None or env.sender != req.member:
            return SkillReply(accepted=False, reason=f"{env.sender!r} has no body here to move for {req.member!r}")
        if req.skill not in SKILLS[body]:
            return SkillReply(accepted=False, reason=f"the {body} has no skill {req.skill!r}; it has {', '.join(SKILLS[body])}")
        if req.skill != "navigate" and not (isinstance(req.subtask, int) and 1 <= req.subtask <= N_SPOTS):
            return SkillReply(accepted=False, reason=f"{req.skill} needs a spot 1..{N_SPOTS}, got {req.subtask!r}")
        if req.skill in ("pick_and_place", "place") and req.color not in COLORS:
            return SkillReply(accepted=False, reason=f"{req.skill} needs a color of {', '.join(COLORS)}, got {req.color!r}")
        if body in self.running or any(b == body for b, _, _ in self.queued):
            return SkillReply(accepted=False, reason=f"the {body} is busy with {self.running.get(body, req).skill}")
        self.queued.append((body, req, env.time))
        return SkillReply(accepted=True)

    def on_tick(self, tick: Tick) -> None:
        due = [q for q in self.queued if q[2] < tick.time]  # asked during an earlier tick: same on every run
        self.queued = [q for q in self.queued if q[2] >= tick.time]
        for body, req, _ in sorted(due, key=lambda q: q[0]):
            self._start(body, req)
        self.world.step(max(0.0, tick.time - self.world.t))
        moved = False
        for event in self.world.events():
            self._publish_event(event)
            moved |= isinstance(event, (E.BlockPlaced, E.BlockOnConveyor, E.BlockPicked))
        if tick.time >= self.next_state or moved:  # every block that moves is in a state soon after
            self._publish_state()
            self.next_state = tick.time + self.params.state_every

    def _start(self, body: str, req: SkillRequest) -> None:
        w = self.world
        start = {
            "pick_and_place": lambda: w.robot_pick_and_place(req.color, req.subtask),
            "return_block": lambda: w.robot_return(req.subtask),
            "navigate": lambda: w.navigate(req.target),
            "place": lambda: w.human_place(req.color, req.subtask),
            "remove": lambda: w.human_remove(req.subtask),
        }[req.skill]
        try:
            start()
        except (ValueError, KeyError) as e:  # a target the lab does not know
            self._emit("skill_failed", req.member, req.subtask, req.color, detail=str(e))
            return
        self.running[body] = req

    def _publish_event(self, ev) -> None:
        member = lambda role: self.members.get(role, role)  # noqa: E731
        if isinstance(ev, E.SkillResult):
            req = self.running.pop(ev.member, None)
            self._emit("skill_done" if ev.ok else "skill_failed", member(ev.member),
                       req.subtask if req else None, req.color if req else None,
                       detail=ev.reason or ev.skill, value=ev.duration)
        elif isinstance(ev, E.BlockPicked):
            self._emit("block_picked", member(ev.by), None, ev.color, ev.block, detail=ev.source)
        elif isinstance(ev, E.BlockPlaced):
            self._emit("block_placed", member(ev.by), ev.spot, ev.color, ev.block)
        elif isinstance(ev, E.BlockStored):
            self._emit("block_stored", member(ev.by), None, ev.color, ev.block, detail=ev.table)
        elif isinstance(ev, E.BlockOnConveyor):
            self._emit("block_on_conveyor", "", ev.from_spot, ev.color, ev.block)
        elif isinstance(ev, E.BlockDelivered):
            self._emit("block_delivered", "", None, ev.color, ev.block)
        elif isinstance(ev, E.LightChanged):
            self._emit("light_on" if ev.on else "light_off")
        elif isinstance(ev, E.ZoneViolation):
            self.violations += 1
            self.log.error("zone violation: %s %s in the %s by %.3f m", ev.member, ev.part, ev.zone, ev.depth)
            self._emit("zone_violation", member(ev.member), detail=f"{ev.part} in the {ev.zone}", value=ev.depth)

    def _emit(self, event: str, member: str = "", subtask=None, color=None, block=None, detail: str = "",
              value: float = 0.0) -> None:
        self.publish(self.keys.world_event, WorldEvent(event=event, member=member, subtask=subtask, color=color,
                                                       block=block, detail=detail, value=float(value)))

    def _publish_state(self) -> None:
        snap = self.world.poses()
        x, y, yaw = snap.robot_base
        poses = [Pose(self.members["robot"], x, y, 0.0, yaw), Pose(self.members["human"], *snap.avatar[:2], 0.0, snap.avatar[2])]
        for block in (snap.held_by_robot, snap.held_by_human):
            if block:
                bx, by, bz = snap.blocks[block][:3]
                poses.append(Pose(block, bx, by, bz))
        contents = self.world.spot_contents()
        spots = tuple(contents[i] for i in range(1, N_SPOTS + 1))
        self.publish(self.keys.world_state, WorldState(poses=tuple(poses), light=snap.light_on, spots=spots))

    def teardown(self) -> None:
        self.log.info("world: %.1f s simulated, %d zone violations", self.world.t, self.violations)
