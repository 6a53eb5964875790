"""What a restarted kitting world rebuilds from the team's recording (``session.sqlite``, #17): the time of the
last tick, the block lying on each spot (the last ``block_placed`` there, if the last pose snapshot still shows a
block of its colour), where the robot's base and the avatar stood in that snapshot."""
from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path

from world.geometry import Pose2


@dataclass
class Recorded:
    t: float = 0.0
    on_spots: dict[int, str] = field(default_factory=dict)  # spot -> block id
    robot_base: Pose2 | None = None
    avatar: tuple[float, float, float] | None = None


def read_recording(path: str | Path, robot: str, human: str) -> Recorded:
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        rec = Recorded()
        row = con.execute("SELECT max(time) FROM messages WHERE kind = 'tick'").fetchone()
        rec.t = float(row[0] or 0.0)
        placed: dict[int, tuple[str, str]] = {}  # spot -> (block, colour), the last placement there
        for (body,) in con.execute("SELECT body FROM messages WHERE kind = 'block_placed' ORDER BY id"):
            b = json.loads(body)
            placed[int(b["spot"])] = (b["block"], b["color"])
        last = con.execute("SELECT body FROM messages WHERE kind = 'world_state' ORDER BY id DESC LIMIT 1").fetchone()
    finally:
        con.close()
    if last is None:
        return rec
    state = json.loads(last[0])
    spots = state.get("spots") or ()
    for spot, (block, color) in placed.items():
        if spot - 1 < len(spots) and spots[spot - 1] == color:
            rec.on_spots[spot] = block
    for name, x, y, _z, yaw in state.get("poses", ()):
        if name == robot:
            rec.robot_base = Pose2(x, y, yaw)
        elif name == human:
            rec.avatar = (x, y, yaw)
    return rec
