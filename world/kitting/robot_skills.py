"""The Fetch's skills in the kitting lab (000 IV.A): navigation, pick, place, the return to the conveyor, and the
composites a team member asks for (``robot_pick_and_place``, ``robot_return``).

The robot's motions are Ruckig segments (``world.kitting.motions``) tracked by the joint drives, one target a
physics substep; a grasped block is held to the gripper by ``world.grasping``'s locked drive. The robot holds
the light's lease on the shared table while it works there (see ``world.kitting.world``).
"""

from __future__ import annotations

import math

import numpy as np

from protocols.events import BlockOnConveyor, BlockPicked, BlockPlaced, LightChanged
from world.geometry import Pose2
from world.grasping import hold, let_go, offset_in
from world.kitting.lab import workspace_and_index
from world.kitting.scene import Block
from world.motion import Segment, total_duration, wrap_angle
from world.skills import SkillError, SkillHandle

STANDOFF_TOL = 0.05  # m / rad: the base is "at" a stand-off line within this


def _expect(h: SkillHandle, seconds: float) -> None:
    if not h.expected_fixed:
        h.expected_s += seconds


class RobotSkills:
    """The Fetch's skills (a part of ``KittingWorld``: it needs the scene, ``planner``, ``_q_cmd`` and
    ``_start``). Each skill is a generator that yields once a physics substep."""

    # ---- the light's lease on the shared table ------------------------------------------------------------------
    def _set_light(self, on: bool) -> None:
        if on != self._light:
            self._light = on
            self._events.append(LightChanged(t=self.t, on=on))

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


    # ---- motions ----------------------------------------------------------------------------------------------
    def _follow(self, h: SkillHandle, seg: Segment):
        """Track one segment: targets for the end of each coming substep."""
        h.phase = seg.name
        idx = seg.indices
        set_targets = self.robot.set_targets
        self._segment = (seg, self.t)  # for the path ahead (world.view)
        for k in range(1, seg.steps + 1):
            set_targets(seg.q[k], seg.qd[k], idx)
            yield
        self._segment = None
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
            raise SkillError(f"unknown navigation target {target!r}") from None
        if t.owner != "robot":
            raise SkillError(f"{target} is in the human's area")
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
        rel = offset_in(self._tcp_link, block.entity)
        if np.linalg.norm(rel.p) > 0.02:
            raise SkillError(f"grasp missed {block.id} by {np.linalg.norm(rel.p):.3f} m")
        self._grip = hold(self.scene, self._tcp_link, block.entity, block.body, rel)
        self._held = block
        source = h.detail.get("source", block.home_table)
        block.state = "robot"
        self._events.append(BlockPicked(t=self.t, member=self.robot_name, block=block.id, color=block.color,
                                        source=source))

    def _detach(self) -> None:
        block = self._held
        if block is None:
            return
        let_go(self._grip)
        self._held = None
        self._grip = None
        block.state = "free"
        block.reserved = False

    def _drop_held_cleanup(self) -> None:
        """After a failed robot skill: the light goes off; a held block stays held."""
        self._release_lease()

    # robot primitives (generators) -----------------------------------------------------------------------------
    def _g_navigate(self, h, target, light: bool | None = None):
        yield from self._g_recover(h)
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
            raise SkillError(f"did not hold {block.id} after the grasp")

    def _g_place_at(self, h, so: Pose2, target, roll: float = 0.0):
        block = self._held
        segs = self.planner.place(self._q_cmd, so, target, tuple(float(v) for v in self._grip.rel.p), roll)
        _expect(h, total_duration(segs))
        yield from self._run_segments(h, segs)
        return block

    def _g_pick(self, h, color):
        if self._held is not None:
            raise SkillError(f"already holding {self._held.id}")
        block = self._robot_block(color)
        if block is None:
            raise SkillError(f"no free {color} block on the robot's tables")
        table = self._table_under(block.entity.pose.p) or self.lab.table(block.home_table)
        so = table.standoff()
        if not self._at_line(so):
            block.reserved = False
            raise SkillError(f"not at the {table.name} stand-off (navigate there first)")
        yield from self._g_pick_block(h, block, so, table.name)

    def _g_place(self, h, spot):
        workspace_and_index(spot)
        if self._held is None:
            raise SkillError("not holding a block")
        so = self.lab.shared_table.robot_standoff()
        if not self._at_line(so):
            raise SkillError("not at the shared table (navigate there first)")
        if spot in self.spot_blocks():
            raise SkillError(f"spot {spot} is occupied")
        yield from self._acquire_lease(h)
        block = yield from self._g_place_at(h, so, self.planner.spot_target(spot))
        self._release_lease()
        got = self.spot_of_position(block.entity.pose.p)
        h.detail.update(block=block.id, color=block.color, spot=spot)
        if got != spot:
            raise SkillError(f"{block.id} came to rest {'on spot %d' % got if got else 'off the spots'}")
        block.state = "spot"
        self._events.append(BlockPlaced(t=self.t, member=self.robot_name, spot=spot, color=block.color, block=block.id))

    def _g_return_block(self, h, spot):
        workspace_and_index(spot)
        if self._held is not None:
            raise SkillError(f"already holding {self._held.id}")
        so = self.lab.shared_table.robot_standoff()
        if not self._at_line(so):
            raise SkillError("not at the shared table (navigate there first)")
        block = self.spot_blocks().get(spot)
        if block is None:
            raise SkillError(f"spot {spot} is empty")
        yield from self._acquire_lease(h)
        yield from self._g_pick_block(h, block, so, f"spot:{spot}")
        self._release_lease()
        yield from self._g_navigate(h, "conveyor", light=False)
        cv_so = self.lab.conveyor.robot_pose()
        block = yield from self._g_place_at(h, cv_so, self.planner.conveyor_target(), self.planner.conveyor_roll())
        block.state = "conveyor"
        h.detail.update(block=block.id, color=block.color, spot=spot)
        self._events.append(BlockOnConveyor(t=self.t, block=block.id, color=block.color, spot=spot))

    def _g_recover(self, h):
        """After a skill stopped mid-motion (a cancel, a failure): the arm back to the carry pose where the robot
        stands, before anything else moves it."""
        if self._stopped_mid_motion:
            self._stopped_mid_motion = False
            yield from self._follow(h, self.planner.joints(self._q_cmd, self.planner.carry_pose(self._q_cmd), "recover"))

    def _g_pick_and_place(self, h, color, spot):
        workspace_and_index(spot)
        if spot in self.spot_blocks():
            raise SkillError(f"spot {spot} is occupied")
        yield from self._g_recover(h)
        if self._held is not None:  # still holding one from a cancelled skill: place it if it is the colour asked
            if self._held.color != color:
                raise SkillError(f"already holding {self._held.id}, not a {color} block")
            yield from self._g_navigate(h, f"spot:{spot}", light=True)
            yield from self._g_place(h, spot)
            return
        block = self._robot_block(color)
        if block is None:
            raise SkillError(f"no free {color} block on the robot's tables")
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
            raise SkillError(f"spot {spot} is empty")
        yield from self._g_recover(h)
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
