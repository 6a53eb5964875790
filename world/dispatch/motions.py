"""A lift-and-reach robot's motions in a dispatch lab (001 section 3.1: the PR2; 004 section IV.A: the youBots):
Ruckig segments from rest to rest (``world.motion.Segment``) within the robot's limits. Its pad rides on a lift
(the PR2's torso, the youBot's lift) and a reach; the base faces what it works on, so a closed-form inverse
kinematics does: the lift sets the pad's height, the reach its distance ahead.

``LiftReachPlanner`` gives the arm's motions (pick a part, place it) and the phases of a fetch (to the part,
inspect, pick, to where it goes, place, home); a lab's planner subclasses it with its joints and its way of driving
(``move``). The same plans give the world its motions and the launcher its durations.
"""

from __future__ import annotations

import math

import numpy as np

from world.geometry import Pose2
from world.motion import RATE_HZ, Segment, SegmentPlanner, total_duration


class LiftReachPlanner(SegmentPlanner):
    """The arm of a lab's robot: ``LIFT`` and ``REACH`` are its joint indices, ``LIFT_NAME`` names the lift in errors;
    the carrying height clears every table by ``approach`` plus ``CARRY_MARGIN`` with a part in hand."""

    LIFT: int  # the lab's robot gives its joints (and MOVING = (LIFT, REACH))
    REACH: int
    LIFT_NAME = "lift"
    CARRY_MARGIN = 0.0
    ALWAYS_SETTLE = False  # hold the settle after a release even when the lab's settle_s is 0

    def __init__(self, lab, spec, rate: float = RATE_HZ, sample: bool = True):
        """``sample=False`` plans durations only: segments then hold just their start and goal."""
        super().__init__(spec, rate, sample)
        self.lab = lab
        self._fwd0, self._up0 = spec.tcp_offset()
        r = lab.robot
        top = max(t[3] for t in lab.tables())  # a held part clears every table by `approach`
        self.carry_lift = self.lift_for(top + lab.part.size[2] + r.grasp_clearance + r.approach + self.CARRY_MARGIN)

    # ---- inverse kinematics (closed form: the lift sets the height, the reach the distance) ---------------------
    def lift_for(self, tcp_z: float) -> float:
        z = tcp_z - self._up0
        lo, hi = self.lo[self.LIFT], self.hi[self.LIFT]
        if not (lo - 1e-9 <= z <= hi + 1e-9):
            raise ValueError(f"TCP height {tcp_z:.3f} m needs {self.LIFT_NAME} {z:.3f} m, outside {lo}..{hi}")
        return z

    def reach_for(self, forward: float) -> float:
        d = forward - self._fwd0
        lo, hi = self.lo[self.REACH], self.hi[self.REACH]
        if not (lo - 1e-9 <= d <= hi + 1e-9):
            raise ValueError(f"TCP {forward:.3f} m ahead needs reach {d:.3f} m, outside {lo}..{hi}")
        return d

    def grasp_z(self, part_center_z: float) -> float:
        """TCP height holding a part centred at ``part_center_z``."""
        return part_center_z + self.lab.part.size[2] / 2 + self.lab.robot.grasp_clearance

    def ready_q(self, base: Pose2) -> np.ndarray:
        """At ``base``, the lift at the carrying height, the arm in."""
        return np.array([base.x, base.y, base.yaw, self.carry_lift, 0.0])

    @staticmethod
    def _forward(q, xy) -> float:
        """How far ahead of the base ``xy`` lies (the base faces it: stands are aligned with parts)."""
        return (xy[0] - q[0]) * math.cos(q[2]) + (xy[1] - q[1]) * math.sin(q[2])

    # ---- the arm -------------------------------------------------------------------------------------------------
    def _arm(self, q, center, forward_target, down_action: str, up_name: str, settle: float | None = None) -> list[Segment]:
        """Reach out over ``center`` (the pad ``forward_target`` ahead), come down (``down_action``), settle
        (``settle`` s, if given), go up by ``approach``, reach back in at the carrying height."""
        r, LIFT, REACH = self.lab.robot, self.LIFT, self.REACH
        q = np.asarray(q, float)
        g = self.grasp_z(center[2])
        over = q.copy()
        over[LIFT], over[REACH] = self.lift_for(g + r.approach), self.reach_for(self._forward(q, forward_target))
        segs = [self.joints(q, over, "reach_out")]
        down = over.copy()
        down[LIFT] = self.lift_for(g)
        segs.append(self.joints(over, down, "grasp" if down_action == "attach" else "lower", action=down_action))
        if settle is not None and (settle > 0 or self.ALWAYS_SETTLE):
            segs.append(self.hold(down, settle, "settle"))
        up = down.copy()
        up[LIFT] = self.lift_for(g + r.approach)
        segs.append(self.joints(down, up, up_name))
        carry = up.copy()
        carry[LIFT], carry[REACH] = self.carry_lift, 0.0
        segs.append(self.joints(up, carry, "reach_in"))
        return segs

    def pick(self, q, part_center) -> list[Segment]:
        """Reach over the part, come down onto it (attach), lift it, reach back in."""
        return self._arm(q, part_center, part_center, "attach", "lift")

    def place(self, q, target) -> list[Segment]:
        """Reach out over ``target`` (where the part's centre comes to rest), lower it (release), settle, rise,
        reach back in."""
        lifted = (target[0], target[1], target[2] + self.lab.robot.place_drop)
        return self._arm(q, lifted, target, "release", "rise", self.lab.robot.settle_s)

    # ---- a whole fetch -----------------------------------------------------------------------------------------
    def move(self, q, goal: Pose2, name: str) -> list[Segment]:
        """The base's way to ``goal`` (straight by default)."""
        return [self.base(q, goal, name)]

    def fetch_phases(self, q, names: tuple[str, str], stand: Pose2, inspection_s: float, part_center, drop: Pose2,
                     place_at, home: Pose2) -> list[tuple[str, list[Segment]]]:
        """The phases of a fetch from ``q``: ``names[0]`` (to the stand at the part), inspect, pick, ``names[1]``
        (to the stand where it goes), place, home."""
        go, bring = names
        phases = [(go, self.move(q, stand, go))]
        at = phases[-1][1][-1].goal
        phases.append(("inspect", [self.hold(at, inspection_s, "inspect")]))
        phases.append(("pick", self.pick(at, part_center)))
        phases.append((bring, self.move(phases[-1][1][-1].goal, drop, bring)))
        phases.append(("place", self.place(phases[-1][1][-1].goal, place_at)))
        phases.append(("home", self.move(phases[-1][1][-1].goal, home, "home")))
        return phases


def phases_duration(phases) -> float:
    return float(sum(total_duration(segs) for _, segs in phases))
