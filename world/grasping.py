"""Holding a body: a robot's grip (a locked drive) and a human's hands (a kinematic carry), for both labs.

A grasped body is held to the robot's gripper link (the Fetch's TCP, the PR2's suction pad) by a drive whose
translation is locked and whose rotation a stiff slerp drive holds, at the pose it had in the link's frame at the
grasp; while held it does not collide with the robot (the robots' shared collision-group bit). A human carries
a body as a kinematic one, moved along ``lift_path``: straight up, across, straight down.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np

from world.robots.fetch import ROBOT_COLLISION_BIT


@dataclass
class Grip:
    """A body held by a robot link: the drive, and the body's pose in the link's frame at the grasp."""

    entity: object
    body: object
    drive: object
    rel: object  # sapien.Pose


def offset_in(link, entity):
    """``entity``'s pose in ``link``'s frame (a sapien.Pose)."""
    return link.entity_pose.inv() * entity.pose


def _robot_bit(body, on: bool) -> None:
    for s in body.collision_shapes:
        g = s.get_collision_groups()
        s.set_collision_groups([g[0], g[1], (g[2] | ROBOT_COLLISION_BIT) if on else (g[2] & ~ROBOT_COLLISION_BIT), g[3]])


def hold(scene, link, entity, body, rel) -> Grip:
    """Hold ``body`` (of ``entity``) to ``link`` at ``rel`` (its pose in the link's frame)."""
    import sapien

    _robot_bit(body, True)
    d = scene.create_drive(link, rel, body, sapien.Pose())
    d.set_limit_x(0, 0)
    d.set_limit_y(0, 0)
    d.set_limit_z(0, 0)
    d.set_drive_property_slerp(1e5, 1e3, 1e10, "acceleration")
    return Grip(entity, body, d, rel)


def let_go(grip: Grip) -> None:
    """Remove the grip's drive; the body collides with the robot again."""
    grip.entity.remove_component(grip.drive)
    _robot_bit(grip.body, False)


def lift_path(start, end, lift: float, n: int) -> Iterator[np.ndarray]:
    """``n`` points, evenly spaced along the way from ``start`` up to ``lift`` above the higher end, across, and
    down to ``end`` (the last point is ``end``)."""
    a = np.array(start, float)
    b = np.array(end, float)
    top = max(a[2], b[2]) + lift
    pts = [a, np.array([a[0], a[1], top]), np.array([b[0], b[1], top]), b]
    lens = np.array([np.linalg.norm(pts[i + 1] - pts[i]) for i in range(3)])
    total = float(lens.sum()) or 1.0
    for k in range(1, n + 1):
        s, i = total * k / n, 0
        while i < 2 and s > lens[i]:
            s -= lens[i]
            i += 1
        f = min(s / lens[i], 1.0) if lens[i] > 0 else 1.0
        yield pts[i] + f * (pts[i + 1] - pts[i])
