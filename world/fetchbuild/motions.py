"""The PR2's fetch motions in a fetch/build lab (001 section 3.1): the lift-and-reach arm of
``world.dispatch.motions`` on the PR2's torso and reach, within ``PR2``'s limits: drive to the station in line with
the kit, inspect, pick, drive to the kit's build-area slot, place, drive home. The same plan gives the world its
motions and the launcher its durations (``world.fetchbuild.durations``)."""

from __future__ import annotations

from world.dispatch.motions import LiftReachPlanner, phases_duration
from world.fetchbuild.lab import FetchBuildLab
from world.motion import RATE_HZ, Segment
from world.robots.pr2 import PR2, REACH, TORSO

__all__ = ["PR2Planner", "phases_duration"]


class PR2Planner(LiftReachPlanner):
    """The PR2's fetch motions in a fetch/build lab, as Ruckig segments within ``PR2``'s limits."""

    LIFT, REACH, LIFT_NAME = TORSO, REACH, "torso"
    MOVING = (TORSO, REACH)
    ALWAYS_SETTLE = True

    def __init__(self, lab: FetchBuildLab, spec=PR2, rate: float = RATE_HZ, sample: bool = True):
        super().__init__(lab, spec, rate, sample)

    def fetch(self, q, kit: int) -> list[tuple[str, list[Segment]]]:
        """The phases of a fetch of ``kit`` from ``q``: to_station, inspect, pick, to_build_area, place, home."""
        lab = self.lab
        return self.fetch_phases(q, ("to_station", "to_build_area"), lab.robot_station_stand(kit),
                                 lab.station_of(kit).inspection_s, lab.kit_home(kit), lab.robot_slot_stand(kit),
                                 lab.slot_center(kit), lab.robot.home_pose())
