"""The emergency stop in physics: while it is engaged a robot's skill does not advance and its drives hold.

The arm, torso and fingers stop within one physics step (a category-0 stop: their joint velocities are set to
zero and the drives hold the positions they had). A moving base cannot stop at once: it brakes at the
acceleration limit of its joints (``spec.limits()``) and holds where it came to rest. On release the skill goes
on from the trajectory sample where it was held (the drives pull a base that braked past it back onto its path).
"""
from __future__ import annotations

import numpy as np


class Brake:
    """Holds one robot (a ``world.robots.fetch.FetchRobot``) still, one ``step()`` per physics substep."""

    def __init__(self, robot, h: float):
        self.robot, self.h = robot, h
        q = robot.qpos()
        # The base's speed is the velocity it is driven at (the drives' feed-forward targets, which its positions
        # follow to the millimetre): PhysX's reported joint velocity of a driven joint lags it by about h * the
        # drive's bandwidth (4 % at 250 Hz, half at 50 Hz), which would brake too short.
        v = np.array([float(j.drive_velocity_target[0]) for j in robot.joints])
        self.base = robot.BASE
        self.decel = robot.spec.limits()[3][self.base]
        self.hold = q.copy()
        self.v = np.zeros_like(v)
        self.v[self.base] = v[self.base]  # the base keeps its speed and brakes; every other joint stops now
        stopped = self.v.copy()
        robot.articulation.set_qvel(stopped.astype(np.float32))
        robot.set_targets(self.hold, self.v, range(robot.dof))

    def step(self) -> None:
        b = self.base
        vb = self.v[b]
        # one braking time for every axis of the base (the longest any needs at its limit), so it stops on its line
        left = float(np.max(np.abs(vb) / self.decel))
        self.v[b] = vb * max(0.0, 1.0 - self.h / left) if left > self.h else 0.0
        self.hold[b] += self.v[b] * self.h
        self.robot.set_targets(self.hold, self.v, range(b.start, b.stop))

    @property
    def at_rest(self) -> bool:
        return not np.any(self.v)
