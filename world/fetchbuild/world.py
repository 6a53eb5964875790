"""The fetch/build lab in SAPIEN physics: the PR2, two human avatars, eight part kits, the stations.

``FetchBuildWorld(lab, seed)`` builds the scene (CPU PhysX, collision shapes only, no rendering) and runs skills
over simulated time; ``step(dt)`` advances physics in fixed substeps (250 Hz by default) and every running skill
(generators, one ``next`` a substep, as in ``world.kitting_world``).

Skills, one at a time per member:
- ``fetch(member, kit, seconds=None)``: go to the kit's fetching station, inspect, take the kit, carry it to its
  build-area slot, put it down. The PR2 tracks the Ruckig segments of ``world.pr2.PR2Planner`` (its duration is
  its motions plus the station's inspection time) and holds the kit with a locked drive; a human walks at the
  lab's speed, spends the rest of ``seconds`` at the station, and carries the kit as a kinematic body.
- ``build(member, kit, seconds)``: humans only: walk to the kit's slot, take it, carry it to a free build
  station (the member's own first), put it down, build for the rest of ``seconds``.
A human who is given fewer ``seconds`` than walking and handling need takes what they need; the result says so.

Stations: one member at a station at a time (003 eq. 10). A member heading for a fetching station claims it; one
that finds it claimed waits at the station's queue point until the holder has left the station's zone.
``StationMonitor`` checks with FCL, by conservative advancement (exact at every step where a change is
possible), that no two bodies are in one station's zone and that members keep their separation distances.

``events()`` returns and clears the facts below in time order; ``poses()`` is a snapshot for publishing;
``kit_state()`` maps each kit to at_station | carried | fetched | building | built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterator, Union

import fcl
import msgspec
import numpy as np
import sapien

from world.avatar import Walk
from world.fetch import ROBOT_COLLISION_BIT, FetchRobot
from world.fetchbuild_durations import human_route, path_length, plan_walk, segment_clear
from world.fetchbuild_lab import FetchBuildLab, load_fetchbuild_lab
from world.lab import Pose2
from world.motion import Segment
from world.pr2 import PR2, PR2Planner, phases_duration
from world.skills import RunsUntil, SkillFailed
from world.zones import _geometry, _qmul, _qrot, box_object

REST_TOL = 0.01  # m: a kit rests on a surface when its centre is this close to surface + half height
SLOT_TOL = 0.05  # m: a kit lies on its slot / place when its centre is this close to it
APPROACH_M = 0.7  # a human may come in to a standing point from this far behind it, past members beside it
GIVE_WAY_DT = 0.1  # s between a walker's looks ahead for other people
GIVE_WAY_LOOKAHEAD = 1.0  # s it looks ahead
GIVE_WAY_MAX = 10.0  # s a walk may wait for others in all
KIT_STATES = ("at_station", "carried", "fetched", "building", "built")


# ---- events ------------------------------------------------------------------------------------------------------
class SkillResult(msgspec.Struct, frozen=True, tag="skill_result"):
    """How a skill ended. ``duration`` is what it took; ``requested_s`` what the member asked for (None: the
    robot, or a fetch without ``seconds``); ``note`` says why they differ, when they do."""

    t: float
    member: str
    skill: str
    kit: int
    ok: bool
    reason: str
    t_start: float
    duration: float
    requested_s: float | None = None
    note: str = ""


class StationEntered(msgspec.Struct, frozen=True, tag="station_entered"):
    t: float
    member: str
    station: str


class StationLeft(msgspec.Struct, frozen=True, tag="station_left"):
    t: float
    member: str
    station: str


class StationQueued(msgspec.Struct, frozen=True, tag="station_queued"):
    """A member found the station taken and waits at its queue point (the planner should not let it happen)."""

    t: float
    member: str
    station: str
    holder: str


class KitFetched(msgspec.Struct, frozen=True, tag="kit_fetched"):
    t: float
    kit: int
    by: str


class KitBuilt(msgspec.Struct, frozen=True, tag="kit_built"):
    t: float
    kit: int
    by: str
    station: str


class ZoneViolation(msgspec.Struct, frozen=True, tag="zone_violation"):
    """Two members in one station's zone (``zone`` = the station), or closer than their separation distance
    (``zone`` = "separation"). ``depth`` (m, > 0): how far inside / how much too close."""

    t: float
    member: str
    other: str
    zone: str
    depth: float


FetchBuildEvent = Union[SkillResult, StationEntered, StationLeft, StationQueued, KitFetched, KitBuilt, ZoneViolation]


class FetchBuildPoses(msgspec.Struct, frozen=True):
    """A snapshot for publishing. Kit poses are [x, y, z, qw, qx, qy, qz]."""

    t: float
    robot_qpos: list[float]
    robot_base: list[float]  # x, y, yaw
    humans: dict[str, list[float]]  # name -> x, y, heading
    kits: dict[int, list[float]]
    held: dict[str, int]  # member -> the kit it carries


# ---- separation zones ------------------------------------------------------------------------------------------------
class StationMonitor:
    """FCL checks every physics step: who is in which station's zone, no two members in one zone, and the
    members' separation distances (the PR2's link shapes and a held kit; the humans' capsules).

    Conservative advancement: after an exact signed-distance query a body's zone membership cannot change
    before it has moved |d| (the distance to the nearest zone boundary, or the penetration depth inside one), and
    no point of it moves faster than its speed bound, so the next query is due only then; likewise for pairs."""

    def __init__(self, lab: FetchBuildLab, robot: str, humans: tuple[str, ...], spec=PR2):
        self.zones = {name: box_object(lo, hi) for name, (lo, hi) in lab.zones().items()}
        self.robot, self.humans = robot, tuple(humans)
        self.members = (robot, *self.humans)
        self._shapes = []  # (link name, fcl object, local pos, local quat)
        for link in spec.links:
            for s in link.shapes:
                geom, q = _geometry(s)
                self._shapes.append((link.name, fcl.CollisionObject(geom, fcl.Transform()), s.pos, q))
        self._kit = fcl.CollisionObject(fcl.Box(*lab.kit.size), fcl.Transform())
        h = lab.human
        self._half_h = h.height / 2
        self._capsules = {m: fcl.CollisionObject(fcl.Capsule(h.radius, max(h.height - 2 * h.radius, 0.0)), fcl.Transform())
                          for m in self.humans}
        self.speed = {robot: spec.max_point_speed(max(lab.kit.size[:2]))}
        self.speed.update({m: h.speed * 1.05 for m in self.humans})  # straight legs at constant speed
        self.sep = {}
        for i, a in enumerate(self.members):
            for b in self.members[i + 1:]:
                self.sep[(a, b)] = lab.separation.robot_human if robot in (a, b) else lab.separation.human_human
        self.inside: dict[str, set[str]] = {m: set() for m in self.members}
        self._due = {m: 0.0 for m in self.members}
        self._pair_due = {p: 0.0 for p in self.sep}
        self._reported: set = set()  # violations being reported: (zone, a, b) or ("separation", a, b)
        self.checks = 0
        self.min_distance = {p: math.inf for p in self.sep}
        self.violations = 0

    @staticmethod
    def _signed(a, b) -> float:
        return float(fcl.distance(a, b, fcl.DistanceRequest(enable_signed_distance=True), fcl.DistanceResult()))

    def _robot_objects(self, link_poses, held_pose):
        out = []
        for name, obj, lp, lq in self._shapes:
            p, q = link_poses[name]
            wp = _qrot(q, lp)
            obj.setTransform(fcl.Transform(_qmul(q, lq), (p[0] + wp[0], p[1] + wp[1], p[2] + wp[2])))
            out.append(obj)
        if held_pose is not None:
            p, q = held_pose
            self._kit.setTransform(fcl.Transform(tuple(map(float, q)), tuple(map(float, p))))
            out.append(self._kit)
        return out

    def step(self, t: float, robot_poses: Callable, held_pose: Callable, human_xy: dict) -> list:
        """Check at sim time ``t``. ``robot_poses()`` gives link name -> (p, q wxyz), ``held_pose()`` the held
        kit's (p, q) or None; both are only called when a query is due."""
        out: list = []
        cache: dict = {}

        def objects(m):
            if m not in cache:
                if m == self.robot:
                    cache[m] = self._robot_objects(robot_poses(), held_pose())
                else:
                    x, y = human_xy[m]
                    c = self._capsules[m]
                    c.setTransform(fcl.Transform((float(x), float(y), self._half_h)))
                    cache[m] = [c]
            return cache[m]

        changed = False
        for m in self.members:
            if t < self._due[m]:
                continue
            self.checks += 1
            objs = objects(m)
            nearest = math.inf
            now = set()
            for name, zone in self.zones.items():
                d = min(self._signed(o, zone) for o in objs)
                nearest = min(nearest, abs(d))
                if d < 0:
                    now.add(name)
            for z in sorted(now - self.inside[m]):
                out.append(StationEntered(t, m, z))
            for z in sorted(self.inside[m] - now):
                out.append(StationLeft(t, m, z))
            changed |= now != self.inside[m]
            self.inside[m] = now
            self._due[m] = t + nearest / self.speed[m]
        if changed:
            out += self._zone_violations(t, objects)
        for (a, b), sep in self.sep.items():
            if t < self._pair_due[(a, b)]:
                continue
            self.checks += 1
            d = min(self._signed(oa, ob) for oa in objects(a) for ob in objects(b))
            self.min_distance[(a, b)] = min(self.min_distance[(a, b)], d)
            key = ("separation", a, b)
            if d < sep and key not in self._reported:
                self._reported.add(key)
                out.append(ZoneViolation(t, a, b, "separation", sep - d))
            elif d >= sep:
                self._reported.discard(key)
            self._pair_due[(a, b)] = t + abs(d - sep) / (self.speed[a] + self.speed[b])
        self.violations += sum(isinstance(e, ZoneViolation) for e in out)
        return out

    def _zone_violations(self, t: float, objects) -> list:
        out = []
        for z, zone in self.zones.items():
            occ = [m for m in self.members if z in self.inside[m]]
            for i, a in enumerate(occ):
                for b in occ[i + 1:]:
                    if (z, a, b) not in self._reported:
                        self._reported.add((z, a, b))
                        depth = min(-min(self._signed(o, zone) for o in objects(m)) for m in (a, b))
                        out.append(ZoneViolation(t, b, a, z, depth))
        self._reported = {k for k in self._reported
                          if k[0] == "separation" or (k[0] in self.inside[k[1]] and k[0] in self.inside[k[2]])}
        return out


# ---- bodies --------------------------------------------------------------------------------------------------------
@dataclass
class Kit:
    id: int
    entity: object
    body: object
    state: str = "at_station"
    reserved_by: str | None = None  # the member whose skill is about to move it
    moving: bool = False  # hands are moving it (take / put), not the walk
    by: str = ""  # who fetched / built it
    station: str = ""  # where it was built

    @property
    def pose(self):
        return self.entity.pose


@dataclass
class Avatar:
    """A human's body: a kinematic capsule walking straight legs at the lab's speed (``world.avatar.Walk``)."""

    name: str
    xy: tuple[float, float]
    speed: float
    heading: float = 0.0
    walk: Walk | None = None
    body: object = None
    carrying: Kit | None = None
    waited_total: float = 0.0  # s spent giving way to others on the current walk
    waiting: bool = False  # giving way now: others walk round

    def update(self, t: float) -> None:
        if self.walk is None:
            return
        self.xy, heading = self.walk.at(t)
        if heading is not None:
            self.heading = heading
        if t >= self.walk.t0 + self.walk.duration - 1e-9:
            self.xy = self.walk.goal
            self.walk = None
        self.body.set_kinematic_target(sapien.Pose([self.xy[0], self.xy[1], 0.0], _yaw_quat(self.heading)))

    def face(self, xy) -> None:
        if math.dist(xy, self.xy) > 1e-9:
            self.heading = math.atan2(xy[1] - self.xy[1], xy[0] - self.xy[0])


@dataclass
class SkillHandle:
    id: int
    member: str
    skill: str
    kit: int
    t_start: float
    requested_s: float | None
    expected_s: float = 0.0
    phase: str = "starting"
    note: str = ""
    result: SkillResult | None = None

    @property
    def done(self) -> bool:
        return self.result is not None

    @property
    def ok(self) -> bool:
        return self.result is not None and self.result.ok


@dataclass
class _Running:
    handle: SkillHandle
    gen: Iterator


def _yaw_quat(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def _pose7(p) -> list[float]:
    return [float(v) for v in (*p.p, *p.q)]


# ---- the world ----------------------------------------------------------------------------------------------------
class FetchBuildWorld(RunsUntil):
    """The lab in physics with its skills. ``robot`` / ``humans`` rename the lab's members (same order)."""

    RUN_DT = 0.5

    def __init__(self, lab: FetchBuildLab | None = None, seed: int = 0, rate_hz: float = 250.0,
                 robot: str | None = None, humans: tuple[str, ...] | None = None):
        self.lab = lab if lab is not None else load_fetchbuild_lab()
        self.seed = seed
        self.rate = float(rate_hz)
        self.h = 1.0 / self.rate
        self._rng = np.random.default_rng(seed)
        self.robot_name = robot or self.lab.robot.name
        names = tuple(humans) if humans is not None else tuple(h.name for h in self.lab.humans)
        if len(names) != len(self.lab.humans):
            raise ValueError(f"the lab has {len(self.lab.humans)} humans, got names {names}")
        self.human_names = names
        self._spec = {n: h for n, h in zip(names, self.lab.humans)}  # member -> its HumanSpec in the lab
        if len({self.robot_name, *names}) != 1 + len(names):
            raise ValueError(f"member names must be distinct, got {self.robot_name!r} and {names}")
        self._steps = 0
        self._t_goal = 0.0
        self._events: list = []
        self._skill_ids = 0
        self._runs: dict[str, _Running] = {}
        self._give_way_at = 0.0  # when the walkers next look ahead for each other
        self._claims: dict[str, str] = {}  # station -> the member holding it
        self._entered: set[tuple[str, str]] = set()  # (station, member) the holder has been inside
        self._queues: dict[str, list[str]] = {}
        self._home_station = {n: self._spec[n].build_station for n in names}
        self.planner = PR2Planner(self.lab, rate=self.rate)
        self._build_scene()
        self.monitor = StationMonitor(self.lab, self.robot_name, names)

    # ---- scene ---------------------------------------------------------------------------------------------------
    def _build_scene(self) -> None:
        lab = self.lab
        self.scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
        self.scene.set_timestep(self.h)
        self.material = self.scene.create_physical_material(0.8, 0.6, 0.0)
        self.scene.add_ground(0, render=False, material=self.material)
        for name, c, s, height in lab.tables():
            b = self.scene.create_actor_builder()
            b.add_box_collision(half_size=[s[0] / 2, s[1] / 2, height / 2], material=self.material)
            b.set_physx_body_type("static")
            b.set_initial_pose(sapien.Pose([c[0], c[1], height / 2]))
            b.build(name)
        self.kits: dict[int, Kit] = {}
        half = [v / 2 for v in lab.kit.size]
        for k in lab.kits:
            pre = k in lab.prefetched
            x, y, z = lab.slot_center(k) if pre else lab.kit_home(k)
            yaw = lab.build_area.robot_yaw if pre else lab.station_of(k).front_yaw
            jx, jy = self._rng.uniform(-0.002, 0.002, 2)  # the seed jitters where the kits lie
            yaw += float(self._rng.uniform(-0.02, 0.02))
            b = self.scene.create_actor_builder()
            b.add_box_collision(half_size=half, material=self.material, density=lab.kit.density)
            b.set_physx_body_type("dynamic")
            b.set_initial_pose(sapien.Pose([x + jx, y + jy, z], _yaw_quat(yaw)))
            ent = b.build(f"kit{k}")
            body = ent.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
            self.kits[k] = Kit(k, ent, body, "fetched" if pre else "at_station", by="prefetched" if pre else "")
        self.robot: FetchRobot = PR2.build(self.scene, name="pr2")
        self._q_cmd = self.planner.ready_q(lab.robot.home_pose())
        self.robot.set_qpos(self._q_cmd)
        self._pad = self.robot.links[PR2.tcp_link]
        self._held: Kit | None = None
        self._driving = False  # the PR2's base is following a segment
        self._drive = None
        self.avatars: dict[str, Avatar] = {}
        hp = lab.human
        for name in self.human_names:
            spec = self._spec[name]
            home = lab.build_station(spec.build_station)
            av = Avatar(name, tuple(spec.start), hp.speed, heading=home.front_yaw)
            b = self.scene.create_actor_builder()
            b.add_capsule_collision(sapien.Pose([0, 0, hp.height / 2], [math.sqrt(0.5), 0, -math.sqrt(0.5), 0]),
                                    radius=hp.radius, half_length=max(hp.height / 2 - hp.radius, 0.01))
            b.set_physx_body_type("kinematic")
            b.set_initial_pose(sapien.Pose([av.xy[0], av.xy[1], 0.0], _yaw_quat(av.heading)))
            ent = b.build(f"avatar_{name}")
            av.body = ent.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
            self.avatars[name] = av

    # ---- time ----------------------------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self._steps * self.h

    def step(self, dt: float) -> None:
        """Advance by ``dt`` seconds (in whole substeps; remainders carry over)."""
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        self._t_goal += dt
        for _ in range(int(math.floor((self._t_goal - self.t) * self.rate + 1e-6))):
            self._substep()

    def _substep(self) -> None:
        t_next = self.t + self.h
        for member in list(self._runs):
            self._tick(member)
        self._give_way(t_next)
        for av in self.avatars.values():
            av.update(t_next)
            if av.carrying is not None and not av.carrying.moving:
                av.carrying.body.set_kinematic_target(self._hand_pose(av))
        self.scene.step()
        self._steps += 1
        held = self._held
        events = self.monitor.step(
            self.t, self._robot_link_poses,
            (lambda: (held.pose.p, held.pose.q)) if held is not None else (lambda: None),
            {n: av.xy for n, av in self.avatars.items()})
        for e in events:
            if isinstance(e, StationEntered) and self._claims.get(e.station) == e.member:
                self._entered.add((e.station, e.member))
            elif isinstance(e, StationLeft) and (e.station, e.member) in self._entered \
                    and e.station not in self._build_station_names():
                self._release(e.station, e.member)  # a fetching station is free once its holder has left
        self._events.extend(events)

    def _tick(self, member: str) -> None:
        run = self._runs[member]
        try:
            next(run.gen)
        except StopIteration:
            self._end(member, True)
        except SkillFailed as e:
            self._end(member, False, str(e))

    def _end(self, member: str, ok: bool, reason: str = "") -> None:
        h = self._runs.pop(member).handle
        for station in [s for s, m in self._claims.items() if m == member]:
            self._release(station, member)
        for q in self._queues.values():
            if member in q:
                q.remove(member)
        for kit in self.kits.values():
            if kit.reserved_by == member:
                kit.reserved_by = None
        h.result = SkillResult(self.t, member, h.skill, h.kit, ok, reason, h.t_start, self.t - h.t_start,
                               h.requested_s, h.note)
        h.phase = "done" if ok else "failed"
        self._events.append(h.result)

    def events(self) -> list:
        out, self._events = self._events, []
        return out

    # ---- reading the world ----------------------------------------------------------------------------------------
    def _robot_link_poses(self):
        return {name: (link.entity_pose.p, link.entity_pose.q) for name, link, _ in self.robot.shaped_links()}

    def _build_station_names(self) -> set[str]:
        return {s.name for s in self.lab.build_stations}

    def members(self) -> tuple[str, ...]:
        return (self.robot_name, *self.human_names)

    def busy(self, member: str) -> bool:
        return member in self._runs

    def kit_state(self) -> dict[int, str]:
        return {k: kit.state for k, kit in self.kits.items()}

    def kit_reservations(self) -> dict[int, str]:
        """Kits a running skill is about to move or moves: kit -> member."""
        return {k: kit.reserved_by for k, kit in self.kits.items() if kit.reserved_by is not None}

    def running(self, member: str) -> SkillHandle | None:
        run = self._runs.get(member)
        return run.handle if run else None

    def member_xy(self, member: str) -> tuple[float, float]:
        if member == self.robot_name:
            return float(self._q_cmd[0]), float(self._q_cmd[1])
        return self.avatars[member].xy

    def poses(self) -> FetchBuildPoses:
        q = self.robot.qpos()
        held = {self.robot_name: self._held.id} if self._held else {}
        held.update({n: av.carrying.id for n, av in self.avatars.items() if av.carrying is not None})
        return FetchBuildPoses(
            t=self.t, robot_qpos=[float(v) for v in q], robot_base=[float(q[0]), float(q[1]), float(q[2])],
            humans={n: [float(av.xy[0]), float(av.xy[1]), float(av.heading)] for n, av in self.avatars.items()},
            kits={k: _pose7(kit.pose) for k, kit in self.kits.items()}, held=held)

    def _rests_at(self, kit: Kit, center, tol: float = SLOT_TOL) -> bool:
        p = kit.pose.p
        return math.hypot(p[0] - center[0], p[1] - center[1]) < tol and abs(p[2] - center[2]) < REST_TOL

    # ---- expected durations (for the peer's replies) ---------------------------------------------------------------
    def robot_fetch_seconds(self, kit: int) -> float:
        """The PR2's fetch of ``kit`` from where it is now (no queueing)."""
        return phases_duration(PR2Planner(self.lab, sample=False).fetch(self._q_cmd, kit))

    def human_min_seconds(self, member: str, kind: str, kit: int) -> float:
        """The least time human ``member`` needs for a fetch / build of ``kit`` from where it stands now."""
        take, put = self._human_route(member, kind, kit)
        hp = self.lab.human
        walk = path_length(plan_walk(self.lab, self.avatars[member].xy, take)) + path_length(plan_walk(self.lab, take, put))
        return walk / hp.speed + hp.take_s + hp.put_s

    def _human_route(self, member: str, kind: str, kit: int):
        if kind == "fetch":
            return human_route(self.lab, self._spec[member].name, kind, kit)
        take = self.lab.human_slot_stand(kit)
        stand = self.lab.build_station(self._choose_build_station(member, None)).stand(self.lab.human.clearance)
        return (take.x, take.y), (stand.x, stand.y)

    # ---- skills (public) --------------------------------------------------------------------------------------------
    def fetch(self, member: str, kit: int, seconds: float | None = None) -> SkillHandle:
        """Fetch ``kit`` (see the module doc). The robot ignores ``seconds``: its motions set its time."""
        if member == self.robot_name:
            return self._start(member, "fetch", kit, seconds, self._g_robot_fetch)
        return self._start(member, "fetch", kit, seconds, self._g_human_fetch)

    def build(self, member: str, kit: int, seconds: float, station: str | None = None) -> SkillHandle:
        """Build ``kit`` at ``station`` (default: the member's own build station if free, else a free one)."""
        return self._start(member, "build", kit, seconds, lambda h, k: self._g_human_build(h, k, station))

    def _start(self, member: str, skill: str, kit: int, seconds, gen_fn) -> SkillHandle:
        self._skill_ids += 1
        h = SkillHandle(self._skill_ids, member, skill, int(kit), self.t,
                        None if seconds is None else float(seconds))
        problem = self._refuse(member, skill, kit, seconds)
        if problem:
            h.result = SkillResult(self.t, member, skill, int(kit), False, problem, self.t, 0.0, h.requested_s)
            h.phase = "failed"
            self._events.append(h.result)
            return h
        self.kits[kit].reserved_by = member
        self._runs[member] = _Running(h, gen_fn(h, kit))
        return h

    def _refuse(self, member, skill, kit, seconds) -> str:
        if member not in self.members():
            return f"no member {member!r} in this world (members: {', '.join(self.members())})"
        if member in self._runs:
            r = self._runs[member].handle
            return f"{member} is busy with {r.skill} of kit {r.kit}"
        if kit not in self.kits:
            return f"no kit {kit!r} (kits {min(self.kits)}..{max(self.kits)})"
        if seconds is not None and not (math.isfinite(seconds) and seconds >= 0):
            return f"seconds must be finite and >= 0, got {seconds!r}"
        k = self.kits[kit]
        if k.reserved_by is not None:
            return f"kit {kit} is being moved by {k.reserved_by}"
        if skill == "fetch" and k.state != "at_station":
            return f"kit {kit} is already fetched ({self.kit_state()[kit]})"
        if skill == "build":
            if member == self.robot_name:
                return "the robot only fetches"
            if seconds is None:
                return "a build needs seconds (how long the member means to take)"
            if k.state != "fetched":
                return f"kit {kit} is {self.kit_state()[kit].replace('_', ' ')}, not fetched: it cannot be built"
        return ""

    # ---- stations -----------------------------------------------------------------------------------------------------
    def _release(self, station: str, member: str) -> None:
        if self._claims.get(station) == member:
            del self._claims[station]
        self._entered.discard((station, member))

    def _g_acquire(self, h: SkillHandle, station: str, go_queue) -> Iterator:
        """Claim ``station`` for ``h.member``; if it is held (or others wait), wait at the queue point
        (``go_queue()`` moves there) until the holder has left and it is this member's turn."""
        member = h.member
        queue = self._queues.setdefault(station, [])
        if station not in self._claims and not queue:
            self._claims[station] = member
            return
        self._events.append(StationQueued(self.t, member, station, self._claims.get(station, queue[0] if queue else "")))
        queue.append(member)
        h.phase = f"queue_{station}"
        yield from go_queue()
        h.phase = f"wait_{station}"
        while station in self._claims or queue[0] != member:
            yield
        queue.pop(0)
        self._claims[station] = member

    # ---- the PR2 --------------------------------------------------------------------------------------------------------
    def _follow(self, h: SkillHandle, seg: Segment) -> Iterator:
        """Track one segment: targets for the end of each coming substep."""
        h.phase = seg.name
        idx = seg.indices
        self._driving = any(i in idx for i in (0, 1, 2))
        for k in range(1, seg.steps + 1):
            self.robot.set_targets(seg.q[k], seg.qd[k], idx)
            yield
        if idx:
            self.robot.set_targets(seg.goal, np.zeros(len(seg.goal)), idx)
        self._q_cmd = np.array(seg.goal)
        self._driving = False
        if seg.action == "attach":
            self._attach(h.kit)
        elif seg.action == "release":
            self._detach()

    def _run(self, h, segs) -> Iterator:
        for seg in segs:
            yield from self._follow(h, seg)

    def _attach(self, kit_id: int) -> None:
        kit = self.kits[kit_id]
        rel = self._pad.entity_pose.inv() * kit.pose
        want = -(self.lab.kit.size[2] / 2 + self.lab.robot.grasp_clearance)  # the kit's centre below the pad
        miss = math.hypot(rel.p[0], rel.p[1], rel.p[2] - want)
        if miss > 0.02:
            raise SkillFailed(f"the pad missed kit {kit_id} by {miss:.3f} m")
        for s in kit.body.collision_shapes:  # a held kit does not collide with its robot
            g = s.get_collision_groups()
            s.set_collision_groups([g[0], g[1], g[2] | ROBOT_COLLISION_BIT, g[3]])
        d = self.scene.create_drive(self._pad, rel, kit.body, sapien.Pose())
        d.set_limit_x(0, 0)
        d.set_limit_y(0, 0)
        d.set_limit_z(0, 0)
        d.set_drive_property_slerp(1e5, 1e3, 1e10, "acceleration")
        self._drive, self._held = d, kit
        kit.state = "carried"

    def _detach(self) -> None:
        kit = self._held
        if kit is None:
            return
        kit.entity.remove_component(self._drive)
        for s in kit.body.collision_shapes:
            g = s.get_collision_groups()
            s.set_collision_groups([g[0], g[1], g[2] & ~ROBOT_COLLISION_BIT, g[3]])
        self._drive = self._held = None

    def _g_robot_fetch(self, h: SkillHandle, kit_id: int) -> Iterator:
        lab, plan = self.lab, self.planner
        kit = self.kits[kit_id]
        station = lab.station_of(kit_id)
        h.expected_s = phases_duration(PR2Planner(lab, sample=False).fetch(self._q_cmd, kit_id))
        stand = lab.robot_station_stand(kit_id)

        def go_queue():
            qp = Pose2(station.queue[0], station.queue[1], stand.yaw)
            yield from self._follow(h, plan.base(self._q_cmd, qp, "to_queue"))

        yield from self._g_acquire(h, station.name, go_queue)
        yield from self._follow(h, plan.base(self._q_cmd, stand, "to_station"))
        yield from self._follow(h, plan.hold(self._q_cmd, station.inspection_s, "inspect"))
        p = kit.pose.p
        yield from self._run(h, plan.pick(self._q_cmd, (float(p[0]), float(p[1]), float(p[2]))))
        if self._held is not kit:
            raise SkillFailed(f"did not hold kit {kit_id} after the grasp")
        yield from self._follow(h, plan.base(self._q_cmd, lab.robot_slot_stand(kit_id), "to_build_area"))
        slot = lab.slot_center(kit_id)
        yield from self._run(h, plan.place(self._q_cmd, slot))
        self._put_down(kit, slot, "fetched", h.member)
        yield from self._follow(h, plan.base(self._q_cmd, lab.robot.home_pose(), "home"))

    def _put_down(self, kit: Kit, center, state: str, by: str) -> None:
        if not self._rests_at(kit, center):  # the kit keeps its state: it is not where it should be
            p = kit.pose.p
            raise SkillFailed(f"kit {kit.id} came to rest at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}), "
                              f"not at ({center[0]:.3f}, {center[1]:.3f}, {center[2]:.3f})")
        kit.state, kit.by, kit.reserved_by = state, by, None  # a fetched kit may be asked for a build at once
        if state == "fetched":
            self._events.append(KitFetched(self.t, kit.id, by))

    # ---- humans ---------------------------------------------------------------------------------------------------------
    def _give_way(self, t_next: float) -> None:
        """People do not walk into each other. Every GIVE_WAY_DT each walker looks GIVE_WAY_LOOKAHEAD
        ahead: if it would close in on a human walking earlier in the members' order, it waits (its walk
        is delayed) while the other passes; if it would close in on one standing in its way, it walks
        round them. A walk waits at most GIVE_WAY_MAX in all, so nobody waits forever."""
        if t_next < self._give_way_at:
            return
        self._give_way_at = t_next + GIVE_WAY_DT
        r2 = 2 * self.lab.human.radius + self.lab.separation.human_human + 0.05
        names = list(self.avatars)
        waiting = {n for n, a in self.avatars.items() if a.waiting}
        for k, name in enumerate(names):
            av = self.avatars[name]
            w, av.waiting = av.walk, False
            if w is None or av.waited_total >= GIVE_WAY_MAX:
                continue
            for n in names:
                o = self.avatars[n]
                if n == name or not self._closing_in(av, o, t_next, r2):
                    continue
                if o.walk is None or n in waiting:  # standing (or waiting) in the way: round them
                    avoid = self._standing_in_the_way(name) + ([(*o.xy, r2)] if o.walk is not None else [])
                    w.points, w.t0 = plan_walk(self.lab, av.xy, w.goal, avoid), t_next
                elif names.index(n) < k:
                    w.t0 += GIVE_WAY_DT  # wait here while they pass
                    av.waited_total += GIVE_WAY_DT
                    av.waiting = True
                    break

    def _standing_in_the_way(self, member: str) -> list[tuple[float, float, float]]:
        """(x, y, radius) of what a walker goes round: humans standing, the PR2 parked (with its separation)."""
        others = [(*o.xy, self.lab.human.radius) for n, o in self.avatars.items() if n != member and o.walk is None]
        if not self._driving:
            others.append((float(self._q_cmd[0]), float(self._q_cmd[1]),
                           math.hypot(PR2.base_half, PR2.base_half) + self.lab.separation.robot_human))
        return others

    @staticmethod
    def _closing_in(av: "Avatar", o: "Avatar", t: float, r2: float) -> bool:
        now = math.dist(av.xy, o.xy)
        for k in range(1, int(GIVE_WAY_LOOKAHEAD / GIVE_WAY_DT) + 1):
            tau = t + k * GIVE_WAY_DT
            d = math.dist(av.walk.at(tau)[0], o.walk.at(tau)[0] if o.walk is not None else o.xy)
            if d < r2 and d < now:
                return True
        return False

    def _hand_pose(self, av: Avatar) -> sapien.Pose:
        hp = self.lab.human
        r = hp.radius + 0.2
        z = hp.carry_height + self.lab.kit.size[2] / 2
        return sapien.Pose([av.xy[0] + r * math.cos(av.heading), av.xy[1] + r * math.sin(av.heading), z],
                           _yaw_quat(av.heading))

    def _g_walk(self, h: SkillHandle, goal, phase: str, facing: float | None = None) -> Iterator:
        """Walk to ``goal``; ``facing``: the heading at the goal, to come in from behind it if members stand
        beside it."""
        av = self.avatars[h.member]
        others = self._standing_in_the_way(h.member)
        via = () if facing is None else ((goal[0] - APPROACH_M * math.cos(facing), goal[1] - APPROACH_M * math.sin(facing)),)
        w = Walk(plan_walk(self.lab, av.xy, goal, others, via), self.t, av.speed)
        av.walk, av.waited_total = w, 0.0
        h.phase = phase
        while av.walk is w:
            yield

    def _stand_for(self, member: str, stand: Pose2) -> Pose2:
        """``stand``, or the nearest point beside it along the table (one or two slot spacings) when another
        human stands there: the hands reach a kit from beside its slot."""
        lab = self.lab
        lx, ly = -math.sin(stand.yaw), math.cos(stand.yaw)
        others = [o.xy for n, o in self.avatars.items() if n != member and o.walk is None]
        for k in (0, 1, -1, 2, -2):
            d = k * lab.build_area.slot_spacing
            c = Pose2(stand.x + d * lx, stand.y + d * ly, stand.yaw)
            if all(math.dist((c.x, c.y), o) >= 2 * lab.human.radius for o in others) \
                    and segment_clear(lab, (c.x, c.y), (c.x, c.y)):
                return c
        return stand

    def _g_move_kit(self, h: SkillHandle, kit: Kit, end: sapien.Pose, seconds: float, phase: str) -> Iterator:
        """Move a kinematic kit from where it is to ``end`` over ``seconds``: up, across, down (hands)."""
        h.phase = phase
        kit.body.set_kinematic(True)
        a, b = np.array(kit.pose.p, float), np.array(end.p, float)
        top = max(a[2], b[2]) + 0.05
        pts = [a, np.array([a[0], a[1], top]), np.array([b[0], b[1], top]), b]
        lens = np.array([np.linalg.norm(pts[i + 1] - pts[i]) for i in range(3)])
        total = float(lens.sum()) or 1.0
        n = max(1, int(round(seconds / self.h)))
        for k in range(1, n + 1):
            s, i = total * k / n, 0
            while i < 2 and s > lens[i]:
                s -= lens[i]
                i += 1
            f = min(s / lens[i], 1.0) if lens[i] > 0 else 1.0
            kit.body.set_kinematic_target(sapien.Pose(list(pts[i] + f * (pts[i + 1] - pts[i])), list(end.q)))
            yield

    def _g_take(self, h: SkillHandle, kit: Kit, state: str) -> Iterator:
        av = self.avatars[h.member]
        av.face(kit.pose.p[:2])
        kit.state, kit.moving = state, True
        av.carrying = kit
        yield from self._g_move_kit(h, kit, self._hand_pose(av), self.lab.human.take_s, "take")
        kit.moving = False

    def _g_put(self, h: SkillHandle, kit: Kit, center, yaw: float) -> Iterator:
        av = self.avatars[h.member]
        av.face(center[:2])
        hp = self.lab.human
        settle = min(0.3, hp.put_s / 3)
        kit.moving = True
        drop = self.lab.robot.place_drop
        yield from self._g_move_kit(h, kit, sapien.Pose([center[0], center[1], center[2] + drop], _yaw_quat(yaw)),
                                    hp.put_s - settle, "put")
        kit.body.set_kinematic(False)
        kit.body.set_linear_velocity([0, 0, 0])
        kit.body.set_angular_velocity([0, 0, 0])
        av.carrying, kit.moving = None, False
        for _ in range(int(round(settle / self.h))):
            yield

    def _g_hold_until(self, h: SkillHandle, t_end: float, phase: str) -> Iterator:
        h.phase = phase
        while self.t + self.h <= t_end + 1e-9:
            yield

    def _plan_rest(self, h: SkillHandle, remaining_min: float) -> float:
        """When the member's work at the station / build station should end: the rest of ``seconds`` after what
        is still needed; a note when ``seconds`` is too short."""
        if h.requested_s is None:
            return self.t + self.lab.human.inspection_s
        end = h.t_start + h.requested_s - remaining_min
        if end < self.t - 1e-9:
            h.note = (f"asked {h.requested_s:.1f} s; walking and handling need "
                      f"{self.t - h.t_start + remaining_min:.1f} s, which the member takes")
        return max(end, self.t)

    def _g_human_fetch(self, h: SkillHandle, kit_id: int) -> Iterator:
        lab, hp = self.lab, self.lab.human
        kit = self.kits[kit_id]
        station = lab.station_of(kit_id)
        stand, slot_stand = lab.human_station_stand(kit_id), lab.human_slot_stand(kit_id)
        h.expected_s = max(h.requested_s or 0.0, self.human_min_seconds(h.member, "fetch", kit_id))
        if h.requested_s is None:
            h.expected_s += hp.inspection_s
        yield from self._g_acquire(h, station.name, lambda: self._g_walk(h, station.queue, "to_queue"))
        yield from self._g_walk(h, (stand.x, stand.y), "to_station", stand.yaw)
        av = self.avatars[h.member]
        av.face(kit.pose.p[:2])
        walk_back = path_length(plan_walk(lab, (stand.x, stand.y), (slot_stand.x, slot_stand.y))) / hp.speed
        yield from self._g_hold_until(h, self._plan_rest(h, hp.take_s + walk_back + hp.put_s), "inspect")
        yield from self._g_take(h, kit, "carried")
        slot_stand = self._stand_for(h.member, slot_stand)
        yield from self._g_walk(h, (slot_stand.x, slot_stand.y), "to_build_area", slot_stand.yaw)
        slot = lab.slot_center(kit_id)
        yield from self._g_put(h, kit, slot, lab.build_area.robot_yaw)
        self._put_down(kit, slot, "fetched", h.member)

    def _choose_build_station(self, member: str, wanted: str | None) -> str:
        """``wanted``, else the member's own build station, else the first other one that is unclaimed and has
        nobody else in its zone; the member's own when all are taken (it then waits there)."""
        if wanted is not None:
            self.lab.build_station(wanted)
            return wanted
        names = [self._home_station[member]] + [s.name for s in self.lab.build_stations
                                                if s.name != self._home_station[member]]
        for s in names:
            others_in = any(s in self.monitor.inside[m] for m in self.members() if m != member)
            if self._claims.get(s) in (None, member) and not others_in:
                return s
        return names[0]

    def _free_place(self, station) -> int | None:
        kh = self.lab.kit.size[2]
        for i in range(len(station.places)):
            c = station.place_center(i, kh)
            held = {self._held.id if self._held else None} | {a.carrying.id for a in self.avatars.values() if a.carrying}
            if all(math.hypot(k.pose.p[0] - c[0], k.pose.p[1] - c[1]) > 0.1 for k in self.kits.values()
                   if k.id not in held):
                return i
        return None

    def _g_human_build(self, h: SkillHandle, kit_id: int, wanted: str | None) -> Iterator:
        lab, hp = self.lab, self.lab.human
        kit = self.kits[kit_id]
        name = self._choose_build_station(h.member, wanted)
        bs = lab.build_station(name)
        h.expected_s = max(h.requested_s, self.human_min_seconds(h.member, "build", kit_id))
        while name in self._claims and self._claims[name] != h.member:  # only when told to use a taken one
            h.phase = f"wait_{name}"
            yield
        self._claims[name] = h.member
        slot_stand, stand = self._stand_for(h.member, lab.human_slot_stand(kit_id)), bs.stand(hp.clearance)
        yield from self._g_walk(h, (slot_stand.x, slot_stand.y), "to_build_area", slot_stand.yaw)
        yield from self._g_take(h, kit, "building")
        yield from self._g_walk(h, (stand.x, stand.y), f"to_{name}", stand.yaw)
        place = self._free_place(bs)
        if place is None:
            raise SkillFailed(f"no free place for kit {kit_id} on {name}")
        center = bs.place_center(place, lab.kit.size[2])
        yield from self._g_put(h, kit, center, bs.front_yaw)
        if not self._rests_at(kit, center):
            raise SkillFailed(f"kit {kit_id} did not come to rest on {name}")
        yield from self._g_hold_until(h, self._plan_rest(h, 0.0), "build")
        kit.state, kit.by, kit.station = "built", h.member, name
        self._events.append(KitBuilt(self.t, kit_id, h.member, name))
