"""A KUKA youBot-like mobile manipulator built from primitives, declared ManiSkill3-style (004 section IV.A: two
youBots, "mobile manipulator robots (height 65cm, weight 31.4 kg)").

``YouBot`` keeps what the pilot study needs of a youBot: the omnidirectional (mecanum) base as ManiSkill models
mobile bases (a fixed root link, prismatic x, prismatic y, revolute yaw), the base's 0.58 x 0.38 m footprint
(KUKA's datasheet) at 0.8 m/s (the datasheet's top speed), and the small arm reduced to a lift (0..0.30 m) and a
straight horizontal reach (0..0.30 m) ending in a suction pad that holds a part bin from above (the world holds it
with a locked drive, ``world.grasping``). Its highest shape is 0.65 m above the floor with the lift up, and its
links weigh 31.4 kg together: 004's two numbers. Accelerations and jerks are *chosen*, as are the arm's speeds
(the real arm's five revolute joints are not modelled; the lift and reach give the same pick-and-place reach).

It reuses ``world.robots.pr2``'s declaration (the same joint names, so its closed-form lift / reach IK, reach and
speed bounds apply) and ``world.robots.fetch``'s machinery (``build`` into a SAPIEN articulation).
"""

from __future__ import annotations

from world.robots.fetch import DriveConfig, Keyframe, LinkSpec, Shape, _j
from world.robots.pr2 import PR2

LIFT = 3  # active-joint indices (as PR2's TORSO and REACH)
REACH = 4


class YouBot(PR2):
    """Declarative youBot: links, joints, limits, keyframes, drives."""

    uid = "youbot"
    base_half = 0.29  # half the footprint's length (0.58 m); the width is 0.38 m
    base_half_width = 0.19
    tcp_link = "pad_link"

    links: tuple[LinkSpec, ...] = (
        LinkSpec("root", None, None, 0.1),
        LinkSpec("base_x_link", "root", _j("base_x", "prismatic", (0, 0, 0), "x", (-50, 50), 0.8, 0.5, 1.5, "base"), 0.1),
        LinkSpec("base_y_link", "base_x_link", _j("base_y", "prismatic", (0, 0, 0), "y", (-50, 50), 0.8, 0.5, 1.5, "base"), 0.1),
        LinkSpec("base_link", "base_y_link",
                 _j("base_yaw", "revolute", (0, 0, 0), "z", (-1000.0, 1000.0), 1.2, 1.2, 4.0, "base"), 20.0,
                 (Shape("box", (0.29, 0.19, 0.06), (0.0, 0.0, 0.09)),)),  # the base, 3 cm above the floor (wheels)
        LinkSpec("column_link", "base_link", _j("column_joint", "fixed", (0.15, 0.0, 0.15)), 3.0,
                 (Shape("box", (0.05, 0.05, 0.125), (0.0, 0.0, 0.125)),)),  # the arm's base, up to 0.40 m
        LinkSpec("torso_lift_link", "base_link",  # the arm's lift ("torso" as in PR2, for the shared IK)
                 _j("torso_lift_joint", "prismatic", (0.15, 0.0, 0.20), "z", (0.0, 0.30), 0.1, 0.3, 2.0, "torso"),
                 5.7, (Shape("box", (0.06, 0.06, 0.075), (0.0, 0.0, 0.075)),)),  # the shoulder: top 0.65 m at lift 0.30
        LinkSpec("reach_link", "torso_lift_link",
                 _j("reach_joint", "prismatic", (0.05, 0.0, 0.0), "x", (0.0, 0.30), 0.2, 0.5, 3.0, "arm"),
                 2.0, (Shape("box", (0.10, 0.03, 0.025), (-0.03, 0.0, 0.0)),)),  # the forearm, telescoping
        LinkSpec("pad_link", "reach_link", _j("pad_joint", "fixed", (0.12, 0.0, -0.03)), 0.4,
                 (Shape("box", (0.05, 0.04, 0.01), (0.0, 0.0, 0.01)),)),  # a suction pad above the TCP
    )

    controller_configs: dict[str, DriveConfig] = {
        "base": DriveConfig(stiffness=4e4, damping=4e2),
        "torso": DriveConfig(stiffness=4e4, damping=4e2),
        "arm": DriveConfig(stiffness=4e4, damping=4e2),
    }

    joint_names: tuple[str, ...] = tuple(l.joint.name for l in links if l.joint and l.joint.type != "fixed")

    keyframes: dict[str, Keyframe] = {"rest": Keyframe((0.0, 0.0, 0.0, 0.30, 0.0))}  # lift up, arm in: 0.65 m

    @classmethod
    def mass(cls) -> float:
        return float(sum(l.mass for l in cls.links))

    @classmethod
    def height(cls, lift: float | None = None) -> float:
        """The highest point of any shape above the floor, at ``lift`` (default: the lift's top)."""
        lift = cls.joint("torso_lift_joint").limits[1] if lift is None else lift
        z_of = {"root": 0.0, "base_x_link": 0.0, "base_y_link": 0.0, "base_link": 0.0}
        top = 0.0
        for l in cls.links:
            if l.joint is not None and l.name not in z_of:
                z_of[l.name] = z_of[l.parent] + l.joint.origin[2] + (lift if l.joint.name == "torso_lift_joint" else 0.0)
            for s in l.shapes:
                top = max(top, z_of[l.name] + s.pos[2] + s.size[2])
        return top


__all__ = ["YouBot", "LIFT", "REACH"]
