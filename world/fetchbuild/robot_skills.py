"""The PR2's skill in the fetch/build lab (001 section 3.1): fetch a kit from its station to its build-area slot.

The PR2 tracks the Ruckig segments of ``world.fetchbuild.motions.PR2Planner`` (its duration is its motions plus
the station's inspection time) and holds the kit with ``world.grasping``'s locked drive. It claims the station
first, and waits at the station's queue point while another member holds it (003 eq. 10).
"""

from __future__ import annotations

import math
from typing import Iterator

import numpy as np

from world.fetchbuild.motions import PR2Planner, phases_duration
from world.geometry import Pose2
from world.grasping import hold, let_go, offset_in
from world.motion import Segment
from world.skills import SkillError, SkillHandle


class PR2Skills:
    """The PR2's fetch (a part of ``FetchBuildWorld``: it needs the scene, ``planner``, ``_q_cmd``, the stations'
    ``_g_acquire`` and ``_put_down``). A skill is a generator that yields once a physics substep."""

    def _follow(self, h: SkillHandle, seg: Segment) -> Iterator:
        """Track one segment: targets for the end of each coming substep."""
        h.phase = seg.name
        idx = seg.indices
        self._driving = any(i in idx for i in (0, 1, 2))
        for k in range(1, seg.steps + 1):
            self.robot.set_targets(seg.q[k], seg.qd[k], idx)
            yield
        if idx:
            self.robot.set_targets(seg.goal, np.zeros(len(seg.goal)), idx)
        self._q_cmd = np.array(seg.goal)
        self._driving = False
        if seg.action == "attach":
            self._attach(h.args["kit"])
        elif seg.action == "release":
            self._detach()

    def _run(self, h, segs) -> Iterator:
        for seg in segs:
            yield from self._follow(h, seg)

    def _attach(self, kit_id: int) -> None:
        kit = self.kits[kit_id]
        rel = offset_in(self._pad, kit.entity)
        want = -(self.lab.kit.size[2] / 2 + self.lab.robot.grasp_clearance)  # the kit's centre below the pad
        miss = math.hypot(rel.p[0], rel.p[1], rel.p[2] - want)
        if miss > 0.02:
            raise SkillError(f"the pad missed kit {kit_id} by {miss:.3f} m")
        self._grip, self._held = hold(self.scene, self._pad, kit.entity, kit.body, rel), kit
        kit.state = "carried"

    def _detach(self) -> None:
        if self._held is None:
            return
        let_go(self._grip)
        self._grip = self._held = None

    def _g_robot_fetch(self, h: SkillHandle, kit_id: int) -> Iterator:
        lab, plan = self.lab, self.planner
        kit = self.kits[kit_id]
        station = lab.station_of(kit_id)
        h.expected_s = phases_duration(PR2Planner(lab, sample=False).fetch(self._q_cmd, kit_id))
        stand = lab.robot_station_stand(kit_id)

        def go_queue():
            qp = Pose2(station.queue[0], station.queue[1], stand.yaw)
            yield from self._follow(h, plan.base(self._q_cmd, qp, "to_queue"))

        yield from self._g_acquire(h, station.name, go_queue)
        yield from self._follow(h, plan.base(self._q_cmd, stand, "to_station"))
        yield from self._follow(h, plan.hold(self._q_cmd, station.inspection_s, "inspect"))
        p = kit.pose.p
        yield from self._run(h, plan.pick(self._q_cmd, (float(p[0]), float(p[1]), float(p[2]))))
        if self._held is not kit:
            raise SkillError(f"did not hold kit {kit_id} after the grasp")
        yield from self._follow(h, plan.base(self._q_cmd, lab.robot_slot_stand(kit_id), "to_build_area"))
        slot = lab.slot_center(kit_id)
        yield from self._run(h, plan.place(self._q_cmd, slot))
        self._put_down(kit, slot, "fetched", h.member)
        yield from self._follow(h, plan.base(self._q_cmd, lab.robot.home_pose(), "home"))
