"""A restarted dispatch planner's replay of the recording (planner.dispatch.recovery.rebuild), on a recording
written here: what members said after the last recorded tick came while the planner was down, so no live copy
follows, and the replay must hand it to the loop (the fault study's pilot-057: a planner restarted at 263 s never
heard Burra finish fetch24 at 263 s and the session ran to max_time)."""
from __future__ import annotations

import sqlite3

from planner.dispatch.recovery import rebuild
from protocols import codec
from protocols.keys import TeamKeys
from protocols.messages import AckFinish, AckStart, Tick

K = TeamKeys("t")


class Loop:
    """A dispatch loop that remembers what it was handed, and when."""
    members = ("burra",)

    def __init__(self) -> None:
        self.heard: list[tuple[str, float]] = []

    def on_action(self, env, now):
        self.heard.append((env.kind, now))
        return []

    on_world = on_action

    def on_member(self, member, alive):
        pass

    def on_tick(self, tick, now):
        self.heard.append(("tick", now))
        return []

    def recorded_dispatch(self, d):
        pass

    def resume(self, why):
        return []


def _recording(path, rows):
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE messages (id INTEGER PRIMARY KEY, time REAL NOT NULL, wall REAL NOT NULL, key TEXT "
                "NOT NULL, sender TEXT NOT NULL, seq INTEGER NOT NULL, kind TEXT NOT NULL, body TEXT NOT NULL, "
                "payload BLOB)")
    for key, sender, seq, t, body in rows:
        env = codec.make("t", sender, seq, t, body)
        con.execute("INSERT INTO messages (time, wall, key, sender, seq, kind, body, payload) VALUES (?,0,?,?,?,?,'',?)",
                    (t, key, sender, seq, env.kind, codec.encode(env)))
    con.commit()
    con.close()


def test_what_a_member_said_after_the_last_recorded_tick_is_replayed_too(tmp_path):
    path = tmp_path / "session.sqlite"
    tick = lambda n: (K.clock, "clock", n, float(n), Tick(tick=n, time=float(n), dt=1.0, mode="lockstep"))  # noqa: E731
    _recording(path, [tick(0), (K.action("burra"), "burra", 0, 0.5, AckStart(member="burra", subtask="f1")),
                      tick(1), tick(2),
                      (K.action("burra"), "burra", 1, 2.0, AckFinish(member="burra", subtask="f1"))])
    loop = Loop()
    r = rebuild(loop, path, K, "planner")
    assert r.ticks == 3 and r.last_time == 2.0
    assert loop.heard == [("tick", 0.0), ("ack_start", 1.0), ("tick", 1.0), ("tick", 2.0), ("ack_finish", 2.0)]
    assert r.seen == {("burra", 0), ("burra", 1)}  # a live copy, if one came, is not handled twice
