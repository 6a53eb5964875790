"""The youBots' motions in the pilot lab (004 section IV.A): the lift-and-reach arm of ``world.dispatch.motions`` on
the youBot's lift and reach, within ``YouBot``'s limits. A fetch: drive to the bin's shelf stand (along the lab's
route), inspect, pick, drive to the bin's drop at its kit's bench, place, drive home (north of the benches, out of
every zone, so that a robot waiting never stands where another member works). A build step (Burra): drive to the
bench's build stand, then ``build_strokes`` pick-and-press strokes of the arm over the bench. The same plans give
the world its motions and the launcher the planner's durations (``world.pilot.durations``)."""

from __future__ import annotations

import numpy as np

from world.dispatch.motions import LiftReachPlanner, phases_duration
from world.geometry import Pose2
from world.motion import RATE_HZ, Segment
from world.pilot.lab import PilotLab
from world.robots.youbot import LIFT, REACH, YouBot

__all__ = ["YouBotPlanner", "phases_duration"]


class YouBotPlanner(LiftReachPlanner):
    LIFT, REACH = LIFT, REACH
    MOVING = (LIFT, REACH)
    CARRY_MARGIN = 0.02

    def __init__(self, lab: PilotLab, spec=YouBot, rate: float = RATE_HZ, sample: bool = True):
        super().__init__(lab, spec, rate, sample)

    def drive(self, q, goal: Pose2, name: str) -> list[Segment]:
        """Along the lab's route to ``goal``: the base turns to the goal's heading on the first leg and keeps it."""
        segs, q = [], np.asarray(q, float)
        pts = self.lab.route((q[0], q[1]), (goal.x, goal.y))
        for p in pts or [(goal.x, goal.y)]:
            seg = self.base(q, Pose2(p[0], p[1], goal.yaw), name)
            segs.append(seg)
            q = seg.goal
        return segs

    move = drive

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
        return self.fetch_phases(q, ("to_shelf", "to_bench"), lab.robot_shelf_stand(b), lab.shelf.inspection_s,
                                 lab.bin_home(b), lab.robot_drop_stand(b // 10, b), lab.drop_place(b), home)

    def build(self, q, kit: int) -> list[tuple[str, list[Segment]]]:
        phases = [("to_bench", self.drive(q, self.lab.robot_build_stand(kit), "to_bench"))]
        phases.append(("build", self.build_strokes(phases[-1][1][-1].goal, kit)))
        return phases
