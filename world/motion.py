"""Ruckig trajectories within a robot's limits (the Fetch's and the PR2's), and the Fetch arm's closed-form IK.

Every motion is a ``Segment``: one Ruckig trajectory (offline, time-synchronised, from rest to rest) sampled at
the physics rate. A skill is a list of segments, and its duration is the sum of the segments' durations; the
gripper segments last at least the stated fixed closing / opening time (``lab.robot.close_s`` / ``open_s``)
and a release is followed by a fixed settle wait (``settle_s``). The labs' planners build on ``SegmentPlanner``:
``world.kitting.motions.MotionPlanner`` (the Fetch) and ``world.fetchbuild.motions.PR2Planner``.

- The base moves along the straight line to its goal while it turns: a two-DoF Ruckig problem (distance along
  the line, yaw), so the base's speed never exceeds 1.0 m/s nor its acceleration 0.35 m/s^2 in any direction.
- The torso and the arm move in joint space. Arm poses come from a closed-form IK for a gripper pointing
  straight down with shoulder pan, upper-arm roll and forearm roll at zero (the base aligns the arm's plane
  with the target): shoulder lift, elbow flex and wrist flex then form a planar three-link chain.

Ruckig's community edition does not enforce position limits: every sampled segment is checked against the
joint limits and for finite values here, before anything reaches a drive (a NaN target poisons the
articulation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Trajectory

from world.geometry import Pose2
from world.robots.fetch import Fetch

# Physics steps a simulated second, for every lab (the worlds step at it; segments are sampled at it). 50 Hz, not
# 250: a moving 13-joint articulation costs PhysX 50-80 us a step whatever the step's length, so the rate is what a
# simulated second costs. Measured on the kitting lab, 250 -> 50 Hz: the base and arm track their Ruckig targets
# within 2.8 mm / 4.7 mrad (0.7 mm / 1.1 mrad at 250 Hz), the grasp offset (8.0 mm), the held block's slip (1 um)
# and the placements (0.01 mm off the spots) are unchanged, and a pick's duration moves by under 0.5 %.
RATE_HZ = 50.0
BASE = (0, 1, 2)
TORSO = 3
ARM = tuple(range(4, 11))
FINGERS = (11, 12)
UPPER = (TORSO,) + ARM + FINGERS  # everything but the base

# m / rad: a base correction smaller than this is no motion. The base tracks its targets to about a millimetre, and
# a block settling after the start moves a few micrometres (more at coarser physics steps), which would otherwise
# cost a jerk-limited "align" move of some 50 ms for nothing.
BASE_DEADBAND = 1e-4
FINGER_OPEN = 0.035  # each finger, m: 7 cm between the pads, clears neighbouring blocks 9 cm apart
FINGER_HOLD_CLEARANCE = 0.0005  # pads stop this far outside a held block's faces


@dataclass(frozen=True)
class Segment:
    """One Ruckig trajectory sampled every 1/rate s: ``q[k]``, ``qd[k]`` at time ``min(k / rate, duration)``."""

    name: str
    duration: float
    q: np.ndarray  # (n + 1, dof); q[0] = start, q[-1] = goal
    qd: np.ndarray
    indices: tuple[int, ...]  # joints that move
    action: str | None = None  # what happens at the end: "attach" / "release" (world executor)

    @property
    def start(self) -> np.ndarray:
        return self.q[0]

    @property
    def goal(self) -> np.ndarray:
        return self.q[-1]

    @property
    def steps(self) -> int:
        return len(self.q) - 1

    def max_speed(self, indices) -> float:
        """Largest sampled speed over ``indices`` taken together (Euclidean), e.g. the base's (0, 1)."""
        return float(np.max(np.linalg.norm(self.qd[:, list(indices)], axis=1)))


def total_duration(segments) -> float:
    return float(sum(s.duration for s in segments))


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class ArmIK:
    """Closed-form IK: TCP at (forward, z) in the base frame, gripper pointing down, given torso height."""

    def __init__(self, spec=Fetch):
        torso = spec.joint("torso_lift_joint").origin
        pan = spec.joint("shoulder_pan_joint").origin
        lift = spec.joint("shoulder_lift_joint").origin
        self.shoulder_x = torso[0] + pan[0] + lift[0]
        self.shoulder_z0 = torso[2] + pan[2] + lift[2]
        self.l1 = spec.joint("upperarm_roll_joint").origin[0] + spec.joint("elbow_flex_joint").origin[0]
        self.l2 = spec.joint("forearm_roll_joint").origin[0] + spec.joint("wrist_flex_joint").origin[0]
        self.l3 = spec.joint("wrist_roll_joint").origin[0] + spec.joint("gripper_axis").origin[0]
        lo, hi, *_ = spec.limits()
        self.lo, self.hi = lo, hi

    def solve(self, forward: float, z: float, torso: float, roll: float = 0.0) -> np.ndarray:
        """The seven arm joint values; raises ValueError when out of reach or out of the joint limits."""
        wx = forward - self.shoulder_x
        wz = z + self.l3 - (self.shoulder_z0 + torso)
        d2 = wx * wx + wz * wz
        c = (d2 - self.l1 ** 2 - self.l2 ** 2) / (2 * self.l1 * self.l2)
        if not -1.0 <= c <= 1.0:
            raise ValueError(f"TCP ({forward:.3f}, {z:.3f}) out of reach at torso {torso:.3f}")
        phi = math.acos(c)  # elbow flex, > 0: elbow up (positive pitch is downward)
        alpha = math.atan2(-wz, wx)
        th1 = alpha - math.atan2(self.l2 * math.sin(phi), self.l1 + self.l2 * math.cos(phi))
        arm = np.array([0.0, th1, 0.0, phi, 0.0, math.pi / 2 - th1 - phi, roll])
        lo, hi = self.lo[4:11], self.hi[4:11]
        if np.any(arm < lo - 1e-9) or np.any(arm > hi + 1e-9):
            raise ValueError(f"IK solution {np.round(arm, 3)} outside the joint limits")
        return arm


def tcp_offset_in_base(offset_tcp, roll: float) -> np.ndarray:
    """A vector given in the TCP frame (gripper pointing down, wrist roll ``roll``) in the base frame
    (forward, left, up)."""
    ox, oy, oz = offset_tcp
    s, c = math.sin(roll), math.cos(roll)
    return np.array([oy * s + oz * c, oy * c - oz * s, -ox])


class SegmentPlanner:
    """Ruckig segments within a robot's joint limits: waits, joint moves of ``MOVING`` joints, and base
    drives. The Fetch's and the PR2's planners add their poses and skills on top."""

    MOVING: tuple[int, ...] = UPPER  # the joints ``joints()`` may move (never the base)

    def __init__(self, spec, rate: float = RATE_HZ, sample: bool = True):
        """``sample=False`` plans durations only: segments then hold just their start and goal."""
        self.spec = spec
        self.rate = rate
        self.sample = sample
        self.lo, self.hi, self.vmax, self.amax, self.jmax = spec.limits()
        self._otg = {}

    # ---- primitives ---------------------------------------------------------------------------------
    def _ruckig(self, dofs: int) -> Ruckig:
        if dofs not in self._otg:
            self._otg[dofs] = Ruckig(dofs)
        return self._otg[dofs]

    def _solve(self, start, goal, vmax, amax, jmax, min_duration=0.0) -> Trajectory:
        n = len(start)
        inp = InputParameter(n)
        inp.current_position = list(map(float, start))
        inp.target_position = list(map(float, goal))
        inp.current_velocity = [0.0] * n
        inp.current_acceleration = [0.0] * n
        inp.target_velocity = [0.0] * n
        inp.target_acceleration = [0.0] * n
        inp.max_velocity = list(map(float, vmax))
        inp.max_acceleration = list(map(float, amax))
        inp.max_jerk = list(map(float, jmax))
        if min_duration > 0:
            inp.minimum_duration = float(min_duration)
        traj = Trajectory(n)
        res = self._ruckig(n).calculate(inp, traj)
        if res not in (Result.Working, Result.Finished):
            raise ValueError(f"Ruckig failed: {res}")
        return traj

    def _times(self, duration: float) -> np.ndarray:
        if not self.sample:
            return np.array([0.0, duration])
        # The nearest whole number of physics steps, not the next one up: a skill's segments then take their
        # planned time on average (rounding every segment up added h/2 a segment, 0.24 s a pick at 50 Hz); the
        # goal is the last target either way, and a Ruckig trajectory ends at rest.
        n = max(1, round(duration * self.rate))
        return np.minimum(np.arange(n + 1) / self.rate, duration)

    def _finish(self, name, duration, q, qd, indices, action=None) -> Segment:
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            raise ValueError(f"segment {name}: non-finite samples")
        tol = 1e-6
        if np.any(q < self.lo - tol) or np.any(q > self.hi + tol):
            bad = np.nonzero(np.any(q < self.lo - tol, axis=0) | np.any(q > self.hi + tol, axis=0))[0]
            raise ValueError(f"segment {name}: joints {[self.spec.joint_names[i] for i in bad]} leave their limits")
        q.setflags(write=False)
        qd.setflags(write=False)
        return Segment(name, float(duration), q, qd, tuple(indices), action)

    def hold(self, q, seconds: float, name: str = "wait", action: str | None = None) -> Segment:
        """Stand still for ``seconds`` (a fixed time, e.g. settling after a release)."""
        q = np.asarray(q, float)
        ts = self._times(seconds)
        return self._finish(name, seconds, np.repeat(q[None], len(ts), 0), np.zeros((len(ts), len(q))), (), action)

    def joints(self, q, goal, name: str, min_duration: float = 0.0, action: str | None = None) -> Segment:
        """The ``MOVING`` joints from ``q`` to ``goal`` in joint space (full vectors; the base must not move)."""
        q = np.asarray(q, float)
        goal = np.asarray(goal, float)
        if np.any(np.abs(goal[list(BASE)] - q[list(BASE)]) > 1e-9):
            raise ValueError("joints(): the base moves only through base()")
        idx = [i for i in self.MOVING if abs(goal[i] - q[i]) > 1e-9]
        if not idx:
            return self.hold(q, min_duration, name, action)
        traj = self._solve(q[idx], goal[idx], self.vmax[idx], self.amax[idx], self.jmax[idx], min_duration)
        ts = self._times(traj.duration)
        Q = np.repeat(q[None], len(ts), 0)
        QD = np.zeros_like(Q)
        for k in range(1, len(ts) - 1):
            p, v, _ = traj.at_time(float(ts[k]))
            Q[k, idx] = p
            QD[k, idx] = v
        Q[-1, idx] = goal[idx]
        QD[-1, idx] = 0.0
        return self._finish(name, traj.duration, Q, QD, idx, action)

    def base(self, q, goal: Pose2, name: str = "navigate") -> Segment:
        """The base along the straight line to ``goal``, turning on the way (shortest way round)."""
        q = np.asarray(q, float)
        x0, y0, yaw0 = q[0], q[1], q[2]
        dx, dy = goal.x - x0, goal.y - y0
        dist = math.hypot(dx, dy)
        dyaw = wrap_angle(goal.yaw - yaw0)
        if dist < BASE_DEADBAND and abs(dyaw) < BASE_DEADBAND:
            return self.hold(q, 0.0, name)
        ux, uy = (dx / dist, dy / dist) if dist > 1e-9 else (0.0, 0.0)
        lin = (self.vmax[0], self.amax[0], self.jmax[0])
        ang = (self.vmax[2], self.amax[2], self.jmax[2])
        traj = self._solve([0.0, 0.0], [dist, dyaw], [lin[0], ang[0]], [lin[1], ang[1]], [lin[2], ang[2]])
        ts = self._times(traj.duration)
        Q = np.repeat(q[None], len(ts), 0)
        QD = np.zeros_like(Q)
        for k in range(1, len(ts) - 1):
            (s, a), (sd, ad), _ = traj.at_time(float(ts[k]))
            Q[k, 0], Q[k, 1], Q[k, 2] = x0 + s * ux, y0 + s * uy, yaw0 + a
            QD[k, 0], QD[k, 1], QD[k, 2] = sd * ux, sd * uy, ad
        Q[-1, 0], Q[-1, 1], Q[-1, 2] = goal.x, goal.y, yaw0 + dyaw
        QD[-1, :3] = 0.0
        return self._finish(name, traj.duration, Q, QD, BASE)
