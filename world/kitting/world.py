"""The kitting lab in SAPIEN physics: the Fetch, the human avatar, 72 blocks, the conveyor and the light.

``KittingWorld(lab, seed)`` builds the scene (CPU PhysX, no rendering, collision shapes only) and runs skills over
simulated time: ``step(dt)`` advances physics in fixed substeps (250 Hz by default) and every running skill.

Robot skills (one at a time): ``navigate(target)``, ``pick(color)``, ``place(spot)``, ``return_block(spot)`` and
the composites ``robot_pick_and_place(color, spot)`` and ``robot_return(spot)``. The robot's motions are Ruckig
segments (``world.motion``) tracked by the joint drives; a grasped block is held to the gripper by a locked
drive (translation locked, rotation held by a stiff slerp drive).

Human skills (one at a time): ``human_place(color, spot)`` and ``human_remove(spot)``. The avatar walks at
1.3 m/s; a block it carries is kinematic and follows its hand.

The light: the robot holds a lease on the shared table from the moment it starts towards it (navigation to the
shared table, or an arm skill there) until its arm is back from the table or its skill ends (a robot idling at
the shared table does not keep the light on); while it holds the lease the light is on and the human waits
before placing or picking there (it may walk and pick at its own tables meanwhile). The robot in turn waits for
a human who is already handling a block at the shared table (a few seconds at most) before it turns the light
on, so the two never work on the shared table at once.

``events()`` returns, and clears, the physical facts (``world.events``) in order; ``poses()`` is a snapshot for
publishing; ``spot_contents()`` reads, from physics, which colour lies on each spot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterator

import msgspec
import numpy as np
import sapien

from world.avatar import HumanAvatar, walk_time
from world.events import (BlockDelivered, BlockOnConveyor, BlockPicked, BlockPlaced, BlockStored, LightChanged,
                          WorldEvent)
from world.fetch import ROBOT_COLLISION_BIT, Fetch, FetchRobot
from world.lab import N_SPOTS, Lab, Pose2, load_lab, workspace_and_index
from world.motion import MotionPlanner, Segment, total_duration, wrap_angle
from world.skills import RunsUntil, SkillFailed, SkillHandle
from world.zones import ZoneMonitor

ON_TABLE_TOL = 0.01  # a block rests on a surface when its centre is this close to surface + half size
STANDOFF_TOL = 0.05  # m / rad: the base is "at" a stand-off line within this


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


@dataclass
class _Running:
    handle: SkillHandle
    gen: Iterator
    cleanup: Callable[[], None] | None = None


def _expect(h: SkillHandle, seconds: float) -> None:
    if not h.expected_fixed:
        h.expected_s += seconds


def _pose7(p) -> list[float]:
    return [float(v) for v in (*p.p, *p.q)]


class KittingWorld(RunsUntil):
    """The lab in physics with its skills. Pass ``lab=None`` for the default scenario."""

    def __init__(self, lab: Lab | None = None, seed: int = 0, rate_hz: float = 250.0):
        self.lab = lab if lab is not None else load_lab()
        self.seed = seed
        self.rate = float(rate_hz)
        self.h = 1.0 / self.rate
        self._rng = np.random.default_rng(seed)
        self._steps = 0
        self._t_goal = 0.0
        self._events: list[WorldEvent] = []
        self._skill_ids = 0
        self.planner = MotionPlanner(self.lab, rate=self.rate)
        self._build_scene()
        self.zones = ZoneMonitor(self.lab)
        self._light = False
        self._robot_lease = False
        self._human_at_shared = False
        self._robot_run: _Running | None = None
        self._human_run: _Running | None = None
        self._held: Block | None = None  # by the robot
        self._grasp = None  # block pose in the TCP frame at the grasp
        self._drive = None
        self._human_held: Block | None = None
        self._human_hand_target = None  # pose the carried block is driven to (kinematic)
        self._next_delivery_check = 0.0

    # ---- scene -------------------------------------------------------------------------------------------
    def _build_scene(self) -> None:
        lab = self.lab
        self.scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
        self.scene.set_timestep(self.h)
        self.material = self.scene.create_physical_material(0.8, 0.6, 0.0)
        self.scene.add_ground(0, render=False, material=self.material)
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
        self.avatar = HumanAvatar(lab)
        self.avatar.build(self.scene)
        self._tcp_link = self.robot.links[Fetch.tcp_link]

    def _static_box(self, name, center, half):
        b = self.scene.create_actor_builder()
        b.add_box_collision(half_size=list(half), material=self.material)
        b.set_physx_body_type("static")
        b.set_initial_pose(sapien.Pose(list(center)))
        return b.build(name)

    def _build_conveyor(self) -> None:
        cv = self.lab.conveyor
        cx, cy = cv.center()
        yaw = cv.yaw()
        q = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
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

    # ---- time ---------------------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self._steps * self.h

    @property
    def light_on(self) -> bool:
        return self._light

    def step(self, dt: float) -> None:
        """Advance the simulation by ``dt`` seconds (in whole physics substeps; remainders carry over)."""
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        self._t_goal += dt
        n = int(math.floor((self._t_goal - self.t) * self.rate + 1e-6))
        for _ in range(n):
            self._substep()

    def settle(self, seconds: float = 0.5) -> None:
        self.step(seconds)

    def _substep(self) -> None:
        t_next = self.t + self.h
        self._tick(self._robot_run, "robot")
        self._tick(self._human_run, "human")
        self.avatar.update(t_next)
        if self._human_hand_target is not None and self._human_held is not None:
            self._human_held.body.set_kinematic_target(self._human_hand_target)
        self._belt_body.set_entity_pose(self._belt_home)
        self._belt_body.set_kinematic_target(self._belt_next)
        self.scene.step()
        self._steps += 1
        t = self.t
        held = self._held
        self._events.extend(self.zones.step(
            t, self._robot_link_poses,
            (lambda: (held.entity.pose.p, held.entity.pose.q)) if held is not None else None,
            self.avatar.xy))
        if t >= self._next_delivery_check:
            self._next_delivery_check = t + 0.1
            self._check_deliveries()

    def _tick(self, run: _Running | None, member: str) -> None:
        if run is None:
            return
        h = run.handle
        try:
            next(run.gen)
            h.elapsed_s += self.h
        except StopIteration:
            self._end(member, h.finish(self.t, True))
        except SkillFailed as e:
            if run.cleanup:
                run.cleanup()
            self._end(member, h.finish(self.t, False, str(e)))

    def _end(self, member: str, result) -> None:
        self._events.append(result)
        if member == "robot":
            self._robot_run = None
            self._release_lease()
        else:
            self._human_run = None
            self._human_at_shared = False

    def events(self) -> list[WorldEvent]:
        out, self._events = self._events, []
        return out

    # ---- reading the world -------------------------------------------------------------------------------
    def _robot_link_poses(self):
        return {name: (link.entity_pose.p, link.entity_pose.q) for name, link, _ in self.robot.shaped_links()}

    def block_pose(self, block_id: str):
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
            robot_links={n: _pose7(l.entity_pose) for n, l, _ in self.robot.shaped_links()},
            avatar=[float(self.avatar.xy[0]), float(self.avatar.xy[1]), float(self.avatar.heading)],
            blocks={bid: _pose7(b.entity.pose) for bid, b in self.blocks.items()},
            light_on=self._light,
            held_by_robot=self._held.id if self._held else None,
            held_by_human=self._human_held.id if self._human_held else None,
        )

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
                self._events.append(BlockDelivered(self.t, b.id, b.color))

    # ---- skill plumbing -------------------------------------------------------------------------------------
    def _start(self, member: str, skill: str, gen_fn, args: dict, cleanup=None) -> SkillHandle:
        self._skill_ids += 1
        h = SkillHandle(self._skill_ids, skill, member, self.t, args)
        running = self._robot_run if member == "robot" else self._human_run
        if running is not None:
            self._events.append(h.finish(self.t, False, f"busy with {running.handle.skill} #{running.handle.id}"))
            return h
        run = _Running(h, gen_fn(h, **args), cleanup)
        if member == "robot":
            self._robot_run = run
        else:
            self._human_run = run
        return h

    def busy(self, member: str) -> bool:
        return (self._robot_run if member == "robot" else self._human_run) is not None

    def _set_light(self, on: bool) -> None:
        if on != self._light:
            self._light = on
            self._events.append(LightChanged(self.t, on))

    def _acquire_lease(self, h: SkillHandle):
        """Turn the light on for the robot's approach; first wait for a human handling a block there."""
        if self._robot_lease:
            return
        while self._human_at_shared:
            h.phase = "waiting_for_human"
            yield
        self._robot_lease = True
        self._set_light(True)

    def _release_lease(self) -> None:
        if self._robot_lease:
            self._robot_lease = False
            self._set_light(False)

    # ---- robot execution ------------------------------------------------------------------------------------
    def _follow(self, h: SkillHandle, seg: Segment):
        """Track one segment: targets for the end of each coming substep."""
        h.phase = seg.name
        idx = seg.indices
        set_targets = self.robot.set_targets
        for k in range(1, seg.steps + 1):
            set_targets(seg.q[k], seg.qd[k], idx)
            yield
        if idx:
            set_targets(seg.goal, np.zeros(len(seg.goal)), idx)
        self._q_cmd = np.array(seg.goal)
        if seg.action == "attach":
            self._attach(h)
        elif seg.action == "release":
            self._detach()

    def _run_segments(self, h, segs):
        for seg in segs:
            yield from self._follow(h, seg)

    def _standoff_of(self, target) -> Pose2:
        lab = self.lab
        if isinstance(target, Pose2):
            return target
        if target in ("shared", "shared_table"):
            return lab.shared_table.robot_standoff()
        if isinstance(target, str) and target.startswith("spot:"):
            return lab.shared_table.robot_standoff(int(target.split(":", 1)[1]))
        if target == "conveyor":
            so = lab.conveyor.robot_pose()
            return self.planner.aligned(so, self.planner.conveyor_target()[:2])[0]
        if target == "start":
            return Pose2(*lab.robot.start)
        try:
            t = lab.table(target)
        except KeyError:
            raise SkillFailed(f"unknown navigation target {target!r}") from None
        if t.owner != "robot":
            raise SkillFailed(f"{target} is in the human's area")
        return t.standoff()

    def _is_shared_target(self, target) -> bool:
        return target in ("shared", "shared_table") or (isinstance(target, str) and target.startswith("spot:"))

    def _at_line(self, so: Pose2) -> bool:
        """Is the (commanded) base on the stand-off line ``so`` (any lateral offset), with its heading?"""
        q = self._q_cmd
        fx, fy = so.forward()
        off = (q[0] - so.x) * fx + (q[1] - so.y) * fy
        return abs(off) < STANDOFF_TOL and abs(wrap_angle(q[2] - so.yaw)) < STANDOFF_TOL

    def _robot_block(self, color: str) -> Block | None:
        """The nearest free block of ``color`` lying on one of the robot's tables."""
        q = self._q_cmd
        best, best_d = None, math.inf
        for b in self.blocks.values():
            if b.color != color or b.reserved or b.state != "table":
                continue
            p = b.entity.pose.p
            for t in self.lab.tables_of("robot"):
                if t.contains_xy(p[0], p[1]) and self._rests_on(p, t.height):
                    d = math.hypot(p[0] - q[0], p[1] - q[1])
                    if d < best_d:
                        best, best_d = b, d
        return best

    def _table_under(self, p):
        for t in self.lab.tables:
            if t.contains_xy(p[0], p[1]) and self._rests_on(p, t.height):
                return t
        return None

    def _attach(self, h: SkillHandle) -> None:
        b = h.detail.get("_block")
        block = self.blocks[b] if b else None
        if block is None:
            return
        tcp = self._tcp_link.entity_pose
        rel = tcp.inv() * block.entity.pose
        if np.linalg.norm(rel.p) > 0.02:
            raise SkillFailed(f"grasp missed {block.id} by {np.linalg.norm(rel.p):.3f} m")
        for s in block.body.collision_shapes:
            g = s.get_collision_groups()
            s.set_collision_groups([g[0], g[1], g[2] | ROBOT_COLLISION_BIT, g[3]])
        d = self.scene.create_drive(self._tcp_link, rel, block.body, sapien.Pose())
        d.set_limit_x(0, 0)
        d.set_limit_y(0, 0)
        d.set_limit_z(0, 0)
        d.set_drive_property_slerp(1e5, 1e3, 1e10, "acceleration")
        self._drive = d
        self._grasp = rel
        self._held = block
        source = h.detail.get("source", block.home_table)
        block.state = "robot"
        self._events.append(BlockPicked(self.t, block.id, block.color, "robot", source))

    def _detach(self) -> None:
        block = self._held
        if block is None:
            return
        block.entity.remove_component(self._drive)
        self._drive = None
        for s in block.body.collision_shapes:
            g = s.get_collision_groups()
            s.set_collision_groups([g[0], g[1], g[2] & ~ROBOT_COLLISION_BIT, g[3]])
        self._held = None
        self._grasp = None
        block.state = "free"
        block.reserved = False

    def _drop_held_cleanup(self) -> None:
        """After a failed robot skill: the light goes off; a held block stays held."""
        self._release_lease()

    # robot primitives (generators) -----------------------------------------------------------------------------
    def _g_navigate(self, h, target, light: bool | None = None):
        so = self._standoff_of(target)
        if light is None:
            light = self._is_shared_target(target)
        seg = self.planner.base(self._q_cmd, so, "navigate")
        _expect(h, seg.duration)
        if light:
            yield from self._acquire_lease(h)
        elif self._robot_lease:
            self._release_lease()
        yield from self._follow(h, seg)
        h.detail["target"] = str(target) if not isinstance(target, Pose2) else "pose"

    def _g_pick_block(self, h, block: Block, so: Pose2, source: str):
        p = block.entity.pose.p
        h.detail["_block"] = block.id
        h.detail["block"] = block.id
        h.detail["color"] = block.color
        h.detail["source"] = source
        block.reserved = True
        segs = self.planner.pick(self._q_cmd, so, (float(p[0]), float(p[1]), float(p[2])))
        _expect(h, total_duration(segs))
        yield from self._run_segments(h, segs)
        if self._held is not block:
            raise SkillFailed(f"did not hold {block.id} after the grasp")

    def _g_place_at(self, h, so: Pose2, target, roll: float = 0.0):
        block = self._held
        segs = self.planner.place(self._q_cmd, so, target, tuple(float(v) for v in self._grasp.p), roll)
        _expect(h, total_duration(segs))
        yield from self._run_segments(h, segs)
        return block

    def _g_pick(self, h, color):
        if self._held is not None:
            raise SkillFailed(f"already holding {self._held.id}")
        block = self._robot_block(color)
        if block is None:
            raise SkillFailed(f"no free {color} block on the robot's tables")
        table = self._table_under(block.entity.pose.p) or self.lab.table(block.home_table)
        so = table.standoff()
        if not self._at_line(so):
            block.reserved = False
            raise SkillFailed(f"not at the {table.name} stand-off (navigate there first)")
        yield from self._g_pick_block(h, block, so, table.name)

    def _g_place(self, h, spot):
        workspace_and_index(spot)
        if self._held is None:
            raise SkillFailed("not holding a block")
        so = self.lab.shared_table.robot_standoff()
        if not self._at_line(so):
            raise SkillFailed("not at the shared table (navigate there first)")
        if spot in self.spot_blocks():
            raise SkillFailed(f"spot {spot} is occupied")
        yield from self._acquire_lease(h)
        block = yield from self._g_place_at(h, so, self.planner.spot_target(spot))
        self._release_lease()
        got = self.spot_of_position(block.entity.pose.p)
        h.detail.update(block=block.id, color=block.color, spot=spot)
        if got != spot:
            raise SkillFailed(f"{block.id} came to rest {'on spot %d' % got if got else 'off the spots'}")
        block.state = "spot"
        self._events.append(BlockPlaced(self.t, spot, block.color, block.id, "robot"))

    def _g_return_block(self, h, spot):
        workspace_and_index(spot)
        if self._held is not None:
            raise SkillFailed(f"already holding {self._held.id}")
        so = self.lab.shared_table.robot_standoff()
        if not self._at_line(so):
            raise SkillFailed("not at the shared table (navigate there first)")
        block = self.spot_blocks().get(spot)
        if block is None:
            raise SkillFailed(f"spot {spot} is empty")
        yield from self._acquire_lease(h)
        yield from self._g_pick_block(h, block, so, f"spot:{spot}")
        self._release_lease()
        yield from self._g_navigate(h, "conveyor", light=False)
        cv_so = self.lab.conveyor.robot_pose()
        block = yield from self._g_place_at(h, cv_so, self.planner.conveyor_target(), self.planner.conveyor_roll())
        block.state = "conveyor"
        h.detail.update(block=block.id, color=block.color, spot=spot)
        self._events.append(BlockOnConveyor(self.t, block.id, block.color, spot))

    def _g_pick_and_place(self, h, color, spot):
        workspace_and_index(spot)
        if self._held is not None:
            raise SkillFailed(f"already holding {self._held.id}")
        if spot in self.spot_blocks():
            raise SkillFailed(f"spot {spot} is occupied")
        block = self._robot_block(color)
        if block is None:
            raise SkillFailed(f"no free {color} block on the robot's tables")
        table = self._table_under(block.entity.pose.p)
        p = block.entity.pose.p
        plan = self.planner.pick_and_place(self._q_cmd, table.name, (float(p[0]), float(p[1]), float(p[2])), spot)
        h.detail["planned_s"] = h.expected_s = float(sum(total_duration(ph) for ph in plan))
        h.expected_fixed = True
        so = table.standoff()
        yield from self._g_navigate(h, self.planner.aligned(so, p[:2])[0], light=False)
        yield from self._g_pick_block(h, block, so, table.name)
        yield from self._g_navigate(h, f"spot:{spot}", light=True)
        yield from self._g_place(h, spot)

    def _g_robot_return(self, h, spot):
        workspace_and_index(spot)
        if self.spot_blocks().get(spot) is None:
            raise SkillFailed(f"spot {spot} is empty")
        plan = self.planner.return_to_conveyor(self._q_cmd, spot)
        h.detail["planned_s"] = h.expected_s = float(sum(total_duration(ph) for ph in plan))
        h.expected_fixed = True
        yield from self._g_navigate(h, f"spot:{spot}", light=True)
        yield from self._g_return_block(h, spot)

    # robot skills (public) ---------------------------------------------------------------------------------------
    def navigate(self, target) -> SkillHandle:
        """Drive the base to a stand-off: "robot_near", "robot_far", "shared", "spot:<n>" (in line with spot n),
        "conveyor", "start", or a Pose2."""
        return self._start("robot", "navigate", self._g_navigate, {"target": target}, self._drop_held_cleanup)

    def pick(self, color: str) -> SkillHandle:
        """At a robot table's stand-off: pick the nearest free block of ``color``."""
        return self._start("robot", "pick", self._g_pick, {"color": color}, self._drop_held_cleanup)

    def place(self, spot: int) -> SkillHandle:
        """At the shared table: set the held block down on ``spot``."""
        return self._start("robot", "place", self._g_place, {"spot": int(spot)}, self._drop_held_cleanup)

    def return_block(self, spot: int) -> SkillHandle:
        """At the shared table: pick the block on ``spot`` and set it on the conveyor to the human's side."""
        return self._start("robot", "return_block", self._g_return_block, {"spot": int(spot)}, self._drop_held_cleanup)

    def robot_pick_and_place(self, color: str, spot: int) -> SkillHandle:
        return self._start("robot", "pick_and_place", self._g_pick_and_place,
                           {"color": color, "spot": int(spot)}, self._drop_held_cleanup)

    def robot_return(self, spot: int) -> SkillHandle:
        return self._start("robot", "return", self._g_robot_return, {"spot": int(spot)}, self._drop_held_cleanup)

    # ---- human execution ------------------------------------------------------------------------------------------
    def _g_walk(self, h, goal, phase: str):
        w = self.avatar.start_walk(self.t, goal)
        h.phase = phase
        while self.avatar.walk is w:
            yield
            if self.t >= w.t0 + w.duration - 1e-9:
                break
        self.avatar.xy = w.goal
        h.detail["walked_m"] = float(h.detail.get("walked_m", 0.0)) + w.length

    def _g_move_block(self, h, block: Block, start, end, seconds: float, phase: str, lift: float = 0.1):
        """Carry ``block`` (kinematic) from ``start`` to ``end`` over ``seconds``: up, across, down."""
        h.phase = phase
        n = max(1, int(round(seconds / self.h)))
        a = np.array(start, float)
        b = np.array(end, float)
        top = max(a[2], b[2]) + lift
        pts = [a, np.array([a[0], a[1], top]), np.array([b[0], b[1], top]), b]
        lens = np.array([np.linalg.norm(pts[i + 1] - pts[i]) for i in range(3)])
        total = float(lens.sum()) or 1.0
        q = list(block.entity.pose.q)
        for k in range(1, n + 1):
            s = total * k / n
            i = 0
            while i < 2 and s > lens[i]:
                s -= lens[i]
                i += 1
            f = min(s / lens[i], 1.0) if lens[i] > 0 else 1.0
            p = pts[i] + f * (pts[i + 1] - pts[i])
            self._human_hand_target = sapien.Pose(list(p), q)
            yield

    def _human_take(self, block: Block) -> None:
        block.reserved = True
        block.state = "human"
        block.body.set_kinematic(True)
        self._human_held = block
        self._human_hand_target = block.entity.pose

    def _human_let_go(self) -> Block:
        block = self._human_held
        self._human_hand_target = None
        block.body.set_kinematic(False)
        block.body.set_linear_velocity([0, 0, 0])
        block.body.set_angular_velocity([0, 0, 0])
        block.state = "free"
        block.reserved = False
        self._human_held = None
        return block

    def _human_follow_hand(self):
        """While walking, the carried block rides in the hand."""
        if self._human_held is not None:
            p = self.avatar.hand_position()
            self._human_hand_target = sapien.Pose(list(p), list(self._human_held.entity.pose.q))

    def _g_walk_carrying(self, h, goal, phase):
        w = self.avatar.start_walk(self.t, goal)
        h.phase = phase
        while True:
            self._human_follow_hand()
            yield
            if self.avatar.walk is not w or self.t >= w.t0 + w.duration - 1e-9:
                break
        self._human_follow_hand()
        h.detail["walked_m"] = float(h.detail.get("walked_m", 0.0)) + w.length

    def _human_source(self, color: str):
        """A free block of ``color`` for the human: on its table of that colour, else delivered by the belt."""
        table = self.lab.table_of("human", color)
        stand = table.standoff()
        best, best_d = None, math.inf
        for b in self.blocks.values():
            if b.color != color or b.reserved or b.state not in ("table", "free"):
                continue
            p = b.entity.pose.p
            if table.contains_xy(p[0], p[1]) and self._rests_on(p, table.height):
                d = math.hypot(p[0] - stand.x, p[1] - stand.y)
                if d < best_d:
                    best, best_d = b, d
        if best is not None:
            return best, (stand.x, stand.y), table.name
        for b in self.blocks.values():
            if b.color == color and b.state == "delivered" and not b.reserved:
                return b, tuple(self.lab.conveyor.human_stand), "conveyor"
        return None, None, None

    def _g_wait_light(self, h):
        while self._light:
            h.phase = "waiting_for_light"
            yield
        self._human_at_shared = True

    def _expected_human(self, legs) -> float:
        return sum(walk_time(self.lab, a, b) for a, b in legs)

    def _g_human_place(self, h, color, spot):
        workspace_and_index(spot)
        hp = self.lab.human
        st = self.lab.shared_table
        stand_shared = st.human_stand(spot)
        if self._human_held is not None and self._human_held.color != color:
            raise SkillFailed(f"holding a {self._human_held.color} block")
        if self._human_held is None:
            block, stand, source = self._human_source(color)
            if block is None:
                raise SkillFailed(f"no free {color} block for the human")
            block.reserved = True
            h.expected_s = self._expected_human([(self.avatar.xy, stand), (stand, stand_shared)]) + hp.handling_s
            yield from self._g_walk(h, stand, f"walk_to_{source}")
            p0 = block.entity.pose.p
            self.avatar.face(p0[:2])
            self._human_take(block)
            yield from self._g_move_block(h, block, p0, self.avatar.hand_position(), hp.pick_s, "pick")
            self._events.append(BlockPicked(self.t, block.id, block.color, "human", source))
        else:
            block = self._human_held
            h.expected_s = self._expected_human([(self.avatar.xy, stand_shared)]) + hp.place_s
        h.detail.update(block=block.id, color=color, spot=spot)
        yield from self._g_walk_carrying(h, stand_shared, "walk_to_shared")
        yield from self._g_wait_light(h)
        if spot in self.spot_blocks():
            self._human_at_shared = False
            raise SkillFailed(f"spot {spot} is occupied")
        target = self.planner.spot_target(spot)
        self.avatar.face(target[:2])
        settle = min(0.2, hp.place_s / 3)
        yield from self._g_move_block(h, block, block.entity.pose.p, target, hp.place_s - settle, "place")
        self._human_let_go()
        for _ in range(int(round(settle / self.h))):
            yield
        self._human_at_shared = False
        got = self.spot_of_position(block.entity.pose.p)
        if got != spot:
            raise SkillFailed(f"{block.id} came to rest {'on spot %d' % got if got else 'off the spots'}")
        block.state = "spot"
        self._events.append(BlockPlaced(self.t, spot, block.color, block.id, "human"))

    def _free_slot(self, table, color):
        """A free place for a ``color`` block on ``table``: an empty slot of its row, else the back row."""
        half = self.lab.block_size / 2
        cands = [xyz for c, _k, xyz in table.slots() if c == color] + table.put_away_slots()
        for x, y, z in cands:
            if all(b is self._human_held or b is self._held
                   or math.hypot(b.entity.pose.p[0] - x, b.entity.pose.p[1] - y) > self.lab.block_size * 1.2
                   for b in self.blocks.values()):
                return (x, y, z + half + 0.002)
        return None

    def _g_human_remove(self, h, spot):
        workspace_and_index(spot)
        hp = self.lab.human
        if self._human_held is not None:
            raise SkillFailed(f"hands full ({self._human_held.id})")
        if self.spot_blocks().get(spot) is None:
            raise SkillFailed(f"spot {spot} is empty")
        stand_shared = self.lab.shared_table.human_stand(spot)
        h.expected_s = self._expected_human([(self.avatar.xy, stand_shared)]) + hp.handling_s
        yield from self._g_walk(h, stand_shared, "walk_to_shared")
        yield from self._g_wait_light(h)
        block = self.spot_blocks().get(spot)
        if block is None:
            self._human_at_shared = False
            raise SkillFailed(f"spot {spot} is empty")
        p0 = block.entity.pose.p
        self.avatar.face(p0[:2])
        self._human_take(block)
        yield from self._g_move_block(h, block, p0, self.avatar.hand_position(), hp.pick_s, "pick")
        self._human_at_shared = False
        self._events.append(BlockPicked(self.t, block.id, block.color, "human", f"spot:{spot}"))
        h.detail.update(block=block.id, color=block.color, spot=spot)
        table = self.lab.table_of("human", block.color)
        slot = self._free_slot(table, block.color)
        if slot is None:
            raise SkillFailed(f"no free slot for {block.id} on {table.name}")
        stand = table.standoff()
        h.expected_s += self._expected_human([(stand_shared, (stand.x, stand.y))])
        yield from self._g_walk_carrying(h, (stand.x, stand.y), f"walk_to_{table.name}")
        self.avatar.face(slot[:2])
        yield from self._g_move_block(h, block, block.entity.pose.p, slot, hp.place_s, "put_away")
        self._human_let_go()
        block.state = "table"
        self._events.append(BlockStored(self.t, block.id, block.color, "human", table.name))

    def _human_cleanup(self) -> None:
        self._human_at_shared = False

    # human skills (public) -----------------------------------------------------------------------------------
    def human_place(self, color: str, spot: int) -> SkillHandle:
        """Walk to the table of ``color``, pick a block, walk to the shared table, (wait for the light), place."""
        return self._start("human", "human_place", self._g_human_place, {"color": color, "spot": int(spot)},
                           self._human_cleanup)

    def human_remove(self, spot: int) -> SkillHandle:
        """Walk to the shared table, (wait for the light), take the block off ``spot``, put it back on its table."""
        return self._start("human", "human_remove", self._g_human_remove, {"spot": int(spot)}, self._human_cleanup)

    # ---- test / fault hooks -------------------------------------------------------------------------------------
    def teleport_robot(self, base: Pose2, arm_q=None) -> None:
        """Put the robot (not running a skill) at ``base``; the arm keeps its pose unless ``arm_q`` is given."""
        if self._robot_run is not None:
            raise RuntimeError("robot is running a skill")
        q = np.array(self._q_cmd)
        q[0], q[1], q[2] = base.x, base.y, base.yaw
        if arm_q is not None:
            q[3:] = arm_q
        self._q_cmd = q
        self.robot.set_qpos(q)
        self.zones.invalidate()
