"""Separation zones as solid FCL boxes, checked every physics step: ``ZoneMonitor`` for the kitting lab (robot links
never in the human's work area, the avatar never in the robot's; 000 IV.B), ``StationMonitor`` for the fetch/build
lab (one member in a station's zone at a time, 003 eq. 10, and the members' separation distances).

``ZoneMonitor.step`` is called every physics step. It is exact and cheap by conservative advancement: after an
exact signed-distance query (FCL, every robot link shape and a held block against the human-area box; the
avatar's capsule against the robot-area box) it knows each member's clearance d, and no point of the robot can
move faster than ``Fetch``'s speed bound v (base speed + yaw and joint speeds times their lever arms), so the
next exact query is due only once v * elapsed could have used up d. A penetration is reported the step it is
detected, as a ``ZoneViolation`` event, once per entry.

Distances to FCL Halfspace / Plane segfault: the zones are boxes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import fcl
import numpy as np

from protocols.events import StationEntered, StationLeft, ZoneViolation
from world.bounds import SLACK, Posed, box_gap, least, radius
from world.geometry import qmul, qrot
from world.robots.fetch import Fetch, Shape

_Q_Z_TO_X = (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0)  # FCL capsules/cylinders run along z, SAPIEN's along x


def box_object(lo, hi) -> fcl.CollisionObject:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return fcl.CollisionObject(fcl.Box(*(hi - lo)), fcl.Transform((lo + hi) / 2))


def _geometry(shape: Shape):
    if shape.kind == "box":
        return fcl.Box(*(2 * np.asarray(shape.size))), shape.quat
    r, h = shape.size
    geom = fcl.Capsule(r, 2 * h) if shape.kind == "capsule" else fcl.Cylinder(r, 2 * h)
    return geom, qmul(shape.quat, _Q_Z_TO_X)


@dataclass(frozen=True)
class Clearance:
    """Signed distance (m) from a member's body to the other member's area; negative inside it."""

    distance: float
    part: str


class ZoneMonitor:
    """FCL separation-zone checks for the Fetch (and what it holds) and the human avatar."""

    def __init__(self, lab, spec=Fetch, robot: str = "robot", human: str = "human"):
        """``lab``: a kitting lab; ``robot`` / ``human``: the members whose bodies are the Fetch and the avatar."""
        self.robot, self.human = robot, human
        z = lab.zones
        self.human_area = box_object(z.human_area_min, z.human_area_max)
        self.robot_area = box_object(z.robot_area_min, z.robot_area_max)
        self._shapes = []  # (link name, fcl object, local pos, local quat)
        self._radii = []  # each shape's bounding radius about its centre (world.bounds)
        for link in spec.links:
            for s in link.shapes:
                geom, q = _geometry(s)
                self._shapes.append((link.name, fcl.CollisionObject(geom, fcl.Transform()), s.pos, q))
                self._radii.append(radius(s))
        self._block = fcl.CollisionObject(fcl.Box(lab.block_size, lab.block_size, lab.block_size), fcl.Transform())
        self._block_radius = math.sqrt(3) * lab.block_size / 2
        self._human_box = (tuple(map(float, z.human_area_min)), tuple(map(float, z.human_area_max)))
        r, h = lab.human.radius, lab.human.height
        self._avatar_half = h / 2
        self._avatar = fcl.CollisionObject(fcl.Capsule(r, max(h - 2 * r, 0.0)), fcl.Transform())
        self.robot_speed_bound = spec.max_point_speed()
        self._levers = spec.displacement_levers(self._block_radius)
        self._q_checked = None  # the robot's joint values at its last exact query (given ``robot_q``)
        self._clear_checked = 0.0  # and its clearance then
        self._held_checked = False
        self.avatar_speed_bound = lab.human.speed * 1.5  # walking, plus margin for the turn at a waypoint
        self._robot_due = 0.0  # sim time of the next exact query
        self._avatar_due = 0.0
        self._inside: set[str] = set()
        self.robot_checks = 0
        self.avatar_checks = 0
        self.min_robot_clearance = math.inf
        self.min_avatar_clearance = math.inf
        self.violations = 0

    # ---- exact queries ----------------------------------------------------------------------------------
    @staticmethod
    def _signed(a: fcl.CollisionObject, b: fcl.CollisionObject) -> float:
        req = fcl.DistanceRequest(enable_signed_distance=True)
        return float(fcl.distance(a, b, req, fcl.DistanceResult()))

    def robot_parts(self, link_poses, held_pose=None):
        """Posed FCL objects for the robot: ``link_poses`` maps link name -> (p, q wxyz)."""
        out = []
        for name, obj, lp, lq in self._shapes:
            p, q = link_poses[name]
            wp = qrot(q, lp)
            obj.setTransform(fcl.Transform(qmul(q, lq), (p[0] + wp[0], p[1] + wp[1], p[2] + wp[2])))
            out.append((name, obj))
        if held_pose is not None:
            p, q = held_pose
            self._block.setTransform(fcl.Transform(tuple(q), tuple(p)))
            out.append(("held_block", self._block))
        return out

    def robot_clearance(self, link_poses, held_pose=None) -> tuple[Clearance, list[Clearance]]:
        """The robot's smallest signed distance to the human's area, and every part inside it: FCL's answer for
        every part, though FCL is asked only about the parts whose bounding sphere (``world.bounds``) comes nearer
        than the nearest part so far or into the area (usually one or two of the 14)."""
        lo, hi = self._human_box
        n = len(self._shapes)
        cands, poses = [], []
        for i, (name, obj, lp, lq) in enumerate(self._shapes):
            p, q = link_poses[name]
            wp = qrot(q, lp)
            c = (p[0] + wp[0], p[1] + wp[1], p[2] + wp[2])
            cands.append((box_gap(c, lo, hi) - self._radii[i], i))
            poses.append((obj, q, lq, c))
        if held_pose is not None:
            cands.append((box_gap(held_pose[0], lo, hi) - self._block_radius, n))

        def exact(i):
            if i == n:
                p, q = held_pose
                self._block.setTransform(fcl.Transform(tuple(q), tuple(p)))
                return self._signed(self._block, self.human_area)
            obj, q, lq, c = poses[i]
            obj.setTransform(fcl.Transform(qmul(q, lq), c))
            return self._signed(obj, self.human_area)

        d, i, seen = least(cands, exact, stop=0.0)  # every part that may be inside is asked
        name = lambda i: "held_block" if i == n else self._shapes[i][0]  # noqa: E731
        best = Clearance(d, name(i)) if i is not None else Clearance(math.inf, "")
        inside = [Clearance(v, name(k)) for v, k in sorted(seen, key=lambda s: s[1]) if v < 0]  # in part order
        return best, inside

    def avatar_clearance(self, xy) -> Clearance:
        self._avatar.setTransform(fcl.Transform((float(xy[0]), float(xy[1]), self._avatar_half)))
        return Clearance(self._signed(self._avatar, self.robot_area), "avatar")

    # ---- every physics step -------------------------------------------------------------------------------
    def _robot_due_now(self, t: float, robot_q, held: bool) -> bool:
        """Could the robot have used up its clearance since its last exact query? Given its joint values, by how
        far they moved (no point moves farther than |d base xy| + sum |dq_j| * lever_j, whatever the drives did);
        without them, by the speed bound times the time."""
        if robot_q is None:
            return t >= self._robot_due
        if self._q_checked is None or held != self._held_checked:  # first query, a block taken or let go
            return True
        dq = np.abs(np.asarray(robot_q, float) - self._q_checked)
        moved = math.hypot(dq[0], dq[1]) + float(dq @ self._levers)
        return moved * (1 + 1e-6) + 1e-5 >= self._clear_checked  # 10 um: PhysX's float32 poses against q

    def step(self, t: float, robot_poses, held_pose, avatar_xy, robot_q=None) -> list[ZoneViolation]:
        """Check both members at sim time ``t``. ``robot_poses`` is a callable returning the link poses (it is
        only called when an exact query is due); ``held_pose`` likewise (or None). ``robot_q``: the robot's joint
        values now, which make the robot's query due by how far it really moved (it is due on every step a part
        is inside, so a violation is reported on the step it begins, as by a query every step)."""
        out: list[ZoneViolation] = []
        if self._robot_due_now(t, robot_q, held_pose is not None):
            best, inside = self.robot_clearance(robot_poses(), held_pose() if held_pose else None)
            if robot_q is not None:
                self._q_checked = np.array(robot_q, float)
                self._clear_checked = max(best.distance, 0.0)
                self._held_checked = held_pose is not None
            self.robot_checks += 1
            self.min_robot_clearance = min(self.min_robot_clearance, best.distance)
            names = {c.part for c in inside}
            for c in inside:
                if ("robot", c.part) not in self._inside:
                    out.append(ZoneViolation(t=t, member=self.robot, part=c.part, zone="human_area", depth=-c.distance))
            self._update_inside("robot", names)
            self._robot_due = t + max(best.distance, 0.0) / self.robot_speed_bound
        if t >= self._avatar_due:
            c = self.avatar_clearance(avatar_xy)
            self.avatar_checks += 1
            self.min_avatar_clearance = min(self.min_avatar_clearance, c.distance)
            if c.distance < 0 and ("human", "avatar") not in self._inside:
                out.append(ZoneViolation(t=t, member=self.human, part="avatar", zone="robot_area", depth=-c.distance))
            self._update_inside("human", {"avatar"} if c.distance < 0 else set())
            self._avatar_due = t + max(c.distance, 0.0) / self.avatar_speed_bound
        self.violations += len(out)
        return out

    def _update_inside(self, member: str, names: set[str]) -> None:
        self._inside = {k for k in self._inside if k[0] != member} | {(member, n) for n in names}

    def inside(self) -> dict[str, tuple[str, ...]]:
        """Zone -> the parts inside it that must keep out ("<member>:<part>"), as the last queries found them."""
        out: dict[str, list[str]] = {"human_area": [], "robot_area": []}
        for role, part in sorted(self._inside):
            zone, member = ("human_area", self.robot) if role == "robot" else ("robot_area", self.human)
            out[zone].append(f"{member}:{part}")
        return {z: tuple(v) for z, v in out.items()}

    def invalidate(self) -> None:
        """Force exact queries at the next step (after a teleport)."""
        self._robot_due = self._avatar_due = 0.0
        self._q_checked = None


class SeparationLog:
    """What a dispatch lab's monitors (``StationMonitor``, ``world.pilot.monitor.PilotMonitor``) keep of zones and
    separations: each violation reported once per occurrence (``_reported``), the least distance of each pair."""

    def _separation(self, t: float, a: str, b: str, sep: float, d: float, out: list) -> None:
        """Members ``a`` and ``b`` are ``d`` apart, ``sep`` the least they may be: a ZoneViolation when they come
        closer (once, until they are apart again)."""
        self.min_distance[(a, b)] = min(self.min_distance[(a, b)], d)
        key = ("separation", a, b)
        if d < sep and key not in self._reported:
            self._reported.add(key)
            out.append(ZoneViolation(t=t, member=a, other=b, zone="separation", depth=sep - d))
        elif d >= sep:
            self._reported.discard(key)

    def violated_zones(self) -> set[str]:
        """The zones whose violation is being reported now (two members where one may be)."""
        return {k[0] for k in self._reported if k[0] != "separation"}

    def _forget_left(self) -> None:
        """A zone's violation is over once one of its two members has left it."""
        self._reported = {k for k in self._reported
                          if k[0] == "separation" or (k[0] in self.inside[k[1]] and k[0] in self.inside[k[2]])}


class StationMonitor(SeparationLog):
    """FCL checks every physics step: who is in which station's zone, no two members in one zone, and the
    members' separation distances (the PR2's link shapes and a held kit; the humans' capsules).

    Conservative advancement: after an exact signed-distance query a body's zone membership cannot change
    before it has moved |d| (the distance to the nearest zone boundary, or the penetration depth inside one), and
    no point of it moves faster than its speed bound, so the next query is due only then; likewise for pairs."""

    def __init__(self, lab, robot: str, humans: tuple[str, ...], spec):
        """``lab``: a fetch/build lab; ``spec``: the robot's declaration (its link shapes and speed bound)."""
        self.zones = {name: box_object(lo, hi) for name, (lo, hi) in lab.zones().items()}
        self.robot, self.humans = robot, tuple(humans)
        self.members = (robot, *self.humans)
        self._shapes = []  # (link name, fcl object, local pos, local quat, bounding radius)
        for link in spec.links:
            for s in link.shapes:
                geom, q = _geometry(s)
                self._shapes.append((link.name, fcl.CollisionObject(geom, fcl.Transform()), s.pos, q, radius(s)))
        self._kit = fcl.CollisionObject(fcl.Box(*lab.kit.size), fcl.Transform())
        self._kit_radius = math.hypot(*lab.kit.size) / 2
        self._boxes = {name: (tuple(map(float, lo)), tuple(map(float, hi))) for name, (lo, hi) in lab.zones().items()}
        h = lab.human
        self._half_h = h.height / 2
        self._capsule_radius = max(h.height / 2, h.radius)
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

    def _robot_parts(self, link_poses, held_pose) -> list:
        """The PR2's shapes (and a held kit) as (centre, bounding radius, FCL object posed on first use)."""
        out = []
        for name, obj, lp, lq, r in self._shapes:
            p, q = link_poses[name]
            wp = qrot(q, lp)
            c = (p[0] + wp[0], p[1] + wp[1], p[2] + wp[2])
            out.append((c, r, Posed(obj, qmul(q, lq), c)))
        if held_pose is not None:
            p, q = held_pose
            c = tuple(map(float, p))
            out.append((c, self._kit_radius, Posed(self._kit, tuple(map(float, q)), c)))
        return out

    def step(self, t: float, robot_poses: Callable, held_pose: Callable, human_xy: dict) -> list:
        """Check at sim time ``t``. ``robot_poses()`` gives link name -> (p, q wxyz), ``held_pose()`` the held
        kit's (p, q) or None; both are only called when a query is due. FCL is asked only where the parts'
        bounding spheres (``world.bounds``) cannot settle the answer: the answers are those of asking it all."""
        out: list = []
        cache: dict = {}

        def parts(m):
            if m not in cache:
                if m == self.robot:
                    cache[m] = self._robot_parts(robot_poses(), held_pose())
                else:
                    x, y = human_xy[m]
                    c = (float(x), float(y), self._half_h)
                    cache[m] = [(c, self._capsule_radius, Posed(self._capsules[m], (1.0, 0.0, 0.0, 0.0), c))]
            return cache[m]

        def objects(m):
            return [make() for _, _, make in parts(m)]

        changed = False
        for m in self.members:
            if t < self._due[m]:
                continue
            self.checks += 1
            ps = parts(m)
            nearest = math.inf
            now = set()
            bounds = []
            for name, (lo, hi) in self._boxes.items():
                cands = [(box_gap(c, lo, hi) - r, k) for k, (c, r, _) in enumerate(ps)]
                bounds.append((min(b for b, _ in cands), name, cands))
            for lb, name, cands in sorted(bounds, key=lambda b: b[0]):
                if lb - SLACK >= max(nearest, 0.0):
                    break  # this zone, and every zone after it, is farther than the nearest and not entered
                zone = self.zones[name]
                d = least(cands, lambda k: self._signed(ps[k][2](), zone))[0]
                nearest = min(nearest, abs(d))
                if d < 0:
                    now.add(name)
            for z in sorted(now - self.inside[m]):
                out.append(StationEntered(t=t, member=m, station=z))
            for z in sorted(self.inside[m] - now):
                out.append(StationLeft(t=t, member=m, station=z))
            changed |= now != self.inside[m]
            self.inside[m] = now
            self._due[m] = t + nearest / self.speed[m]
        if changed:
            out += self._zone_violations(t, objects)
        for (a, b), sep in self.sep.items():
            if t < self._pair_due[(a, b)]:
                continue
            self.checks += 1
            pa, pb = parts(a), parts(b)
            cands = [(math.dist(ca, cb) - ra - rb, (i, j)) for i, (ca, ra, _) in enumerate(pa)
                     for j, (cb, rb, _) in enumerate(pb)]
            d = least(cands, lambda ij: self._signed(pa[ij[0]][2](), pb[ij[1]][2]()))[0]
            self._separation(t, a, b, sep, d, out)
            self._pair_due[(a, b)] = t + abs(d - sep) / (self.speed[a] + self.speed[b])
        self.violations += sum(isinstance(e, ZoneViolation) for e in out)
        return out

    def invalidate(self) -> None:
        """Force exact queries at the next step (after a teleport: conservative advancement covers motion only)."""
        self._due = {m: 0.0 for m in self.members}
        self._pair_due = {p: 0.0 for p in self.sep}

    def _zone_violations(self, t: float, objects) -> list:
        out = []
        for z, zone in self.zones.items():
            occ = [m for m in self.members if z in self.inside[m]]
            for i, a in enumerate(occ):
                for b in occ[i + 1:]:
                    if (z, a, b) not in self._reported:
                        self._reported.add((z, a, b))
                        depth = min(-min(self._signed(o, zone) for o in objects(m)) for m in (a, b))
                        out.append(ZoneViolation(t=t, member=b, other=a, zone=z, depth=depth))
        self._forget_left()
        return out
