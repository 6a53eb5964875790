"""The kitting lab's scene in SAPIEN (000 IV.A.1), and reading the world back from physics.

``KittingScene`` is the part of ``KittingWorld`` that builds the scene (CPU PhysX, collision shapes only, no
rendering: the tables, the light, the conveyor with its belt and end stop, 72 blocks, the Fetch and the avatar)
and reads it: which block lies on which spot (``spot_contents``), a pose snapshot for publishing (``poses``),
and the blocks the belt has delivered to the human's side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import msgspec
import sapien

from protocols.events import BlockDelivered
from world.avatars import HumanAvatar
from world.physics import physics_scene
from world.geometry import Pose2, pose7, yaw_quat
from world.kitting.lab import N_SPOTS
from world.robots.fetch import Fetch, FetchRobot

ON_TABLE_TOL = 0.01  # a block rests on a surface when its centre is this close to surface + half size


class WorldPoses(msgspec.Struct, frozen=True):
    """A snapshot for publishing. Poses are [x, y, z, qw, qx, qy, qz]."""

    t: float
    robot_qpos: list[float]
    robot_base: list[float]  # x, y, yaw
    robot_links: dict[str, list[float]]
    avatar: list[float]  # x, y, heading
    blocks: dict[str, list[float]]
    light_on: bool
    held_by_robot: str | None
    held_by_human: str | None


@dataclass
class Block:
    id: str
    color: str
    side: str  # "h" / "r": whose tables it started on
    entity: object
    body: object
    home_table: str
    state: str = "table"  # table | robot | human | spot | conveyor | delivered
    reserved: bool = False

    def pose(self):
        return self.entity.pose


class KittingScene:
    """Builds the lab's scene and reads it (a part of ``KittingWorld``: it needs ``lab``, ``h``, ``_rng``,
    ``planner``, ``_events`` and the bodies' state)."""

    def _build_scene(self) -> None:
        """CPU PhysX, no rendering: the tables, the light's post, the conveyor, 72 blocks, the Fetch and the avatar."""
        lab = self.lab
        self.scene, self.material = physics_scene(self.h)
        st = lab.shared_table
        self._static_box("shared_table", (*st.center, st.height / 2), (st.size[0] / 2, st.size[1] / 2, st.height / 2))
        for t in lab.tables:
            self._static_box(t.name, (*t.center, t.height / 2), (t.size[0] / 2, t.size[1] / 2, t.height / 2))
        lt = lab.light
        self._static_box("light", (*lt.position, st.height + lt.height / 2), (lt.radius, lt.radius, lt.height / 2))
        self._build_conveyor()
        self._build_blocks()
        start = Pose2(*lab.robot.start)
        self.robot: FetchRobot = Fetch.build(self.scene, name="fetch")
        self._q_cmd = self.planner.ready_q(start)
        self.robot.set_qpos(self._q_cmd)
        self.avatar = HumanAvatar(lab.human)
        self.avatar.build(self.scene)
        self._tcp_link = self.robot.links[Fetch.tcp_link]

    def _static_box(self, name, center, half) -> object:
        b = self.scene.create_actor_builder()
        b.add_box_collision(half_size=list(half), material=self.material)
        b.set_physx_body_type("static")
        b.set_initial_pose(sapien.Pose(list(center)))
        return b.build(name)

    def _build_conveyor(self) -> None:
        cv = self.lab.conveyor
        cx, cy = cv.center()
        yaw = cv.yaw()
        q = yaw_quat(yaw)
        half_len = cv.length() / 2
        belt_t = 0.02
        b = self.scene.create_actor_builder()
        b.add_box_collision(half_size=[half_len, cv.width / 2, belt_t], material=self.material)
        b.set_physx_body_type("kinematic")
        self._belt_home = sapien.Pose([cx, cy, cv.height - belt_t], q)
        b.set_initial_pose(self._belt_home)
        self.belt = b.build("conveyor_belt")
        self._belt_body = self.belt.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
        d = cv.direction()
        step = cv.speed * self.h
        self._belt_next = sapien.Pose([cx + d[0] * step, cy + d[1] * step, cv.height - belt_t], q)
        frame = self.scene.create_actor_builder()
        frame.add_box_collision(half_size=[half_len, cv.width / 2 - 0.02, (cv.height - 2 * belt_t - 0.01) / 2])
        frame.set_physx_body_type("static")
        frame.set_initial_pose(sapien.Pose([cx, cy, (cv.height - 2 * belt_t - 0.01) / 2], q))
        frame.build("conveyor_frame")
        stop = self.scene.create_actor_builder()
        stop.add_box_collision(half_size=[0.015, cv.width / 2, 0.03], material=self.material)
        stop.set_physx_body_type("static")
        ex, ey = cv.end
        stop.set_initial_pose(sapien.Pose([ex + d[0] * 0.015, ey + d[1] * 0.015, cv.height + 0.03], q))
        stop.build("conveyor_end_stop")

    def _build_blocks(self) -> None:
        lab = self.lab
        half = lab.block_size / 2
        self.blocks: dict[str, Block] = {}
        counters: dict[tuple[str, str], int] = {}
        for t in lab.tables:
            side = "h" if t.owner == "human" else "r"
            for color, _k, (x, y, z) in t.slots():
                n = counters.get((color, side), 0) + 1
                counters[(color, side)] = n
                bid = f"{color}-{side}{n:02d}"
                jx, jy = self._rng.uniform(-0.002, 0.002, 2)
                yaw = float(self._rng.uniform(-0.03, 0.03))
                b = self.scene.create_actor_builder()
                b.add_box_collision(half_size=[half] * 3, material=self.material, density=lab.block_density)
                b.set_physx_body_type("dynamic")
                b.set_initial_pose(sapien.Pose([x + jx, y + jy, z + half], [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]))
                ent = b.build(bid)
                body = ent.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
                self.blocks[bid] = Block(bid, color, side, ent, body, t.name)

    def _robot_link_poses(self) -> dict:
        return self.robot.link_poses()

    def block_pose(self, block_id: str) -> object:
        return self.blocks[block_id].entity.pose

    def _rests_on(self, p, surface_z: float) -> bool:
        return abs(p[2] - (surface_z + self.lab.block_size / 2)) < ON_TABLE_TOL

    def spot_of_position(self, p) -> int | None:
        """The spot whose footprint holds a block centred at ``p`` (resting on the shared table), or None."""
        st = self.lab.shared_table
        half = st.spot_footprint / 2
        if abs(p[1] - st.spot_line_y) > half or not self._rests_on(p, st.height):
            return None
        for s in range(1, N_SPOTS + 1):
            x, y, _ = st.spot_position(s)
            if abs(p[0] - x) <= half and abs(p[1] - y) <= half:
                return s
        return None

    def spot_blocks(self) -> dict[int, Block]:
        out: dict[int, Block] = {}
        for b in self.blocks.values():
            if b.state in ("robot", "human"):
                continue
            s = self.spot_of_position(b.entity.pose.p)
            if s is not None:
                out[s] = b
        return out

    def spot_contents(self) -> dict[int, str | None]:
        """For each spot 1..20, the colour of the block lying there (from physics), or None."""
        sb = self.spot_blocks()
        return {s: (sb[s].color if s in sb else None) for s in range(1, N_SPOTS + 1)}

    def poses(self) -> WorldPoses:
        q = self.robot.qpos()
        return WorldPoses(
            t=self.t,
            robot_qpos=[float(v) for v in q],
            robot_base=[float(q[0]), float(q[1]), float(q[2])],
            robot_links={n: pose7(l.entity_pose) for n, l, _ in self.robot.shaped_links()},
            avatar=[float(self.avatar.xy[0]), float(self.avatar.xy[1]), float(self.avatar.heading)],
            blocks={bid: pose7(b.entity.pose) for bid, b in self.blocks.items()},
            light_on=self._light,
            held_by_robot=self._held.id if self._held else None,
            held_by_human=self._human_held.id if self._human_held else None,
        )

    def state_poses(self) -> tuple[list[float], list[float], dict[str, list[float]]]:
        """What ``world/state`` publishes, read alone (``poses()`` reads every link and block): the robot's base
        (x, y, yaw), the avatar (x, y, heading), and the position of each block in a hand."""
        q = self.robot.qpos()
        held = {b.id: [float(v) for v in b.entity.pose.p] for b in (self._held, self._human_held) if b is not None}
        return ([float(q[0]), float(q[1]), float(q[2])],
                [float(self.avatar.xy[0]), float(self.avatar.xy[1]), float(self.avatar.heading)], held)

    def _check_deliveries(self) -> None:
        cv = self.lab.conveyor
        d = cv.direction()
        for b in self.blocks.values():
            if b.state != "conveyor":
                continue
            p = b.entity.pose.p
            along = (p[0] - cv.end[0]) * d[0] + (p[1] - cv.end[1]) * d[1]
            if along > -self.lab.block_size and p[2] > cv.height:
                b.state = "delivered"
                self._events.append(BlockDelivered(t=self.t, block=b.id, color=b.color))
