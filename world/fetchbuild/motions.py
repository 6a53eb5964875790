"""The PR2's fetch motions in a fetch/build lab (001 section 3.1): Ruckig segments from rest to rest
(``world.motion.Segment``) within ``PR2``'s limits: drive to the station in line with the kit, inspect, pick,
drive to the kit's build-area slot, place, drive home. The same plan gives the world its motions and the
launcher its durations (``world.fetchbuild.durations``)."""

from __future__ import annotations

import math

import numpy as np

from world.fetchbuild.lab import FetchBuildLab
from world.geometry import Pose2
from world.motion import Segment, SegmentPlanner, total_duration
from world.robots.pr2 import PR2, REACH, TORSO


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
