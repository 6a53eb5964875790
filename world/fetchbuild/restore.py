"""What a restarted fetch/build world rebuilds from the team's recording (``session.sqlite``, #17): the time of the
last tick, each kit fetched or built (``kit_fetched`` / ``kit_built``, and the lab's prefetched ones), where the
PR2's base and the humans stood in the last pose snapshot."""
from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path

from world.geometry import Pose2


@dataclass
class Recorded:
    t: float = 0.0
    kits: dict[int, tuple[str, str, str]] = field(default_factory=dict)  # kit -> (state, by, station)
    robot_base: Pose2 | None = None
    humans: dict[str, tuple[float, float, float]] = field(default_factory=dict)


def read_recording(path: str | Path, robot: str, humans: tuple[str, ...]) -> Recorded:
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        rec = Recorded()
        rec.t = float(con.execute("SELECT max(time) FROM messages WHERE kind = 'tick'").fetchone()[0] or 0.0)
        for kind, body in con.execute("SELECT kind, body FROM messages WHERE kind IN ('kit_fetched', 'kit_built') "
                                      "ORDER BY id"):
            b = json.loads(body)
            rec.kits[int(b["kit"])] = ("fetched", b["member"], "") if kind == "kit_fetched" else \
                ("built", b["member"], b.get("station", ""))
        last = con.execute("SELECT body FROM messages WHERE kind = 'world_state' ORDER BY id DESC LIMIT 1").fetchone()
    finally:
        con.close()
    for name, x, y, _z, yaw in (json.loads(last[0]).get("poses", ()) if last else ()):
        if name == robot:
            rec.robot_base = Pose2(x, y, yaw)
        elif name in humans:
            rec.humans[name] = (x, y, yaw)
    return rec
