"""What a restarted dispatch world rebuilds from the team's recording (``session.sqlite``, #17): the time of the
last tick, each part fetched or built (the world's ``kit_fetched`` / ``kit_built`` events, in order), and where each
body (robot base, person) stood in the last pose snapshot (``world_state``). A part in hand when the world died is
not in it: the part lies where it started (a departure)."""
from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Recorded:
    t: float = 0.0
    parts: dict[int, tuple[str, str, str]] = field(default_factory=dict)  # part -> (fetched | built, by, station)
    bodies: dict[str, tuple[float, float, float]] = field(default_factory=dict)  # member -> (x, y, heading)


def read_recording(path: str | Path, bodies: tuple[str, ...]) -> Recorded:
    """The lab as recorded, for the members ``bodies`` (the others' poses are left out)."""
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        rec = Recorded()
        rec.t = float(con.execute("SELECT max(time) FROM messages WHERE kind = 'tick'").fetchone()[0] or 0.0)
        for kind, body in con.execute("SELECT kind, body FROM messages WHERE kind IN ('kit_fetched', 'kit_built') "
                                      "ORDER BY id"):
            b = json.loads(body)
            rec.parts[int(b["kit"])] = ("fetched", b["member"], "") if kind == "kit_fetched" else \
                ("built", b["member"], b.get("station", ""))
        last = con.execute("SELECT body FROM messages WHERE kind = 'world_state' ORDER BY id DESC LIMIT 1").fetchone()
    finally:
        con.close()
    for name, x, y, _z, yaw in (json.loads(last[0]).get("poses", ()) if last else ()):
        if name in bodies:
            rec.bodies[name] = (x, y, yaw)
    return rec
