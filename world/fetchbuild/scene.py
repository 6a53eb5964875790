"""The fetch/build lab's scene in SAPIEN (001 Fig. 2), and reading the world back from physics.

``FetchBuildScene`` is the part of ``FetchBuildWorld`` that builds the scene with ``world.dispatch.scene`` (the
fetching stations, the build area, the build stations, eight part kits, the PR2 and the humans' avatars) and reads
it: each kit's state (at_station | carried | fetched | building | built), who is where, and a pose snapshot for
publishing.
"""

from __future__ import annotations

from dataclasses import dataclass

import msgspec

from world.dispatch.scene import REST_TOL, SLOT_TOL, Part, rests_at
from world.dispatch.world import Bot
from world.geometry import pose7
from world.robots.fetch import FetchRobot
from world.robots.pr2 import PR2

__all__ = ["FetchBuildPoses", "FetchBuildScene", "Kit", "KIT_STATES", "REST_TOL", "SLOT_TOL"]
KIT_STATES = ("at_station", "carried", "fetched", "building", "built")


class FetchBuildPoses(msgspec.Struct, frozen=True):
    """A snapshot for publishing. Kit poses are [x, y, z, qw, qx, qy, qz]."""

    t: float
    robot_qpos: list[float]
    robot_base: list[float]  # x, y, yaw
    humans: dict[str, list[float]]  # name -> x, y, heading
    kits: dict[int, list[float]]
    held: dict[str, int]  # member -> the kit it carries


@dataclass
class Kit(Part):
    state: str = "at_station"
    by: str = ""  # who fetched / built it
    station: str = ""  # where it was built


class FetchBuildScene:
    """Builds the lab's scene and reads it (a part of ``FetchBuildWorld``: it needs ``lab``, ``h``, ``_rng``,
    ``planner``, the members' names and ``_runs``)."""

    def _build_scene(self) -> None:
        """CPU PhysX, no rendering: the tables, the eight kits (the seed jitters them), the PR2, the avatars."""
        lab = self.lab
        self._new_scene()
        self.kits: dict[int, Kit] = self.parts
        for k in lab.kits:
            pre = k in lab.prefetched
            xyz = lab.slot_center(k) if pre else lab.kit_home(k)
            yaw = lab.build_area.robot_yaw if pre else lab.station_of(k).front_yaw
            ent, body = self._add_part(f"kit{k}", xyz, yaw)
            self.kits[k] = Kit(k, ent, body, "fetched" if pre else "at_station", by="prefetched" if pre else "")
        robot: FetchRobot = PR2.build(self.scene, name="pr2")
        q = self.planner.ready_q(lab.robot.home_pose())
        robot.set_qpos(q)
        self.bots[self.robot_name] = Bot(self.robot_name, robot, robot.links[PR2.tcp_link], q)
        for name in self.human_names:
            spec = self._spec[name]
            self.avatars[name] = self._add_avatar(name, spec.start, lab.build_station(spec.build_station).front_yaw)

    # ---- the PR2 (the world's one robot) ---------------------------------------------------------------------------
    @property
    def _bot(self) -> Bot:
        return self.bots[self.robot_name]

    @property
    def robot(self) -> FetchRobot:
        return self._bot.robot

    @property
    def _held(self) -> Kit | None:
        return self._bot.held

    @property
    def _driving(self) -> bool:
        return self._bot.driving

    @property
    def _q_cmd(self):
        return self._bot.q

    @_q_cmd.setter
    def _q_cmd(self, q) -> None:
        self._bot.q = q

    def _robot_link_poses(self) -> dict:
        return self._link_poses(self._bot)

    def _build_station_names(self) -> set[str]:
        return {s.name for s in self.lab.build_stations}

    def kit_state(self) -> dict[int, str]:
        return {k: kit.state for k, kit in self.kits.items()}

    def kit_reservations(self) -> dict[int, str]:
        """Kits a running skill is about to move or moves: kit -> member."""
        return self.part_reservations()

    def member_xy(self, member: str) -> tuple[float, float]:
        if member == self.robot_name:
            return float(self._q_cmd[0]), float(self._q_cmd[1])
        return self.avatars[member].xy

    def poses(self) -> FetchBuildPoses:
        q = self.robot.qpos()
        held = {self.robot_name: self._held.id} if self._held else {}
        held.update({n: av.carrying.id for n, av in self.avatars.items() if av.carrying is not None})
        return FetchBuildPoses(
            t=self.t, robot_qpos=[float(v) for v in q], robot_base=[float(q[0]), float(q[1]), float(q[2])],
            humans={n: [float(av.xy[0]), float(av.xy[1]), float(av.heading)] for n, av in self.avatars.items()},
            kits={k: pose7(kit.pose) for k, kit in self.kits.items()}, held=held)

    def published_poses(self):
        snap = self.poses()
        bodies = [(self.robot_name, *snap.robot_base)]
        bodies += [(n, hx, hy, hh) for n, (hx, hy, hh) in snap.humans.items()]
        return bodies, snap.kits

    def _rests_at(self, kit: Kit, center, tol: float = SLOT_TOL) -> bool:
        return rests_at(kit, center, tol)
