"""Planar poses and the small quaternion helpers both labs use (quaternions are (w, x, y, z), as in SAPIEN)."""

from __future__ import annotations

import math

import msgspec

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


class Pose2(msgspec.Struct, frozen=True):
    """A planar pose: position and heading (yaw about +z, 0 = facing +x)."""

    x: float
    y: float
    yaw: float

    def forward(self) -> Vec2:
        return (math.cos(self.yaw), math.sin(self.yaw))

    def lateral(self) -> Vec2:
        """Unit vector to the left of the heading."""
        return (-math.sin(self.yaw), math.cos(self.yaw))


def qmul(a, b) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def qrot(q, v) -> Vec3:
    w, x, y, z = q
    vx, vy, vz = v
    # v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    cx, cy, cz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx
    ccx, ccy, ccz = y * cz - z * cy, z * cx - x * cz, x * cy - y * cx
    return (vx + 2 * (w * cx + ccx), vy + 2 * (w * cy + ccy), vz + 2 * (w * cz + ccz))


def yaw_quat(yaw: float) -> list[float]:
    """The quaternion of a turn by ``yaw`` about +z."""
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def pose7(p) -> list[float]:
    """A SAPIEN pose as [x, y, z, qw, qx, qy, qz]."""
    return [float(v) for v in (*p.p, *p.q)]
