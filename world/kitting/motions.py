"""The Fetch's motions in the kitting lab (000 IV.A): navigation, arm poses, pick and place sequences, and the
durations of the robot's kitting tasks measured from them (``robot_task_durations``), without physics."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from world.geometry import Pose2
from world.kitting.lab import N_SPOTS, Lab
from world.motion import (FINGER_HOLD_CLEARANCE, FINGER_OPEN, RATE_HZ, TORSO, ArmIK, Segment, SegmentPlanner,
                          tcp_offset_in_base, total_duration, wrap_angle)
from world.robots.fetch import Fetch


class MotionPlanner(SegmentPlanner):
    """Plans the Fetch's motions in the lab: navigation, arm poses, pick and place sequences."""

    def __init__(self, lab: Lab, spec=Fetch, rate: float = RATE_HZ, sample: bool = True):
        """``sample=False`` plans durations only: segments then hold just their start and goal."""
        super().__init__(spec, rate, sample)
        self.lab = lab
        self.ik = ArmIK(spec)
        self.r = lab.robot

    # ---- poses ----------------------------------------------------------------------------------------
    def arm_pose(self, q, forward: float, z: float, roll: float = 0.0, fingers: float | None = None) -> np.ndarray:
        """``q`` with the torso at the work height and the TCP at (forward, z) in the base frame, pointing down."""
        out = np.array(q, float)
        out[TORSO] = self.r.work_torso
        out[4:11] = self.ik.solve(forward, z, self.r.work_torso, roll)
        if fingers is not None:
            out[11] = out[12] = fingers
        return out

    def carry_pose(self, q, roll: float = 0.0) -> np.ndarray:
        return self.arm_pose(q, self.r.carry_forward, self.r.carry_height, roll)

    def ready_q(self, base: Pose2) -> np.ndarray:
        """The robot at ``base`` with the arm in the carry pose and the gripper open."""
        q = np.zeros(len(self.spec.joint_names))
        q[0], q[1], q[2] = base.x, base.y, base.yaw
        return self.arm_pose(q, self.r.carry_forward, self.r.carry_height, 0.0, FINGER_OPEN)

    @staticmethod
    def aligned(standoff: Pose2, target_xy) -> tuple[Pose2, float]:
        """The base pose on the stand-off line (through ``standoff``, across its heading) with ``target_xy``
        straight ahead, and the target's forward distance from it."""
        fx, fy = standoff.forward()
        lx, ly = standoff.lateral()
        ddx, ddy = target_xy[0] - standoff.x, target_xy[1] - standoff.y
        lat = ddx * lx + ddy * ly
        fwd = ddx * fx + ddy * fy
        return Pose2(standoff.x + lat * lx, standoff.y + lat * ly, standoff.yaw), fwd

    # ---- skills -----------------------------------------------------------------------------------------
    def pick(self, q, standoff: Pose2, block_center, roll: float = 0.0) -> list[Segment]:
        """Align on the stand-off line, pre-grasp, grasp, close (attach), lift, carry."""
        half = self.lab.block_size / 2
        base, fwd = self.aligned(standoff, block_center[:2])
        segs = [self.base(q, base, "align")]
        qa = segs[-1].goal
        z_grasp = block_center[2] + self.r.grasp_offset
        pre = self.arm_pose(qa, fwd, z_grasp + self.r.approach_height, roll, FINGER_OPEN)
        segs.append(self.joints(qa, pre, "pre_grasp"))
        grasp = self.arm_pose(pre, fwd, z_grasp, roll)
        segs.append(self.joints(pre, grasp, "grasp"))
        closed = grasp.copy()
        closed[11] = closed[12] = half + FINGER_HOLD_CLEARANCE
        segs.append(self.joints(grasp, closed, "close", min_duration=self.r.close_s, action="attach"))
        lift = self.arm_pose(closed, fwd, z_grasp + self.r.approach_height, roll)
        segs.append(self.joints(closed, lift, "lift"))
        segs.append(self.joints(lift, self.carry_pose(lift, 0.0), "carry"))
        return segs

    def place(self, q, standoff: Pose2, block_target, offset_tcp=None, roll: float = 0.0) -> list[Segment]:
        """Align, pre-place, place, open (release), settle, retreat, carry. ``block_target`` is where the
        block's centre should be when released; ``offset_tcp`` the held block's centre in the TCP frame."""
        if offset_tcp is None:
            offset_tcp = (self.r.grasp_offset, 0.0, 0.0)
        off = tcp_offset_in_base(offset_tcp, roll)  # forward, left, up
        # The TCP target in the world: block target minus the offset turned by the base's final yaw.
        c, s = math.cos(standoff.yaw), math.sin(standoff.yaw)
        tcp_xy = (block_target[0] - (off[0] * c - off[1] * s), block_target[1] - (off[0] * s + off[1] * c))
        tcp_z = block_target[2] - off[2]
        base, fwd = self.aligned(standoff, tcp_xy)
        segs = [self.base(q, base, "align")]
        qa = segs[-1].goal
        pre = self.arm_pose(qa, fwd, tcp_z + self.r.approach_height, roll)
        segs.append(self.joints(qa, pre, "pre_place"))
        down = self.arm_pose(pre, fwd, tcp_z, roll)
        segs.append(self.joints(pre, down, "place"))
        opened = down.copy()
        opened[11] = opened[12] = FINGER_OPEN
        segs.append(self.joints(down, opened, "open", min_duration=self.r.open_s, action="release"))
        segs.append(self.hold(opened, self.r.settle_s, "settle"))
        up = self.arm_pose(opened, fwd, tcp_z + self.r.approach_height, roll)
        segs.append(self.joints(opened, up, "retreat"))
        segs.append(self.joints(up, self.carry_pose(up, 0.0), "carry"))
        return segs

    def navigate(self, q, goal: Pose2) -> list[Segment]:
        return [self.base(q, goal, "navigate")]

    # ---- the lab's places --------------------------------------------------------------------------------
    def block_rest_center(self, xy, surface_z: float) -> tuple[float, float, float]:
        return (xy[0], xy[1], surface_z + self.lab.block_size / 2)

    def spot_target(self, spot: int) -> tuple[float, float, float]:
        x, y, z = self.lab.spot_position(spot)
        return (x, y, z + self.lab.block_size / 2 + self.r.place_drop)

    def conveyor_target(self) -> tuple[float, float, float]:
        cv = self.lab.conveyor
        return (cv.drop_point[0], cv.drop_point[1], cv.height + self.lab.block_size / 2 + self.r.place_drop)

    def conveyor_roll(self) -> float:
        """Wrist roll at the belt: the fingers close along the belt's normal in the plane, so the block
        rides out between the pads instead of into one."""
        cv = self.lab.conveyor
        dyaw = wrap_angle(cv.yaw() - cv.robot_standoff[2])
        return 0.0 if abs(math.sin(dyaw)) < 0.5 else math.pi / 2

    def pick_and_place(self, q, table_name: str, block_center, spot: int) -> list[list[Segment]]:
        """Phases of a robot placement: navigate to the table, pick, navigate to the shared table, place."""
        table = self.lab.table(table_name)
        so = table.standoff()
        phases = []
        pick_base, _ = self.aligned(so, block_center[:2])
        phases.append(self.navigate(q, pick_base))
        phases.append(self.pick(phases[-1][-1].goal, so, block_center))
        shared = self.lab.shared_table.robot_standoff()
        target = self.spot_target(spot)
        place_base, _ = self.aligned(shared, target[:2])
        phases.append(self.navigate(phases[-1][-1].goal, place_base))
        phases.append(self.place(phases[-1][-1].goal, shared, target))
        return phases

    def return_to_conveyor(self, q, spot: int) -> list[list[Segment]]:
        """Phases of a return: navigate to the spot, pick it, navigate to the belt, set it down there."""
        shared = self.lab.shared_table.robot_standoff()
        x, y, z = self.lab.spot_position(spot)
        center = self.block_rest_center((x, y), z)
        pick_base, _ = self.aligned(shared, (x, y))
        phases = [self.navigate(q, pick_base)]
        phases.append(self.pick(phases[-1][-1].goal, shared, center))
        cv_pose = self.lab.conveyor.robot_pose()
        tgt = self.conveyor_target()
        drop_base, _ = self.aligned(cv_pose, tgt[:2])
        phases.append(self.navigate(phases[-1][-1].goal, drop_base))
        phases.append(self.place(phases[-1][-1].goal, cv_pose, tgt, roll=self.conveyor_roll()))
        return phases


def _phase_total(phases) -> float:
    return float(sum(total_duration(p) for p in phases))


@lru_cache(maxsize=8)
def _durations_cached(lab: Lab) -> dict:
    mp = MotionPlanner(lab, sample=False)
    home = mp.ready_q(lab.shared_table.robot_standoff())
    out: dict = {}
    for prox in ("near", "far"):
        table = next(t for t in lab.tables_of("robot") if t.proximity == prox)
        times = []
        for _color, _k, (x, y, z) in table.slots():
            center = mp.block_rest_center((x, y), z)
            for spot in range(1, N_SPOTS + 1):
                times.append(_phase_total(mp.pick_and_place(home, table.name, center, spot)))
        out[f"pick_place_{prox}_s"] = float(np.mean(times))
        out[f"pick_place_{prox}_min_s"] = float(np.min(times))
        out[f"pick_place_{prox}_max_s"] = float(np.max(times))
    rets = [_phase_total(mp.return_to_conveyor(home, s)) for s in range(1, N_SPOTS + 1)]
    out["return_s"] = float(np.mean(rets))
    out["return_min_s"] = float(np.min(rets))
    out["return_max_s"] = float(np.max(rets))
    out["conveyor_ride_s"] = float(lab.conveyor.ride_time(lab.block_size))
    return out


def robot_task_durations(lab: Lab) -> dict:
    """The robot's nominal task durations (s) from its motions, averaged over blocks and spots.

    Convention: every task starts with the robot at the shared table's stand-off (centre), arm in the carry
    pose. ``pick_place_near_s`` / ``pick_place_far_s``: navigate to the block on the near / far table, pick,
    navigate to the spot, place (ends at the shared table). ``return_s``: navigate to the spot, pick the block,
    navigate to the conveyor, set it down on the belt (ends at the belt); ``conveyor_ride_s`` is the belt's
    time to carry it to the human's side. Also ``*_min_s`` / ``*_max_s`` over blocks and spots.
    """
    return dict(_durations_cached(lab))
