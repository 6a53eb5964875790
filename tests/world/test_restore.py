"""What a restarted kitting world reads from the recording: the block on each spot, from the world's events in order
and its pose snapshots (a block picked from a table is no snapshot; a snapshot shows a spot empty: nothing there)."""
from __future__ import annotations

import json
import sqlite3

from deploy.record.recorder import open_db
from world.kitting.restore import read_recording


def _write(path, rows):
    con = open_db(path)
    con.executemany("INSERT INTO messages(time, wall, key, sender, seq, kind, body, payload) VALUES (?,?,?,?,?,?,?,?)",
                    [(t, 0.0, "k", "world", i, kind, json.dumps({"kind": kind, **body}), None)
                     for i, (t, kind, body) in enumerate(rows)])
    con.commit()
    con.close()


def test_the_spots_come_from_the_events_and_the_snapshots(tmp_path):
    db = tmp_path / "session.sqlite"
    spots = [None] * 20
    spots[15] = "green"
    spots[13] = "blue"  # blue-r01 lies on spot 14, its placement not announced yet
    _write(db, [(1.0, "tick", {}),
                (4.0, "block_placed", {"member": "participant", "spot": 16, "color": "green", "block": "green-h05"}),
                (8.0, "block_picked", {"member": "fetch", "block": "pink-r05", "color": "pink", "source": "robot_near"}),
                (8.5, "block_picked", {"member": "fetch", "block": "blue-r01", "color": "blue", "source": "robot_far"}),
                (9.0, "world_state", {"poses": [["fetch", 1.0, 2.0, 0.0, 0.5], ["participant", 3.0, 4.0, 0.0, 0.1]],
                                      "spots": spots}),
                (12.0, "block_placed", {"member": "fetch", "spot": 6, "color": "pink", "block": "pink-r05"}),
                (13.0, "block_placed", {"member": "participant", "spot": 1, "color": "orange", "block": "orange-h06"}),
                (14.0, "block_picked", {"member": "participant", "block": "orange-h06", "color": "orange",
                                        "source": "spot:1"}),
                (14.5, "tick", {})])
    rec = read_recording(db, "fetch", "participant")
    # spot 6 after the last snapshot; spot 1 taken away; spot 14 only in the snapshot: the blue block last picked up
    assert rec.on_spots == {16: "green-h05", 6: "pink-r05", 14: "blue-r01"}
    assert rec.t == 14.5 and (rec.robot_base.x, rec.robot_base.y) == (1.0, 2.0) and rec.avatar == (3.0, 4.0, 0.1)
