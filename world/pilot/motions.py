"""The youBots' motions in the pilot lab (004 section IV.A): Ruckig segments from rest to rest
(``world.motion.Segment``) within ``YouBot``'s limits. A fetch: drive to the bin's shelf stand (along the lab's
route), inspect, pick, drive to the bin's drop at its kit's bench, place, drive home (north of the benches, out of
every zone, so that a robot waiting never stands where another member works). A build step (Burra): drive to the bench's
build stand, then ``build_strokes`` pick-and-press strokes of the arm over the bench. The same plans give the world
its motions and the launcher the planner's durations (``world.pilot.durations``)."""

from __future__ import annotations

import math

import numpy as np

from world.geometry import Pose2
from world.motion import Segment, SegmentPlanner, total_duration
from world.pilot.lab import PilotLab
from world.robots.youbot import LIFT, REACH, YouBot


class YouBotPlanner(SegmentPlanner):
    MOVING = (LIFT, REACH)

    def __init__(self, lab: PilotLab, spec=YouBot, rate: float = 250.0, sample: bool = True):
        super().__init__(spec, rate, sample)
        self.lab = lab
        self._fwd0, self._up0 = spec.tcp_offset()
        r = lab.robot
        top = max(t[3] for t in lab.tables())
        self.carry_lift = self.lift_for(top + lab.bin.size[2] + r.grasp_clearance + r.approach + 0.02)

    # ---- closed-form IK: the lift sets the height, the reach the distance -----------------------------------------
    def lift_for(self, tcp_z: float) -> float:
        z = tcp_z - self._up0
        lo, hi = self.lo[LIFT], self.hi[LIFT]
        if not (lo - 1e-9 <= z <= hi + 1e-9):
            raise ValueError(f"TCP height {tcp_z:.3f} m needs lift {z:.3f} m, outside {lo}..{hi}")
        return z

    def reach_for(self, forward: float) -> float:
        d = forward - self._fwd0
        lo, hi = self.lo[REACH], self.hi[REACH]
        if not (lo - 1e-9 <= d <= hi + 1e-9):
            raise ValueError(f"TCP {forward:.3f} m ahead needs reach {d:.3f} m, outside {lo}..{hi}")
        return d

    def grasp_z(self, bin_center_z: float) -> float:
        return bin_center_z + self.lab.bin.size[2] / 2 + self.lab.robot.grasp_clearance

    def ready_q(self, base: Pose2) -> np.ndarray:
        return np.array([base.x, base.y, base.yaw, self.carry_lift, 0.0])

    @staticmethod
    def _forward(q, xy) -> float:
        return (xy[0] - q[0]) * math.cos(q[2]) + (xy[1] - q[1]) * math.sin(q[2])

    # ---- motions ---------------------------------------------------------------------------------------------------
    def drive(self, q, goal: Pose2, name: str) -> list[Segment]:
        """Along the lab's route to ``goal``: the base turns to the goal's heading on the first leg and keeps it."""
        segs, q = [], np.asarray(q, float)
        pts = self.lab.route((q[0], q[1]), (goal.x, goal.y))
        for k, p in enumerate(pts or [(goal.x, goal.y)]):
            seg = self.base(q, Pose2(p[0], p[1], goal.yaw), name)
            segs.append(seg)
            q = seg.goal
        return segs

    def _arm(self, q, center, forward_target, down_action: str, up_name: str, settle: float = 0.0) -> list[Segment]:
        r = self.lab.robot
        q = np.asarray(q, float)
        g = self.grasp_z(center[2])
        over = q.copy()
        over[LIFT], over[REACH] = self.lift_for(g + r.approach), self.reach_for(self._forward(q, forward_target))
        segs = [self.joints(q, over, "reach_out")]
        down = over.copy()
        down[LIFT] = self.lift_for(g)
        segs.append(self.joints(over, down, "grasp" if down_action == "attach" else "lower", action=down_action))
        if settle > 0:
            segs.append(self.hold(down, settle, "settle"))
        up = down.copy()
        up[LIFT] = self.lift_for(g + r.approach)
        segs.append(self.joints(down, up, up_name))
        carry = up.copy()
        carry[LIFT], carry[REACH] = self.carry_lift, 0.0
        segs.append(self.joints(up, carry, "reach_in"))
        return segs

    def pick(self, q, bin_center) -> list[Segment]:
        return self._arm(q, bin_center, bin_center, "attach", "lift")

    def place(self, q, target) -> list[Segment]:
        lifted = (target[0], target[1], target[2] + self.lab.robot.place_drop)
        return self._arm(q, lifted, target, "release", "rise", self.lab.robot.settle_s)

    def build_strokes(self, q, kit: int) -> list[Segment]:
        """Burra's work on a step: ``build_strokes`` strokes of the pad down onto the kit on the bench and up."""
        lab = self.lab
        be = lab.bench(kit)
        q = np.asarray(q, float)
        surface = be.height + 0.04  # the kit's top on the bench
        segs = []
        for k in range(lab.robot.build_strokes):
            lateral = (k % 3 - 1) * 0.08
            target = (be.center[0] + lateral, be.center[1])
            over = q.copy()
            over[LIFT], over[REACH] = self.lift_for(surface + 0.08), self.reach_for(
                max(self._fwd0, min(self._forward(q, target), self._fwd0 + 0.29)))
            segs.append(self.joints(q, over, "reach_over"))
            press = over.copy()
            press[LIFT] = self.lift_for(surface + 0.005)
            segs.append(self.joints(over, press, "press"))
            segs.append(self.joints(press, over, "lift"))
            q = over
        home = q.copy()
        home[LIFT], home[REACH] = self.carry_lift, 0.0
        segs.append(self.joints(q, home, "reach_in"))
        return segs

    # ---- whole skills, for durations --------------------------------------------------------------------------------
    def fetch(self, q, b: int, home: Pose2) -> list[tuple[str, list[Segment]]]:
        lab = self.lab
        kit = b // 10
        phases = [("to_shelf", self.drive(q, lab.robot_shelf_stand(b), "to_shelf"))]
        at = phases[-1][1][-1].goal
        phases.append(("inspect", [self.hold(at, lab.shelf.inspection_s, "inspect")]))
        phases.append(("pick", self.pick(at, lab.bin_home(b))))
        phases.append(("to_bench", self.drive(phases[-1][1][-1].goal, lab.robot_drop_stand(kit, b), "to_bench")))
        phases.append(("place", self.place(phases[-1][1][-1].goal, lab.drop_place(b))))
        phases.append(("home", self.drive(phases[-1][1][-1].goal, home, "home")))
        return phases

    def build(self, q, kit: int) -> list[tuple[str, list[Segment]]]:
        phases = [("to_bench", self.drive(q, self.lab.robot_build_stand(kit), "to_bench"))]
        phases.append(("build", self.build_strokes(phases[-1][1][-1].goal, kit)))
        return phases


def phases_duration(phases) -> float:
    return float(sum(total_duration(segs) for _, segs in phases))
