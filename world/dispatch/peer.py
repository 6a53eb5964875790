"""A dispatch lab's world peer (001 / 003 fetch/build, 004 pilot): the lab in SAPIEN physics as a member of the team.

It steps physics with the clock, serves the bodies' skill interface (``skill/<member>``, ``world.lab_peer``: a
request answered at once, accepted with the expected duration or refused with the reason; an accepted skill starts
at the first tick after the request; cancels; the emergency stop), and publishes every physical fact
(``world/event``) and the poses (``world/state``: every body, then every part as ``<part><id>``). A restarted world
rebuilds the lab from the team's recording (``world.dispatch.restore``) before it serves.

A lab's peer gives its settings, its ``wing`` (its scenario loader and world class) and the members whose bodies the
world moves (``bodies``), its request check (``check``), its expected durations (``expected``) and how an accepted
request starts (``start``).
"""
from __future__ import annotations

import importlib
import math
from pathlib import Path
from typing import Callable, ClassVar

from protocols.events import KitBuilt, KitFetched
from protocols.messages import Pose, Tick, WorldState

from ..lab_peer import LabPeer
from .restore import read_recording


class DispatchWorldPeer(LabPeer):
    moves = (KitFetched, KitBuilt)  # a pose publication follows soon after these
    # the lab: (its name for the log, its scenario loader, its world class as "module:Class")
    wing: ClassVar[tuple[str, Callable, str]] = ("dispatch", None, "")

    def setup(self) -> None:
        _, load_lab, world_type = self.wing
        module, cls = world_type.split(":")
        world_class = getattr(importlib.import_module(module), cls)  # SAPIEN is imported by the world peer only
        self.lab = load_lab(self.params.lab)
        self.world = world_class(self.lab, seed=self.settings.seed, **self.bodies())
        s = self.settings
        if s.restarted and s.recording and Path(s.recording).exists():  # a restart: the lab as recorded
            rec = read_recording(s.recording, self.world.members())
            self.world.restore_from(rec)
            self.now = rec.t
            self.log.warning("restarted: the lab rebuilt from %s at t=%.1f: %d %ss fetched or built",
                             s.recording, rec.t, len(rec.parts), self.world.PART)
        self.world.enable_view(self.params.view_every)
        self.serve_bodies(self.world.members())

    def bodies(self) -> dict:
        """The world's keyword arguments that name the members whose bodies it moves."""
        return {}

    def on_tick(self, tick: Tick) -> None:
        self.start_due(tick)
        self.step_and_publish(tick)

    def _publish_state(self) -> None:
        bodies, parts = self.world.published_poses()
        poses = [Pose(n, x, y, 0.0, yaw) for n, x, y, yaw in bodies]
        for k, (x, y, z, qw, _qx, _qy, qz) in parts.items():
            poses.append(Pose(f"{self.world.PART}{k}", x, y, z, 2 * math.atan2(qz, qw)))
        self.publish(self.keys.world_state, WorldState(poses=tuple(poses)))

    def teardown(self) -> None:
        self.log.info("%s world: %.1f s simulated, %d zone violations", self.wing[0], self.world.t,
                      self.world.monitor.violations)
