"""A PR2-like fetching robot built from primitives, declared ManiSkill3-style, and its fetch motions (Ruckig).

``PR2`` declares the links (collision boxes only), the joints and limits, a rest keyframe and the drives. It
keeps what the fetch task needs of a PR2: the holonomic base (prismatic x, prismatic y, revolute yaw root joints
with a fixed root link, as ManiSkill models mobile bases), the 0.668 m square footprint, the telescoping torso
lift (0..0.33 m at 0.013 m/s, the PR2's real torso speed), and one arm reduced to a straight horizontal reach
(0..0.8 m) ending in a suction pad that holds a kit from above (the world holds it with a locked drive). The
base's 0.5 m/s, 0.3 m/s^2 is *chosen* (a PR2 running its navigation stack indoors; the hardware allows 1 m/s),
as are all accelerations and jerks.

It reuses ``world.fetch``'s declarative machinery (shapes, joint specs, ``build`` into a SAPIEN articulation,
the ``FetchRobot`` handle); SAPIEN is imported only by ``build``.

``PR2Planner`` plans a fetch as Ruckig segments from rest to rest (``world.motion.Segment``): drive to the
station in line with the kit, inspect, pick, drive to the kit's build-area slot, place, drive home. The same
plan gives the world its motions and the planner its durations (``world.fetchbuild_durations``).
"""

from __future__ import annotations

import math

import numpy as np

from world.fetch import DriveConfig, Fetch, Keyframe, LinkSpec, Shape, _j
from world.fetchbuild_lab import FetchBuildLab
from world.lab import Pose2
from world.motion import Segment, SegmentPlanner, total_duration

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


class PR2Planner(SegmentPlanner):
    """The PR2's fetch motions in a fetch/build lab, as Ruckig segments within ``PR2``'s limits."""

    MOVING = (TORSO, REACH)

    def __init__(self, lab: FetchBuildLab, spec=PR2, rate: float = 250.0, sample: bool = True):
        """``sample=False`` plans durations only: segments then hold just their start and goal."""
        super().__init__(spec, rate, sample)
        self.lab = lab
        self._fwd0, self._up0 = spec.tcp_offset()
        kh = lab.kit.size[2]
        r = lab.robot
        top = max(t[3] for t in lab.tables())  # a held kit clears every table by `approach`
        self.carry_torso = self.torso_for(top + kh + r.grasp_clearance + r.approach)

    # ---- inverse kinematics (closed form: the torso sets the height, the reach the distance) -------------------
    def torso_for(self, tcp_z: float) -> float:
        z = tcp_z - self._up0
        lo, hi = self.lo[TORSO], self.hi[TORSO]
        if not (lo - 1e-9 <= z <= hi + 1e-9):
            raise ValueError(f"TCP height {tcp_z:.3f} m needs torso {z:.3f} m, outside {lo}..{hi}")
        return z

    def reach_for(self, forward: float) -> float:
        d = forward - self._fwd0
        lo, hi = self.lo[REACH], self.hi[REACH]
        if not (lo - 1e-9 <= d <= hi + 1e-9):
            raise ValueError(f"TCP {forward:.3f} m ahead needs reach {d:.3f} m, outside {lo}..{hi}")
        return d

    def grasp_z(self, kit_center_z: float) -> float:
        """TCP height holding a kit centred at ``kit_center_z``."""
        return kit_center_z + self.lab.kit.size[2] / 2 + self.lab.robot.grasp_clearance

    def ready_q(self, base: Pose2) -> np.ndarray:
        """At ``base``, torso at the carrying height, arm in."""
        return np.array([base.x, base.y, base.yaw, self.carry_torso, 0.0])

    # ---- skills --------------------------------------------------------------------------------------------------
    def _forward(self, q, target_xy) -> float:
        """How far ahead of the base ``target_xy`` lies (the base faces it: stands are aligned with kits)."""
        return (target_xy[0] - q[0]) * math.cos(q[2]) + (target_xy[1] - q[1]) * math.sin(q[2])

    def pick(self, q, kit_center) -> list[Segment]:
        """Reach over the kit, come down onto it (attach), lift it, reach back in."""
        r = self.lab.robot
        g = self.grasp_z(kit_center[2])
        q = np.asarray(q, float)
        over = q.copy()
        over[TORSO], over[REACH] = self.torso_for(g + r.approach), self.reach_for(self._forward(q, kit_center))
        segs = [self.joints(q, over, "reach_out")]
        down = over.copy()
        down[TORSO] = self.torso_for(g)
        segs.append(self.joints(over, down, "grasp", action="attach"))
        up = down.copy()
        up[TORSO] = self.torso_for(g + r.approach)
        segs.append(self.joints(down, up, "lift"))
        carry = up.copy()
        carry[TORSO], carry[REACH] = self.carry_torso, 0.0
        segs.append(self.joints(up, carry, "reach_in"))
        return segs

    def place(self, q, kit_target) -> list[Segment]:
        """Reach out over ``kit_target`` (where the kit's centre comes to rest), lower it (release), settle,
        rise, reach back in."""
        r = self.lab.robot
        g = self.grasp_z(kit_target[2] + r.place_drop)
        q = np.asarray(q, float)
        over = q.copy()
        over[TORSO], over[REACH] = self.torso_for(g + r.approach), self.reach_for(self._forward(q, kit_target))
        segs = [self.joints(q, over, "reach_out")]
        down = over.copy()
        down[TORSO] = self.torso_for(g)
        segs.append(self.joints(over, down, "lower", action="release"))
        segs.append(self.hold(down, r.settle_s, "settle"))
        up = down.copy()
        up[TORSO] = self.torso_for(g + r.approach)
        segs.append(self.joints(down, up, "rise"))
        carry = up.copy()
        carry[TORSO], carry[REACH] = self.carry_torso, 0.0
        segs.append(self.joints(up, carry, "reach_in"))
        return segs

    def fetch(self, q, kit: int) -> list[tuple[str, list[Segment]]]:
        """The phases of a fetch of ``kit`` from ``q``: to_station, inspect, pick, to_build_area, place, home."""
        lab = self.lab
        station = lab.station_of(kit)
        phases = [("to_station", [self.base(q, lab.robot_station_stand(kit), "to_station")])]
        at = phases[-1][1][-1].goal
        phases.append(("inspect", [self.hold(at, station.inspection_s, "inspect")]))
        phases.append(("pick", self.pick(at, lab.kit_home(kit))))
        phases.append(("to_build_area", [self.base(phases[-1][1][-1].goal, lab.robot_slot_stand(kit), "to_build_area")]))
        phases.append(("place", self.place(phases[-1][1][-1].goal, lab.slot_center(kit))))
        phases.append(("home", [self.base(phases[-1][1][-1].goal, lab.robot.home_pose(), "home")]))
        return phases


def phases_duration(phases) -> float:
    return float(sum(total_duration(segs) for _, segs in phases))
