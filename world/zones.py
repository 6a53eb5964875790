"""Separation zones as solid FCL boxes: robot links never in the human's work area, the avatar never in the robot's.

``ZoneMonitor.step`` is called every physics step. It is exact and cheap by conservative advancement: after an
exact signed-distance query (FCL, every robot link shape and a held block against the human-area box; the
avatar's capsule against the robot-area box) it knows each member's clearance d, and no point of the robot can
move faster than ``Fetch``'s speed bound v (base speed + yaw and joint speeds times their lever arms), so the
next exact query is due only once v * elapsed could have used up d. A penetration is reported the step it is
detected, as a ``ZoneViolation`` event, once per entry.

Distances to FCL Halfspace / Plane segfault (DESIGN.md): the zones are boxes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import fcl
import numpy as np

from world.events import ZoneViolation
from world.fetch import Fetch, Shape
from world.lab import Lab

_Q_Z_TO_X = (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0)  # FCL capsules/cylinders run along z, SAPIEN's along x


def _qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def _qrot(q, v):
    w, x, y, z = q
    vx, vy, vz = v
    # v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    cx, cy, cz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx
    ccx, ccy, ccz = y * cz - z * cy, z * cx - x * cz, x * cy - y * cx
    return (vx + 2 * (w * cx + ccx), vy + 2 * (w * cy + ccy), vz + 2 * (w * cz + ccz))


def box_object(lo, hi) -> fcl.CollisionObject:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return fcl.CollisionObject(fcl.Box(*(hi - lo)), fcl.Transform((lo + hi) / 2))


def _geometry(shape: Shape):
    if shape.kind == "box":
        return fcl.Box(*(2 * np.asarray(shape.size))), shape.quat
    r, h = shape.size
    geom = fcl.Capsule(r, 2 * h) if shape.kind == "capsule" else fcl.Cylinder(r, 2 * h)
    return geom, _qmul(shape.quat, _Q_Z_TO_X)


@dataclass(frozen=True)
class Clearance:
    """Signed distance (m) from a member's body to the other member's area; negative inside it."""

    distance: float
    part: str


class ZoneMonitor:
    """FCL separation-zone checks for the Fetch (and what it holds) and the human avatar."""

    def __init__(self, lab: Lab, spec=Fetch):
        z = lab.zones
        self.human_area = box_object(z.human_area_min, z.human_area_max)
        self.robot_area = box_object(z.robot_area_min, z.robot_area_max)
        self._shapes = []  # (link name, fcl object, local pos, local quat)
        for link in spec.links:
            for s in link.shapes:
                geom, q = _geometry(s)
                self._shapes.append((link.name, fcl.CollisionObject(geom, fcl.Transform()), s.pos, q))
        self._block = fcl.CollisionObject(fcl.Box(lab.block_size, lab.block_size, lab.block_size), fcl.Transform())
        r, h = lab.human.radius, lab.human.height
        self._avatar_half = h / 2
        self._avatar = fcl.CollisionObject(fcl.Capsule(r, max(h - 2 * r, 0.0)), fcl.Transform())
        self.robot_speed_bound = spec.max_point_speed()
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
            wp = _qrot(q, lp)
            obj.setTransform(fcl.Transform(_qmul(q, lq), (p[0] + wp[0], p[1] + wp[1], p[2] + wp[2])))
            out.append((name, obj))
        if held_pose is not None:
            p, q = held_pose
            self._block.setTransform(fcl.Transform(tuple(q), tuple(p)))
            out.append(("held_block", self._block))
        return out

    def robot_clearance(self, link_poses, held_pose=None) -> tuple[Clearance, list[Clearance]]:
        """The robot's smallest signed distance to the human's area, and every part inside it."""
        best = Clearance(math.inf, "")
        inside = []
        for name, obj in self.robot_parts(link_poses, held_pose):
            d = self._signed(obj, self.human_area)
            if d < best.distance:
                best = Clearance(d, name)
            if d < 0:
                inside.append(Clearance(d, name))
        return best, inside

    def avatar_clearance(self, xy) -> Clearance:
        self._avatar.setTransform(fcl.Transform((float(xy[0]), float(xy[1]), self._avatar_half)))
        return Clearance(self._signed(self._avatar, self.robot_area), "avatar")

    # ---- every physics step -------------------------------------------------------------------------------
    def step(self, t: float, robot_poses, held_pose, avatar_xy) -> list[ZoneViolation]:
        """Check both members at sim time ``t``. ``robot_poses`` is a callable returning the link poses (it is
        only called when an exact query is due); ``held_pose`` likewise (or None)."""
        out: list[ZoneViolation] = []
        if t >= self._robot_due:
            best, inside = self.robot_clearance(robot_poses(), held_pose() if held_pose else None)
            self.robot_checks += 1
            self.min_robot_clearance = min(self.min_robot_clearance, best.distance)
            names = {c.part for c in inside}
            for c in inside:
                if ("robot", c.part) not in self._inside:
                    out.append(ZoneViolation(t, "robot", c.part, "human_area", -c.distance))
            self._update_inside("robot", names)
            self._robot_due = t + max(best.distance, 0.0) / self.robot_speed_bound
        if t >= self._avatar_due:
            c = self.avatar_clearance(avatar_xy)
            self.avatar_checks += 1
            self.min_avatar_clearance = min(self.min_avatar_clearance, c.distance)
            if c.distance < 0 and ("human", "avatar") not in self._inside:
                out.append(ZoneViolation(t, "human", "avatar", "robot_area", -c.distance))
            self._update_inside("human", {"avatar"} if c.distance < 0 else set())
            self._avatar_due = t + max(c.distance, 0.0) / self.avatar_speed_bound
        self.violations += len(out)
        return out

    def _update_inside(self, member: str, names: set[str]) -> None:
        self._inside = {k for k in self._inside if k[0] != member} | {(member, n) for n in names}

    def invalidate(self) -> None:
        """Force exact queries at the next step (after a teleport)."""
        self._robot_due = self._avatar_due = 0.0
