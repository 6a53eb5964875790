"""The pilot lab in SAPIEN physics (004 section IV.A): a shelf of 14 part bins, two build benches, two youBots
(Kooka the fetcher, Burra the builder of kit 2) and the human builder's avatar.

``PilotWorld(lab, seed)`` builds the scene (CPU PhysX, collision shapes only) and runs skills over simulated time;
``step(dt)`` advances physics in fixed substeps (250 Hz) and every running skill (a generator, one ``next`` a
substep). Skills, one at a time per member:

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

Events (``protocols.events``): ``SkillDone`` / ``SkillFailed`` (subtask "fetch13" / "build13"), ``KitFetched``
(kit = the bin id), ``KitBuilt`` (kit = the bin id, station = the bench), ``StationEntered`` / ``StationLeft`` /
``ZoneViolation`` from ``world.pilot.monitor``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator

import numpy as np
import sapien

from protocols.events import KitBuilt, KitFetched, StationLeft, WorldEvent
from world.avatars import Avatar, Walk
from world.geometry import Pose2, pose7, yaw_quat
from world.grasping import hold, let_go, lift_path, offset_in
from world.motion import Segment
from world.physics import physics_scene
from world.pilot.lab import PilotLab, parse_subtask
from world.pilot.monitor import PilotMonitor
from world.pilot.motions import YouBotPlanner, phases_duration
from world.robots.youbot import YouBot
from world.skills import Running, RunsUntil, SkillError, SkillHandle

REST_TOL, PLACE_TOL = 0.01, 0.05


@dataclass
class Bin:
    id: int
    entity: object
    body: object
    state: str = "shelf"  # shelf | carried | dropped | used
    reserved_by: str | None = None

    @property
    def pose(self):
        return self.entity.pose


@dataclass
class Bot:
    name: str
    robot: object  # FetchRobot handle
    pad: object
    q: np.ndarray  # the commanded joint values
    held: Bin | None = None
    grip: object = None
    parked: bool = False


class PilotWorld(RunsUntil):
    RUN_DT = 0.5

    def __init__(self, lab: PilotLab, seed: int = 0, rate_hz: float = 250.0,
                 robots: tuple[str, str] | None = None, human: str | None = None):
        self.lab, self.seed = lab, seed
        self.rate = float(rate_hz)
        self.h = 1.0 / self.rate
        self._rng = np.random.default_rng(seed)
        self.robot_names = tuple(robots or lab.robot.names)
        self.human_name = human or lab.human.name
        if len({*self.robot_names, self.human_name}) != 3:
            raise ValueError(f"member names must be distinct, got {self.robot_names} and {self.human_name!r}")
        self._steps, self._t_goal = 0, 0.0
        self._events: list[WorldEvent] = []
        self._ids = 0
        self._runs: dict[str, Running] = {}
        self._shelf: str | None = None  # the member holding the shelf
        self._shelf_picked = False
        self.plan = YouBotPlanner(lab, rate=self.rate)
        self._build_scene()
        self.monitor = PilotMonitor(lab, self.robot_names, (self.human_name,), YouBot)

    # ---- the scene ---------------------------------------------------------------------------------------------
    def _build_scene(self) -> None:
        lab = self.lab
        self.scene, self.material = physics_scene(self.h)
        for name, c, s, height in lab.tables():
            b = self.scene.create_actor_builder()
            b.add_box_collision(half_size=[s[0] / 2, s[1] / 2, height / 2], material=self.material)
            b.set_physx_body_type("static")
            b.set_initial_pose(sapien.Pose([c[0], c[1], height / 2]))
            b.build(name)
        self.bins: dict[int, Bin] = {}
        half = [v / 2 for v in lab.bin.size]
        for k in lab.bins:
            x, y, z = lab.bin_home(k)
            jx, jy = self._rng.uniform(-0.002, 0.002, 2)  # the seed jitters where the bins lie
            b = self.scene.create_actor_builder()
            b.add_box_collision(half_size=half, material=self.material, density=lab.bin.density)
            b.set_physx_body_type("dynamic")
            b.set_initial_pose(sapien.Pose([x + jx, y + jy, z], yaw_quat(math.pi / 2 + float(self._rng.uniform(-0.02, 0.02)))))
            ent = b.build(f"bin{k}")
            self.bins[k] = Bin(k, ent, ent.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent))
        self.bots: dict[str, Bot] = {}
        for name, home in zip(self.robot_names, lab.robot.homes):
            r = YouBot.build(self.scene, name=name)
            q = self.plan.ready_q(Pose2(*home))
            r.set_qpos(q)
            self.bots[name] = Bot(name, r, r.links[YouBot.tcp_link], q)
        hp = lab.human
        self.avatar = Avatar(self.human_name, tuple(hp.start), hp.speed, heading=math.pi / 2)
        b = self.scene.create_actor_builder()
        b.add_capsule_collision(sapien.Pose([0, 0, hp.height / 2], [math.sqrt(0.5), 0, -math.sqrt(0.5), 0]),
                                radius=hp.radius, half_length=max(hp.height / 2 - hp.radius, 0.01))
        b.set_physx_body_type("kinematic")
        b.set_initial_pose(sapien.Pose([hp.start[0], hp.start[1], 0.0], yaw_quat(math.pi / 2)))
        self.avatar.body = b.build(f"avatar_{self.human_name}").find_component_by_type(
            sapien.physx.PhysxRigidDynamicComponent)
        self._carried: Bin | None = None  # the bin in the human's hands

    def members(self) -> tuple[str, ...]:
        return (*self.robot_names, self.human_name)

    def bin_state(self) -> dict[int, str]:
        return {k: b.state for k, b in self.bins.items()}

    def running(self, member: str) -> SkillHandle | None:
        run = self._runs.get(member)
        return run.handle if run else None

    # ---- time ----------------------------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self._steps * self.h

    def step(self, dt: float) -> None:
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        self._t_goal += dt
        for _ in range(int(math.floor((self._t_goal - self.t) * self.rate + 1e-6))):
            self._substep()

    def _substep(self) -> None:
        t_next = self.t + self.h
        for member in list(self._runs):
            run = self._runs[member]
            try:
                next(run.gen)
            except StopIteration:
                self._end(member, True)
            except SkillError as e:
                self._end(member, False, str(e))
        self.avatar.update(t_next)
        if self._carried is not None:
            self._carried.body.set_kinematic_target(self._hand_pose())
        self.scene.step()
        self._steps += 1
        events = self.monitor.step(self.t, self._link_poses, self._held_poses, {self.human_name: self.avatar.xy})
        for e in events:
            if isinstance(e, StationLeft) and e.station == "shelf" and e.member == self._shelf and self._shelf_picked:
                self._shelf = None  # the shelf is free once its holder has left its zone with the bin
        self._events.extend(events)

    def _link_poses(self) -> dict:
        return {n: {name: (l.entity_pose.p, l.entity_pose.q) for name, l, _ in b.robot.shaped_links()}
                for n, b in self.bots.items()}

    def _held_poses(self) -> dict:
        return {n: ((b.held.pose.p, b.held.pose.q) if b.held is not None else None) for n, b in self.bots.items()}

    def events(self) -> list[WorldEvent]:
        out, self._events = self._events, []
        return out

    def _end(self, member: str, ok: bool, reason: str = "") -> None:
        h = self._runs.pop(member).handle
        if self._shelf == member and not self._shelf_picked:
            self._shelf = None
        for b in self.bins.values():
            if b.reserved_by == member:
                b.reserved_by = None
        self._events.append(h.finish(self.t, ok, reason))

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
    def fetch(self, member: str, b: int, seconds: float | None = None) -> SkillHandle:
        gen = self._g_robot_fetch if member in self.bots else self._g_human_fetch
        return self._start(member, "fetch", b, seconds, gen)

    def build(self, member: str, b: int, seconds: float | None = None) -> SkillHandle:
        gen = self._g_robot_build if member in self.bots else self._g_human_build
        return self._start(member, "build", b, seconds, gen)

    def refusal(self, member: str, skill: str, b: int, seconds: float | None) -> str:
        """Why the world cannot start this skill now ("" when it can)."""
        if member not in self.members():
            return f"no member {member!r} in this world (members: {', '.join(self.members())})"
        if member in self._runs:
            r = self._runs[member].handle
            return f"{member} is busy with {r.subtask}"
        if b not in self.bins:
            return f"no bin {b!r} (bins {', '.join(map(str, self.bins))})"
        if seconds is not None and not (math.isfinite(seconds) and seconds >= 0):
            return f"seconds must be finite and >= 0, got {seconds!r}"
        bn = self.bins[b]
        if bn.reserved_by is not None:
            return f"bin {b} is being moved by {bn.reserved_by}"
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

    def _start(self, member, skill, b, seconds, gen_fn) -> SkillHandle:
        self._ids += 1
        h = SkillHandle(self._ids, skill, member, self.t, {"bin": int(b)}, subtask=f"{skill}{int(b)}",
                        requested_s=None if seconds is None else float(seconds))
        problem = self.refusal(member, skill, b, seconds)
        if problem:
            self._events.append(h.finish(self.t, False, problem))
            return h
        if member in self.bots and self.bots[member].parked:
            self.bots[member].parked = False
            self.monitor.active.add(member)
        self.bins[b].reserved_by = member
        h.expected_s = self.expected_seconds(member, h.subtask, seconds)
        self._runs[member] = Running(h, gen_fn(h, self.bins[b]))
        return h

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

    # ---- robots --------------------------------------------------------------------------------------------------
    def _follow(self, h: SkillHandle, bot: Bot, seg: Segment) -> Iterator:
        h.phase = seg.name
        for k in range(1, seg.steps + 1):
            bot.robot.set_targets(seg.q[k], seg.qd[k], seg.indices)
            h.elapsed_s = self.t - h.t_start
            yield
        if seg.indices:
            bot.robot.set_targets(seg.goal, np.zeros(len(seg.goal)), seg.indices)
        bot.q = np.array(seg.goal)
        if seg.action == "attach":
            self._attach(bot, h.args["bin"])
        elif seg.action == "release" and bot.held is not None:
            let_go(bot.grip)
            bot.held = bot.grip = None

    def _run(self, h, bot, segs) -> Iterator:
        for seg in segs:
            yield from self._follow(h, bot, seg)

    def _attach(self, bot: Bot, b: int) -> None:
        bn = self.bins[b]
        rel = offset_in(bot.pad, bn.entity)
        want = -(self.lab.bin.size[2] / 2 + self.lab.robot.grasp_clearance)
        miss = math.hypot(rel.p[0], rel.p[1], rel.p[2] - want)
        if miss > 0.02:
            raise SkillError(f"the pad missed bin {b} by {miss:.3f} m")
        bot.grip, bot.held = hold(self.scene, bot.pad, bn.entity, bn.body, rel), bn
        bn.state = "carried"

    def _g_shelf(self, h: SkillHandle) -> Iterator:
        h.phase = "wait_shelf"
        while self._shelf is not None and self._shelf != h.member:
            yield
        self._shelf, self._shelf_picked = h.member, False

    def _g_robot_fetch(self, h: SkillHandle, bn: Bin) -> Iterator:
        bot, plan, lab = self.bots[h.member], self.plan, self.lab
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

    def _g_robot_build(self, h: SkillHandle, bn: Bin) -> Iterator:
        bot, plan, kit = self.bots[h.member], self.plan, bn.id // 10
        yield from self._run(h, bot, plan.drive(bot.q, self.lab.robot_build_stand(kit), "to_bench"))
        yield from self._run(h, bot, plan.build_strokes(bot.q, kit))
        yield from self._set_aside(h, bn)

    # ---- the human ---------------------------------------------------------------------------------------------
    def _hand_pose(self) -> sapien.Pose:
        hp, av = self.lab.human, self.avatar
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

    def _g_hands(self, bn: Bin, end, seconds: float) -> Iterator:
        bn.body.set_kinematic(True)
        q = list(end.q)
        for p in lift_path(bn.pose.p, end.p, 0.05, max(1, int(round(seconds / self.h)))):
            bn.body.set_kinematic_target(sapien.Pose(list(p), q))
            yield

    def _g_human_fetch(self, h: SkillHandle, bn: Bin) -> Iterator:
        lab, hp = self.lab, self.lab.human
        extra = max(0.0, (h.requested_s or 0.0) - self._human_least("fetch", bn.id))
        yield from self._g_shelf(h)
        yield from self._g_walk(h, lab.human_shelf_stand(bn.id), "to_shelf")
        self.avatar.face(lab.bin_home(bn.id)[:2])
        h.phase = "inspect"
        yield from self._g_wait(lab.shelf.inspection_s + extra)
        h.phase = "take"
        yield from self._g_hands(bn, self._hand_pose(), hp.take_s)
        bn.state, self._carried, self._shelf_picked = "carried", bn, True
        kit = bn.id // 10
        yield from self._g_walk(h, lab.human_drop_stand(kit), "to_bench")
        place = lab.drop_place(bn.id)
        self.avatar.face(place[:2])
        self._carried = None
        h.phase = "put"
        yield from self._g_hands(bn, sapien.Pose(list(place), yaw_quat(math.pi / 2)), hp.put_s)
        self._dropped(h, bn, place, kinematic=True)

    def _g_human_build(self, h: SkillHandle, bn: Bin) -> Iterator:
        kit = bn.id // 10
        t0 = self.t
        yield from self._g_walk(h, self.lab.human_build_stand(kit), "to_bench")
        self.avatar.face(self.lab.bench(kit).center)
        h.phase = "build"
        yield from self._g_wait(max(1.0, float(h.requested_s or 0.0) - (self.t - t0) - 1.0))
        yield from self._set_aside(h, bn)

    # ---- bins ------------------------------------------------------------------------------------------------------
    def _dropped(self, h: SkillHandle, bn: Bin, place, kinematic: bool = False) -> None:
        p = bn.pose.p
        if not kinematic and (math.hypot(p[0] - place[0], p[1] - place[1]) > PLACE_TOL or abs(p[2] - place[2]) > REST_TOL):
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
