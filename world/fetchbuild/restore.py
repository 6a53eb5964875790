"""What a restarted fetch/build world rebuilds from the team's recording (``session.sqlite``, #17), as
``world.dispatch.restore`` reads it: the time of the last tick, each kit fetched or built (the lab's prefetched ones
are so from the start), where the PR2's base and the humans stood in the last pose snapshot."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from world.dispatch import restore
from world.geometry import Pose2


@dataclass
class Recorded:
    t: float = 0.0
    kits: dict[int, tuple[str, str, str]] = field(default_factory=dict)  # kit -> (state, by, station)
    robot_base: Pose2 | None = None
    humans: dict[str, tuple[float, float, float]] = field(default_factory=dict)


def read_recording(path: str | Path, robot: str, humans: tuple[str, ...]) -> Recorded:
    rec = restore.read_recording(path, (robot, *humans))
    base = rec.bodies.get(robot)
    return Recorded(rec.t, rec.parts, None if base is None else Pose2(*base),
                    {n: p for n, p in rec.bodies.items() if n in humans})
