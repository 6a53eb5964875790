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
    """The lab as the recording last knew it: the world's events in order (a placement, a block taken off a spot)
    on top of its pose snapshots (which colour lies on each spot, where the bodies stand)."""
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        rec = Recorded()
        rec.t = float(con.execute("SELECT max(time) FROM messages WHERE kind = 'tick'").fetchone()[0] or 0.0)
        rows = con.execute("SELECT kind, body FROM messages WHERE kind IN ('block_placed', 'block_picked', "
                           "'block_on_conveyor', 'world_state') ORDER BY id").fetchall()
    finally:
        con.close()
    on: dict[int, tuple[str, str]] = {}  # spot -> (block, colour)
    in_hand: dict[str, str] = {}  # colour -> the block last picked up and not put on a spot since
    last_spots: tuple = ()  # the last snapshot's spot contents
    emptied: set[int] = set()  # spots an event emptied since that snapshot
    for kind, body in rows:
        b = json.loads(body)
        if kind == "block_placed":
            on[int(b["spot"])] = (b["block"], b["color"])
            if in_hand.get(b["color"]) == b["block"]:
                del in_hand[b["color"]]
        elif kind == "block_picked":
            in_hand[b["color"]] = b["block"]
            if str(b.get("source", "")).startswith("spot:"):
                spot = int(b["source"].split(":", 1)[1])
                on.pop(spot, None)
                emptied.add(spot)
        elif kind == "block_on_conveyor":
            on.pop(int(b["spot"]), None)
            emptied.add(int(b["spot"]))
        else:  # a snapshot: a spot it shows empty (or another colour) holds nothing we know of
            spots = b.get("spots") or ()
            if spots:  # (a snapshot without spot contents says nothing about them)
                on = {sp: v for sp, v in on.items() if sp - 1 < len(spots) and spots[sp - 1] == v[1]}
                last_spots, emptied = tuple(spots), set()
            for name, x, y, _z, yaw in b.get("poses", ()):
                if name == robot:
                    rec.robot_base = Pose2(x, y, yaw)
                elif name == human:
                    rec.avatar = (x, y, yaw)
    # a block the last snapshot shows on a spot whose placement was never announced (the world died between the
    # release and its check): the block of that colour last picked up, else any of that colour (world.restore)
    for i, color in enumerate(last_spots):
        if color is not None and i + 1 not in on and i + 1 not in emptied:
            on[i + 1] = (in_hand.pop(color, f"any:{color}"), color)
    rec.on_spots = {sp: block for sp, (block, _c) in on.items()}
    return rec
