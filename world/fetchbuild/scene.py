"""The fetch/build lab's scene in SAPIEN (001 Fig. 2), and reading the world back from physics.

``FetchBuildScene`` is the part of ``FetchBuildWorld`` that builds the scene (CPU PhysX, collision shapes only, no
rendering: the fetching stations, the build area, the build stations, eight part kits, the PR2 and the humans'
avatars) and reads it: each kit's state (at_station | carried | fetched | building | built), who is where, and a
pose snapshot for publishing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import msgspec
import sapien

from world.avatars import Avatar
from world.physics import physics_scene
from world.geometry import pose7, yaw_quat
from world.robots.fetch import FetchRobot
from world.robots.pr2 import PR2
from world.skills import SkillHandle

REST_TOL = 0.01  # m: a kit rests on a surface when its centre is this close to surface + half height
SLOT_TOL = 0.05  # m: a kit lies on its slot / place when its centre is this close to it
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
class Kit:
    id: int
    entity: object
    body: object
    state: str = "at_station"
    reserved_by: str | None = None  # the member whose skill is about to move it
    moving: bool = False  # hands are moving it (take / put), not the walk
    by: str = ""  # who fetched / built it
    station: str = ""  # where it was built

    @property
    def pose(self):
        return self.entity.pose


class FetchBuildScene:
    """Builds the lab's scene and reads it (a part of ``FetchBuildWorld``: it needs ``lab``, ``h``, ``_rng``,
    ``planner``, the members' names and ``_runs``)."""

    def _build_scene(self) -> None:
        """CPU PhysX, no rendering: the tables, the eight kits (the seed jitters them), the PR2, the avatars."""
        lab = self.lab
        self.scene, self.material = physics_scene(self.h)
        for name, c, s, height in lab.tables():
            b = self.scene.create_actor_builder()
            b.add_box_collision(half_size=[s[0] / 2, s[1] / 2, height / 2], material=self.material)
            b.set_physx_body_type("static")
            b.set_initial_pose(sapien.Pose([c[0], c[1], height / 2]))
            b.build(name)
        self.kits: dict[int, Kit] = {}
        half = [v / 2 for v in lab.kit.size]
        for k in lab.kits:
            pre = k in lab.prefetched
            x, y, z = lab.slot_center(k) if pre else lab.kit_home(k)
            yaw = lab.build_area.robot_yaw if pre else lab.station_of(k).front_yaw
            jx, jy = self._rng.uniform(-0.002, 0.002, 2)  # the seed jitters where the kits lie
            yaw += float(self._rng.uniform(-0.02, 0.02))
            b = self.scene.create_actor_builder()
            b.add_box_collision(half_size=half, material=self.material, density=lab.kit.density)
            b.set_physx_body_type("dynamic")
            b.set_initial_pose(sapien.Pose([x + jx, y + jy, z], yaw_quat(yaw)))
            ent = b.build(f"kit{k}")
            body = ent.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
            self.kits[k] = Kit(k, ent, body, "fetched" if pre else "at_station", by="prefetched" if pre else "")
        self.robot: FetchRobot = PR2.build(self.scene, name="pr2")
        self._q_cmd = self.planner.ready_q(lab.robot.home_pose())
        self.robot.set_qpos(self._q_cmd)
        self._pad = self.robot.links[PR2.tcp_link]
        self._held: Kit | None = None
        self._driving = False  # the PR2's base is following a segment
        self._drive = None
        self.avatars: dict[str, Avatar] = {}
        hp = lab.human
        for name in self.human_names:
            spec = self._spec[name]
            home = lab.build_station(spec.build_station)
            av = Avatar(name, tuple(spec.start), hp.speed, heading=home.front_yaw)
            b = self.scene.create_actor_builder()
            b.add_capsule_collision(sapien.Pose([0, 0, hp.height / 2], [math.sqrt(0.5), 0, -math.sqrt(0.5), 0]),
                                    radius=hp.radius, half_length=max(hp.height / 2 - hp.radius, 0.01))
            b.set_physx_body_type("kinematic")
            b.set_initial_pose(sapien.Pose([av.xy[0], av.xy[1], 0.0], yaw_quat(av.heading)))
            ent = b.build(f"avatar_{name}")
            av.body = ent.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
            self.avatars[name] = av

    def _robot_link_poses(self) -> dict:
        return {name: (link.entity_pose.p, link.entity_pose.q) for name, link, _ in self.robot.shaped_links()}

    def _build_station_names(self) -> set[str]:
        return {s.name for s in self.lab.build_stations}

    def members(self) -> tuple[str, ...]:
        return (self.robot_name, *self.human_names)

    def busy(self, member: str) -> bool:
        return member in self._runs

    def kit_state(self) -> dict[int, str]:
        return {k: kit.state for k, kit in self.kits.items()}

    def kit_reservations(self) -> dict[int, str]:
        """Kits a running skill is about to move or moves: kit -> member."""
        return {k: kit.reserved_by for k, kit in self.kits.items() if kit.reserved_by is not None}

    def running(self, member: str) -> SkillHandle | None:
        run = self._runs.get(member)
        return run.handle if run else None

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

    def _rests_at(self, kit: Kit, center, tol: float = SLOT_TOL) -> bool:
        p = kit.pose.p
        return math.hypot(p[0] - center[0], p[1] - center[1]) < tol and abs(p[2] - center[2]) < REST_TOL
