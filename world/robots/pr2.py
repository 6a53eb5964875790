"""A PR2-like fetching robot built from primitives, declared ManiSkill3-style.

``PR2`` declares the links (collision boxes only), the joints and limits, a rest keyframe and the drives. It
keeps what the fetch task needs of a PR2: the holonomic base (prismatic x, prismatic y, revolute yaw root joints
with a fixed root link, as ManiSkill models mobile bases), the 0.668 m square footprint, the telescoping torso
lift (0..0.33 m at 0.013 m/s, the PR2's real torso speed), and one arm reduced to a straight horizontal reach
(0..0.8 m) ending in a suction pad that holds a kit from above (the world holds it with a locked drive). The
base's 0.5 m/s, 0.3 m/s^2 is *chosen* (a PR2 running its navigation stack indoors; the hardware allows 1 m/s),
as are all accelerations and jerks.

It reuses ``world.robots.fetch``'s declarative machinery (shapes, joint specs, ``build`` into a SAPIEN articulation,
the ``FetchRobot`` handle); SAPIEN is imported only by ``build``. Its fetch motions are
``world.fetchbuild.motions.PR2Planner``.
"""

from __future__ import annotations

import math

from world.robots.fetch import DriveConfig, Fetch, Keyframe, LinkSpec, Shape, _j

TORSO = 3
REACH = 4


class PR2(Fetch):
    """Declarative PR2 (fetch-only): links, joints, limits, keyframes, drives."""

    uid = "pr2"
    base_half = 0.334  # the base's footprint is 0.668 m square
    tcp_link = "pad_link"  # the TCP is the pad's underside

    links: tuple[LinkSpec, ...] = (
        LinkSpec("root", None, None, 1.0),
        LinkSpec("base_x_link", "root", _j("base_x", "prismatic", (0, 0, 0), "x", (-50, 50), 0.5, 0.3, 1.0, "base"), 1.0),
        LinkSpec("base_y_link", "base_x_link", _j("base_y", "prismatic", (0, 0, 0), "y", (-50, 50), 0.5, 0.3, 1.0, "base"), 1.0),
        LinkSpec("base_link", "base_y_link",
                 _j("base_yaw", "revolute", (0, 0, 0), "z", (-1000.0, 1000.0), 0.8, 0.8, 3.0, "base"), 120.0,
                 (Shape("box", (0.334, 0.334, 0.15), (0.0, 0.0, 0.2)),  # the base, 5 cm above the floor
                  Shape("box", (0.12, 0.17, 0.4), (-0.05, 0.0, 0.75)))),  # the fixed torso column
        LinkSpec("torso_lift_link", "base_link",
                 _j("torso_lift_joint", "prismatic", (-0.05, 0.0, 0.739675), "z", (0.0, 0.33), 0.013, 0.05, 0.5, "torso"),
                 20.0, (Shape("box", (0.12, 0.25, 0.08), (0.0, 0.0, 0.25)),)),  # the shoulders
        LinkSpec("head_link", "torso_lift_link", _j("head_joint", "fixed", (0.0, 0.0, 0.45)), 3.0,
                 (Shape("box", (0.1, 0.12, 0.1)),)),
        LinkSpec("reach_link", "torso_lift_link",
                 _j("reach_joint", "prismatic", (0.15, 0.0, 0.0), "x", (0.0, 0.8), 0.3, 0.5, 3.0, "arm"),
                 3.0, (Shape("box", (0.2, 0.04, 0.03), (-0.05, 0.0, 0.0)),)),  # the arm, telescoping
        LinkSpec("pad_link", "reach_link", _j("pad_joint", "fixed", (0.15, 0.0, -0.03)), 0.5,
                 (Shape("box", (0.08, 0.06, 0.01), (0.0, 0.0, 0.01)),)),  # a suction pad above the TCP
    )

    controller_configs: dict[str, DriveConfig] = {
        "base": DriveConfig(stiffness=4e4, damping=4e2),
        "torso": DriveConfig(stiffness=4e4, damping=4e2),
        "arm": DriveConfig(stiffness=4e4, damping=4e2),
    }

    # Active joints: base_x, base_y, base_yaw, torso, reach.
    joint_names: tuple[str, ...] = tuple(l.joint.name for l in links if l.joint and l.joint.type != "fixed")

    keyframes: dict[str, Keyframe] = {"rest": Keyframe((0.0, 0.0, 0.0, 0.0, 0.0))}  # torso down, arm in

    @classmethod
    def tcp_offset(cls) -> tuple[float, float]:
        """(forward, up) of the TCP from the base's origin with torso and reach at zero."""
        t, r, p = (cls.joint(n).origin for n in ("torso_lift_joint", "reach_joint", "pad_joint"))
        return t[0] + r[0] + p[0], t[2] + r[2] + p[2]

    @classmethod
    def horizontal_reach(cls, held_depth: float = 0.0) -> float:
        """A bound on the horizontal distance from the base's centre to any robot shape (or a held kit)."""
        fwd, _ = cls.tcp_offset()
        arm = fwd + cls.joint("reach_joint").limits[1] + max(0.08, held_depth / 2)
        return max(math.hypot(cls.base_half, cls.base_half), arm)

    @classmethod
    def max_point_speed(cls, held_depth: float = 0.3) -> float:
        """A bound (m/s) on any point's speed with every joint at its velocity limit; 25 % for tracking error."""
        v = cls.joint("base_x").velocity + cls.joint("base_yaw").velocity * cls.horizontal_reach(held_depth)
        v += cls.joint("torso_lift_joint").velocity + cls.joint("reach_joint").velocity
        return 1.25 * v
