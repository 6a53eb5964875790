"""FCL checks of 004 eqs. 6-7 in the pilot lab: tasks that share space do not overlap in time.

Every ``every`` physics substeps (``MONITOR_HZ``, 25 Hz, whatever the physics rate: a youBot at 0.8 m/s moves 3.2 cm between checks, a
walker 5.2 cm; the zones' margins are larger) the monitor poses every member's shapes (a youBot's link shapes and
the bin it holds; a human's capsule) and reports who entered and left which zone (``StationEntered`` /
``StationLeft``), two members in one zone at once (``ZoneViolation``, zone = the zone's name) and a youBot closer
than the lab's separation to a human or to the other youBot (``ZoneViolation``, zone = "separation"); each once per
occurrence. Unlike ``world.zones.StationMonitor`` (one robot) it watches two robots."""

from __future__ import annotations

import math

import fcl

from protocols.events import StationEntered, StationLeft, ZoneViolation
from world.bounds import SLACK, Posed, box_gap, least, radius
from world.geometry import qmul, qrot
from world.pilot.lab import PilotLab
from world.zones import SeparationLog, _geometry, box_object


INSIDE = 1e-3  # m: a part's centre this deep in a zone puts the part in it without asking FCL
MONITOR_HZ = 25.0  # checks a simulated second, whatever the physics rate (the margins above are sized for it)


class PilotMonitor(SeparationLog):
    def __init__(self, lab: PilotLab, robots: tuple[str, ...], humans: tuple[str, ...], spec, every: int = 10):
        self.zones = {n: box_object(lo, hi) for n, (lo, hi) in lab.zones().items()}
        self.robots, self.humans = tuple(robots), tuple(humans)
        self.members = self.robots + self.humans
        self.every = every
        self._shapes = {r: [(l.name, fcl.CollisionObject(g, fcl.Transform()), s.pos, q, radius(s))
                            for l in spec.links for s in l.shapes for g, q in [_geometry(s)]] for r in robots}
        self._bins = {r: fcl.CollisionObject(fcl.Box(*lab.bin.size), fcl.Transform()) for r in robots}
        self._bin_radius = math.hypot(*lab.bin.size) / 2
        self._boxes = {n: (tuple(map(float, lo)), tuple(map(float, hi))) for n, (lo, hi) in lab.zones().items()}
        h = lab.human
        self._half_h = h.height / 2
        self._cap_radius = max(h.height / 2, h.radius)
        self._caps = {m: fcl.CollisionObject(fcl.Capsule(h.radius, max(h.height - 2 * h.radius, 0.0)), fcl.Transform())
                      for m in humans}
        self.sep = {}
        for i, a in enumerate(self.members):
            for b in self.members[i + 1:]:
                if a in self.robots and b in self.robots:
                    self.sep[(a, b)] = lab.separation.robot_robot
                elif a in self.robots or b in self.robots:
                    self.sep[(a, b)] = lab.separation.robot_human
        self.inside: dict[str, set[str]] = {m: set() for m in self.members}
        self.active: set[str] = set(self.members)  # members whose bodies are on the floor (a parked robot is not)
        self._reported: set = set()
        self._n = 0
        self.checks = 0
        self.violations = 0
        self.min_distance = {p: math.inf for p in self.sep}

    @staticmethod
    def _signed(a, b) -> float:
        return float(fcl.distance(a, b, fcl.DistanceRequest(enable_signed_distance=True), fcl.DistanceResult()))

    def _parts(self, m, link_poses, held, human_xy) -> list:
        """A member's shapes as (centre, bounding radius, FCL object posed on first use): its FCL queries are made
        only where the bounds (``world.bounds``) cannot settle the answer."""
        if m in self.robots:
            out = []
            for name, obj, lp, lq, r in self._shapes[m]:
                p, q = link_poses[m][name]
                wp = qrot(q, lp)
                c = (p[0] + wp[0], p[1] + wp[1], p[2] + wp[2])
                out.append((c, r, Posed(obj, qmul(q, lq), c)))
            if held.get(m) is not None:
                p, q = held[m]
                c = tuple(map(float, p))
                out.append((c, self._bin_radius, Posed(self._bins[m], tuple(map(float, q)), c)))
            return out
        x, y = human_xy[m]
        c = (float(x), float(y), self._half_h)
        return [(c, self._cap_radius, Posed(self._caps[m], (1.0, 0.0, 0.0, 0.0), c))]

    def _in_zone(self, parts, z: str) -> bool:
        """Is any part inside zone ``z`` (FCL's signed distance < 0)? A part whose centre is inside is (a solid
        shape holds its centre); FCL is asked only about parts whose sphere reaches in but whose centre does not."""
        lo, hi = self._boxes[z]
        zone = self.zones[z]
        for c, r, make in parts:
            gap = box_gap(c, lo, hi)
            if gap < -INSIDE:
                return True
            if gap - r - SLACK < 0 and self._signed(make(), zone) < 0:
                return True
        return False

    def _zones_near(self, parts) -> list[str]:
        """The zones the box around the parts' spheres reaches into (no part can be in any other)."""
        lo = [min(c[k] - r for c, r, _ in parts) for k in range(3)]
        hi = [max(c[k] + r for c, r, _ in parts) for k in range(3)]
        return [z for z, (zlo, zhi) in self._boxes.items()
                if all(lo[k] < zhi[k] + SLACK and hi[k] > zlo[k] - SLACK for k in range(3))]

    def _distance(self, pa, pb, floor: float) -> float:
        """The least signed distance between two members' parts, exact when it is below ``floor``; otherwise a
        lower bound that is at least ``floor`` (no query needed to know that)."""
        cands = [(math.dist(ca, cb) - ra - rb, (i, j)) for i, (ca, ra, _) in enumerate(pa)
                 for j, (cb, rb, _) in enumerate(pb)]
        lb = min(c[0] for c in cands)
        if lb - SLACK >= floor:
            return lb
        return least(cands, lambda ij: self._signed(pa[ij[0]][2](), pb[ij[1]][2]()))[0]

    def step(self, t: float, link_poses, held, human_xy) -> list:
        """``link_poses()``: robot -> link -> (p, q); ``held()``: robot -> (p, q) of its bin or None; ``human_xy``:
        human -> (x, y). Returns the events of this check (none between checks)."""
        self._n += 1
        if self._n % self.every:
            return []
        self.checks += 1
        lp, hd = link_poses(), held()
        objs = {m: self._parts(m, lp, hd, human_xy) for m in self.members if m in self.active}
        out: list = []
        for m, ob in objs.items():
            now = {z for z in self._zones_near(ob) if self._in_zone(ob, z)}
            out += [StationEntered(t=t, member=m, station=z) for z in sorted(now - self.inside[m])]
            out += [StationLeft(t=t, member=m, station=z) for z in sorted(self.inside[m] - now)]
            self.inside[m] = now
        for m in self.members:
            if m not in objs and self.inside[m]:
                out += [StationLeft(t=t, member=m, station=z) for z in sorted(self.inside[m])]
                self.inside[m] = set()
        for z in self.zones:
            occ = [m for m in self.members if z in self.inside[m]]
            for i, a in enumerate(occ):
                for b in occ[i + 1:]:
                    if (z, a, b) not in self._reported:
                        self._reported.add((z, a, b))
                        out.append(ZoneViolation(t=t, member=b, other=a, zone=z, depth=0.0))
        self._forget_left()
        for (a, b), sep in self.sep.items():
            if a not in objs or b not in objs:
                continue
            # a bound at or above both the separation and the least distance so far changes neither: no query
            d = self._distance(objs[a], objs[b], max(sep, self.min_distance[(a, b)]))
            self._separation(t, a, b, sep, d, out)
        self.violations += sum(isinstance(e, ZoneViolation) for e in out)
        return out

