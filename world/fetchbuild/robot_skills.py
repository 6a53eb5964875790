"""The PR2's skill in the fetch/build lab (001 section 3.1): fetch a kit from its station to its build-area slot.

The PR2 tracks the Ruckig segments of ``world.fetchbuild.motions.PR2Planner`` (its duration is its motions plus
the station's inspection time) and holds the kit with ``world.grasping``'s locked drive. It claims the station
first, and waits at the station's queue point while another member holds it (003 eq. 10).
"""

from __future__ import annotations

from typing import Iterator

from world.fetchbuild.motions import PR2Planner, phases_duration
from world.geometry import Pose2
from world.skills import SkillError, SkillHandle


class PR2Skills:
    """The PR2's fetch (a part of ``FetchBuildWorld``: it needs the scene, ``planner``, ``_q_cmd``, the stations'
    ``_g_acquire`` and ``_put_down``, and ``DispatchWorld``'s segment tracking). A skill is a generator that yields
    once a physics substep."""

    def _g_robot_fetch(self, h: SkillHandle, kit_id: int) -> Iterator:
        lab, plan = self.lab, self.planner
        kit = self.kits[kit_id]
        station = lab.station_of(kit_id)
        h.expected_s = phases_duration(PR2Planner(lab, sample=False).fetch(self._q_cmd, kit_id))
        stand = lab.robot_station_stand(kit_id)

        def go_queue():
            qp = Pose2(station.queue[0], station.queue[1], stand.yaw)
            yield from self._follow(h, self._bot, plan.base(self._q_cmd, qp, "to_queue"))

        yield from self._g_acquire(h, station.name, go_queue)
        yield from self._follow(h, self._bot, plan.base(self._q_cmd, stand, "to_station"))
        yield from self._follow(h, self._bot, plan.hold(self._q_cmd, station.inspection_s, "inspect"))
        p = kit.pose.p
        yield from self._run(h, self._bot, plan.pick(self._q_cmd, (float(p[0]), float(p[1]), float(p[2]))))
        if self._held is not kit:
            raise SkillError(f"did not hold kit {kit_id} after the grasp")
        yield from self._follow(h, self._bot, plan.base(self._q_cmd, lab.robot_slot_stand(kit_id), "to_build_area"))
        slot = lab.slot_center(kit_id)
        yield from self._run(h, self._bot, plan.place(self._q_cmd, slot))
        self._put_down(kit, slot, "fetched", h.member)
        yield from self._follow(h, self._bot, plan.base(self._q_cmd, lab.robot.home_pose(), "home"))
