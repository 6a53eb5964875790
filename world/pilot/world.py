"""The pilot lab in SAPIEN physics (004 section IV.A): a shelf of 14 part bins, two build benches, two youBots
(Kooka the fetcher, Burra the builder of kit 2) and the human builder's avatar.

``PilotWorld(lab, seed)`` builds the scene (``world.dispatch.scene``: CPU PhysX, collision shapes only) and runs
skills over simulated time (``world.dispatch.world.DispatchWorld``: fixed substeps, 50 Hz, every running skill a
generator; ``cancel`` and the emergency stop as there). Skills, one at a time per member:

- ``fetch(member, bin)``: claim the shelf (004 eqs. 6-7: one member at the shelf's front at a time; a member that
  finds it claimed waits where it is), go there along the lab's route, inspect, take the bin (a youBot's pad holds it
  with a locked drive; a human carries it kinematically), bring it to its kit's bench drop, put it down. The shelf is
  free again once the holder has left its zone (the FCL monitor says so).
- ``build(member, bin, seconds)``: go to the bench's build stand; the bin must lie at the bench's drop; a youBot
  works its arm (``YouBotPlanner.build_strokes``), a human for ``seconds`` (at least the walk). At the end the
  emptied bin is set aside at the bench's inner end (moved kinematically, as by hand: a simplification).
- ``halt(member)``: a member whose process died (004: "we simulate a failure of Kooka"): its skill ends failed,
  a bin it held is put back on the shelf and its body is wheeled out of the way to the lab's parking place (both
  moved kinematically, as the experimenter would: a simplification); it may drive back when asked again.
- ``restore_from(recorded)``: a restarted world's lab as the recording has it (``world.dispatch.restore``): each
  bin fetched at its drop, each bin used set aside, the youBots and the human where they stood.

Events (``protocols.events``): ``SkillDone`` / ``SkillFailed`` (subtask "fetch13" / "build13"), ``KitFetched``
(kit = the bin id), ``KitBuilt`` (kit = the bin id, station = the bench), ``StationEntered`` / ``StationLeft`` /
``ZoneViolation`` from ``world.pilot.monitor``.
"""

from __future__ import annotations

import math
from typing import Iterator

import sapien

from protocols.events import KitBuilt, KitFetched, StationLeft, WorldEvent
from world.avatars import Walk
from world.dispatch.restore import Recorded
from world.dispatch.scene import Part, rests_at
from world.dispatch.world import Bot, DispatchWorld
from world.motion import RATE_HZ
from world.geometry import Pose2, pose7, yaw_quat
from world.grasping import let_go
from world.pilot.lab import PilotLab, parse_subtask
from world.pilot.monitor import MONITOR_HZ, PilotMonitor
from world.pilot.motions import YouBotPlanner, phases_duration
from world.robots.youbot import YouBot
from world.skills import SkillError, SkillHandle

Bin = Part  # a part bin (state: shelf | carried | dropped | used)


class PilotWorld(DispatchWorld):
    PART = "bin"

    VIEW_LAB = "pilot"

    def __init__(self, lab: PilotLab, seed: int = 0, rate_hz: float = RATE_HZ,
                 robots: tuple[str, str] | None = None, human: str | None = None):
        super().__init__(lab, seed, rate_hz)
        self.robot_names = tuple(robots or lab.robot.names)
        self.human_name = human or lab.human.name
        if len({*self.robot_names, self.human_name}) != 3:
            raise ValueError(f"member names must be distinct, got {self.robot_names} and {self.human_name!r}")
        self._shelf: str | None = None  # the member holding the shelf
        self._shelf_picked = False
        self.plan = YouBotPlanner(lab, rate=self.rate)
        self._build_scene()
        self.monitor = PilotMonitor(lab, self.robot_names, (self.human_name,), YouBot,
                                    every=max(1, round(self.rate / MONITOR_HZ)))

    # ---- the scene ---------------------------------------------------------------------------------------------
    def _build_scene(self) -> None:
        lab = self.lab
        self._new_scene()
        self.bins: dict[int, Bin] = self.parts
        for k in lab.bins:
            ent, body = self._add_part(f"bin{k}", lab.bin_home(k), math.pi / 2)
            self.bins[k] = Bin(k, ent, body, "shelf")
        for name, home in zip(self.robot_names, lab.robot.homes):
            r = YouBot.build(self.scene, name=name)
            q = self.plan.ready_q(Pose2(*home))
            r.set_qpos(q)
            self.bots[name] = Bot(name, r, r.links[YouBot.tcp_link], q)
        self.avatars[self.human_name] = self._add_avatar(self.human_name, lab.human.start, math.pi / 2)

    @property
    def avatar(self):
        return self.avatars[self.human_name]

    def bin_state(self) -> dict[int, str]:
        return {k: b.state for k, b in self.bins.items()}

    # ---- each substep (``DispatchWorld._substep``) -------------------------------------------------------------
    def _watch(self) -> list[WorldEvent]:
        return self.monitor.step(self.t, self._all_link_poses, self._held_poses, {self.human_name: self.avatar.xy})

    def _heard(self, e: WorldEvent) -> None:
        if isinstance(e, StationLeft) and e.station == "shelf" and e.member == self._shelf and self._shelf_picked:
            self._shelf = None  # the shelf is free once its holder has left its zone with the bin

    def _all_link_poses(self) -> dict:
        return {n: self._link_poses(b) for n, b in self.bots.items()}

    def _held_poses(self) -> dict:
        return {n: ((b.held.pose.p, b.held.pose.q) if b.held is not None else None) for n, b in self.bots.items()}

    def _free(self, member: str) -> None:
        if self._shelf == member and not self._shelf_picked:
            self._shelf = None

    # ---- expected durations --------------------------------------------------------------------------------------
    def expected_seconds(self, member: str, subtask: str, seconds: float | None) -> float:
        kind, kit, step = parse_subtask(subtask)
        b = 10 * kit + step
        if member in self.bots:
            q = self.bots[member].q
            phases = self.plan.fetch(q, b, self._home(member)) if kind == "fetch" else self.plan.build(q, kit)
            return phases_duration(phases)
        least = self._human_least(kind, b)
        return least if seconds is None else max(float(seconds), least)

    def _human_least(self, kind: str, b: int) -> float:
        lab, hp = self.lab, self.lab.human
        kit = b // 10
        if kind == "fetch":
            pts = [self.avatar.xy, *lab.route(self.avatar.xy, lab.human_shelf_stand(b))]
            pts += lab.route(pts[-1], lab.human_drop_stand(kit))
            walk = sum(math.dist(p, q) for p, q in zip(pts, pts[1:]))
            return walk / hp.speed + hp.take_s + hp.put_s + lab.shelf.inspection_s
        pts = [self.avatar.xy, *lab.route(self.avatar.xy, lab.human_build_stand(kit))]
        return sum(math.dist(p, q) for p, q in zip(pts, pts[1:])) / hp.speed + 1.0

    # ---- skills (public) -----------------------------------------------------------------------------------------
    def fetch(self, member: str, b: int, seconds: float | None = None, request: int | None = None) -> SkillHandle:
        gen = self._g_robot_fetch if member in self.bots else self._g_human_fetch
        return self._start(member, "fetch", b, seconds, gen, request)

    def build(self, member: str, b: int, seconds: float | None = None, request: int | None = None) -> SkillHandle:
        gen = self._g_robot_build if member in self.bots else self._g_human_build
        return self._start(member, "build", b, seconds, gen, request)

    def lab_refusal(self, member: str, skill: str, bn: Bin, seconds: float | None) -> str:
        """004's rules: a bin is fetched from the shelf to a free drop place, built once it lies there."""
        b = bn.id
        if skill == "fetch" and bn.state != "shelf":
            return f"bin {b} is not on the shelf (it is {bn.state})"
        if skill == "fetch" and self._drop_taken(b):
            return f"the drop place of bin {b} at bench{b // 10} still holds bin {b - 2}"
        if skill == "build" and bn.state != "dropped":
            return f"bin {b} is not at bench{b // 10} (it is {bn.state}): build{b} needs fetch{b} first"
        if skill == "build" and member == self.human_name and seconds is None:
            return "a human's build needs seconds (how long the member means to take)"
        return ""

    def _drop_taken(self, b: int) -> bool:
        return any(o.state == "dropped" and o.id // 10 == b // 10 and o.id % 2 == b % 2 for o in self.bins.values())

    def _starting(self, h: SkillHandle, seconds) -> None:
        bot = self.bots.get(h.member)
        if bot is not None and bot.parked:
            bot.parked = False
            self.monitor.active.add(h.member)
        super()._starting(h, seconds)
        h.expected_s = self.expected_seconds(h.member, h.subtask, seconds)

    def halt(self, member: str, why: str) -> None:
        """The member's process died: stop its body (see the module doc)."""
        if member in self._runs:
            self._end(member, False, why)
        if self._shelf == member:
            self._shelf = None
        bot = self.bots.get(member)
        if bot is None:
            return
        if bot.held is not None:  # the experimenter puts the bin back on the shelf
            bn = bot.held
            let_go(bot.grip)
            bot.held = bot.grip = None
            bn.body.set_kinematic(True)
            bn.body.set_kinematic_target(sapien.Pose(list(self.lab.bin_home(bn.id)), yaw_quat(math.pi / 2)))
            bn.entity.set_pose(sapien.Pose(list(self.lab.bin_home(bn.id)), yaw_quat(math.pi / 2)))
            bn.state, bn.reserved_by = "shelf", None
        park = self.lab.parking[self.robot_names.index(member)]
        bot.q = self.plan.ready_q(Pose2(*park))
        bot.robot.set_qpos(bot.q)
        bot.parked = True
        self.monitor.active.discard(member)

    def restore_from(self, rec: Recorded) -> None:
        """Rebuild the lab a recording gives (see the module doc): the clock at its last tick; each bin fetched at
        its drop, each bin built set aside at its bench's inner end; the youBots and the human where they stood. A
        bin in hand when the world died lies on the shelf (a departure)."""
        for k, (state, _by, _station) in rec.parts.items():
            bn = self.bins.get(k)
            if bn is None:
                continue
            used = state == "built"
            pose = sapien.Pose(list(self.lab.empties_place(k) if used else self.lab.drop_place(k)),
                               yaw_quat(0.0 if used else math.pi / 2))
            if used:  # set aside by hand: kinematic, as ``_set_aside`` leaves it
                bn.body.set_kinematic(True)
                bn.body.set_kinematic_target(pose)
            bn.entity.set_pose(pose)
            if not used:
                bn.body.set_linear_velocity([0.0, 0.0, 0.0])
                bn.body.set_angular_velocity([0.0, 0.0, 0.0])
            bn.state, bn.reserved_by = "used" if used else "dropped", None
        for name, (x, y, yaw) in rec.bodies.items():
            bot = self.bots.get(name)
            if bot is not None:
                bot.q = self.plan.ready_q(Pose2(x, y, yaw))
                bot.robot.set_qpos(bot.q)
            elif name == self.human_name:
                av = self.avatar
                av.xy, av.heading, av.walk = (x, y), yaw, None
                av.body.set_kinematic_target(sapien.Pose([x, y, 0.0], yaw_quat(yaw)))
        self._steps = int(round(rec.t * self.rate))
        self._t_goal = self.t

    # ---- robots --------------------------------------------------------------------------------------------------
    def _g_shelf(self, h: SkillHandle) -> Iterator:
        h.phase = "wait_shelf"
        while self._shelf is not None and self._shelf != h.member:
            yield
        self._shelf, self._shelf_picked = h.member, False

    def _g_robot_fetch(self, h: SkillHandle, b: int) -> Iterator:
        bot, plan, lab, bn = self.bots[h.member], self.plan, self.lab, self.bins[b]
        yield from self._g_shelf(h)
        yield from self._run(h, bot, plan.drive(bot.q, lab.robot_shelf_stand(bn.id), "to_shelf"))
        yield from self._follow(h, bot, plan.hold(bot.q, lab.shelf.inspection_s, "inspect"))
        p = bn.pose.p
        yield from self._run(h, bot, plan.pick(bot.q, (float(p[0]), float(p[1]), float(p[2]))))
        if bot.held is not bn:
            raise SkillError(f"did not hold bin {bn.id} after the grasp")
        self._shelf_picked = True
        yield from self._run(h, bot, plan.drive(bot.q, lab.robot_drop_stand(bn.id // 10, bn.id), "to_bench"))
        place = lab.drop_place(bn.id)
        yield from self._run(h, bot, plan.place(bot.q, place))
        self._dropped(h, bn, place)
        yield from self._run(h, bot, plan.drive(bot.q, self._home(h.member), "home"))

    def _home(self, member: str) -> Pose2:
        return self.lab.robot_home(self.robot_names.index(member))

    def _g_robot_build(self, h: SkillHandle, b: int) -> Iterator:
        bot, plan, kit, bn = self.bots[h.member], self.plan, b // 10, self.bins[b]
        yield from self._run(h, bot, plan.drive(bot.q, self.lab.robot_build_stand(kit), "to_bench"))
        yield from self._run(h, bot, plan.build_strokes(bot.q, kit))
        yield from self._set_aside(h, bn)

    # ---- the human ---------------------------------------------------------------------------------------------
    def _hand_pose(self, av) -> sapien.Pose:
        hp = self.lab.human
        r = hp.radius + 0.15
        return sapien.Pose([av.xy[0] + r * math.cos(av.heading), av.xy[1] + r * math.sin(av.heading),
                            hp.carry_height], yaw_quat(av.heading))

    def _g_walk(self, h: SkillHandle, goal, phase: str) -> Iterator:
        av = self.avatar
        pts = [av.xy, *self.lab.route(av.xy, goal)]
        if len(pts) < 2:
            return
        w = Walk(pts, self.t, av.speed)
        av.walk = w
        h.phase = phase
        while av.walk is w:
            h.elapsed_s = self.t - h.t_start
            yield

    def _g_wait(self, seconds: float) -> Iterator:
        end = self.t + seconds
        while self.t < end - 1e-9:
            yield

    def _g_human_fetch(self, h: SkillHandle, b: int) -> Iterator:
        lab, hp, bn = self.lab, self.lab.human, self.bins[b]
        extra = max(0.0, (h.requested_s or 0.0) - self._human_least("fetch", bn.id))
        yield from self._g_shelf(h)
        yield from self._g_walk(h, lab.human_shelf_stand(bn.id), "to_shelf")
        self.avatar.face(lab.bin_home(bn.id)[:2])
        h.phase = "inspect"
        yield from self._g_wait(lab.shelf.inspection_s + extra)
        h.phase = "take"
        yield from self._g_hands(bn, self._hand_pose(self.avatar), hp.take_s)
        bn.state, self.avatar.carrying, self._shelf_picked = "carried", bn, True
        kit = bn.id // 10
        yield from self._g_walk(h, lab.human_drop_stand(kit), "to_bench")
        place = lab.drop_place(bn.id)
        self.avatar.face(place[:2])
        self.avatar.carrying = None
        h.phase = "put"
        yield from self._g_hands(bn, sapien.Pose(list(place), yaw_quat(math.pi / 2)), hp.put_s)
        self._dropped(h, bn, place, kinematic=True)

    def _g_human_build(self, h: SkillHandle, b: int) -> Iterator:
        kit, bn = b // 10, self.bins[b]
        t0 = self.t
        yield from self._g_walk(h, self.lab.human_build_stand(kit), "to_bench")
        self.avatar.face(self.lab.bench(kit).center)
        h.phase = "build"
        yield from self._g_wait(max(1.0, float(h.requested_s or 0.0) - (self.t - t0) - 1.0))
        yield from self._set_aside(h, bn)

    # ---- bins ------------------------------------------------------------------------------------------------------
    def _dropped(self, h: SkillHandle, bn: Bin, place, kinematic: bool = False) -> None:
        p = bn.pose.p
        if not kinematic and not rests_at(bn, place):
            raise SkillError(f"bin {bn.id} came to rest at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}), not at its drop "
                             f"({place[0]:.3f}, {place[1]:.3f}, {place[2]:.3f})")
        bn.state, bn.reserved_by = "dropped", None
        self._events.append(KitFetched(t=self.t, member=h.member, kit=bn.id))

    def _set_aside(self, h: SkillHandle, bn: Bin) -> Iterator:
        h.phase = "set_aside"
        yield from self._g_hands(bn, sapien.Pose(list(self.lab.empties_place(bn.id)), yaw_quat(0.0)), 1.0)
        bn.state, bn.reserved_by = "used", None
        self._events.append(KitBuilt(t=self.t, member=h.member, kit=bn.id, station=self.lab.bench(bn.id // 10).name))

    # ---- poses -----------------------------------------------------------------------------------------------------
    def poses(self) -> dict:
        return {"robots": {n: [float(v) for v in b.robot.qpos()[:3]] for n, b in self.bots.items()},
                "human": [float(self.avatar.xy[0]), float(self.avatar.xy[1]), float(self.avatar.heading)],
                "bins": {k: pose7(b.pose) for k, b in self.bins.items()}}

    def published_poses(self):
        snap = self.poses()
        bodies = [(n, x, y, yaw) for n, (x, y, yaw) in snap["robots"].items()]
        bodies.append((self.human_name, *snap["human"]))
        return bodies, snap["bins"]
