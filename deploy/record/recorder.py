"""The recorder peer: every message on the team's keys into ``DIR/session.sqlite``.

Schema (what users analyse, e.g. ``pd.read_sql("select * from messages", con)``):

``messages``: one row per message received, in arrival order
    id       INTEGER  arrival order
    time     REAL     simulation seconds (the envelope's time; the recorder's clock for bad payloads)
    wall     REAL     wall-clock seconds (Unix time) at arrival
    key      TEXT     the Zenoh key expression
    sender   TEXT     the envelope's sender ('' if the payload did not decode)
    seq      INTEGER  the sender's sequence number (-1 if it did not decode)
    kind     TEXT     the body's kind (select_task, task_board, tick, ...), 'invalid' for a payload
                      that did not decode, 'member_up' / 'member_down' for liveliness changes,
                      'dropped' for a message refused by the second-line checks (docs/security.md)
    body     TEXT     the decoded body as JSON (for 'invalid': the decode error; for 'dropped':
                      {by, reason, kind, team[, more]}: who refused it, why, what it claimed to be,
                      and how many drops before it the peer left unreported: at most 50 a second)
    payload  BLOB     the bytes as they were on the wire (what ``mixteam replay`` publishes;
                      NULL for 'dropped': a forged message is never replayed)
  A 'dropped' row's key, sender and seq are the refused message's key and its claimed sender and seq;
  the recorder writes one for what it refused itself, and one for each report a peer (or the
  launcher) put on ``audit/<peer>``.
  indexes on time and on kind. ``ORDER BY time, sender, seq`` is the canonical order of a
  lockstep run (arrival order between senders within one tick is not deterministic).

``peers``: one row per process the launcher started
    name, kind, pid, started (Unix time), ended (Unix time), exit_code,
    instance (0, or n for the n-th restart of a member)
"""
from __future__ import annotations

import sqlite3
import time
from pathlib import Path

import msgspec

from protocols import codec
from protocols.messages import Tick
from protocols.peer import FAR_S, FAR_TICKS, Peer
from protocols.security import Dropped, decode_dropped

SCHEMA = """
CREATE TABLE IF NOT EXISTS messages (
    id INTEGER PRIMARY KEY, time REAL NOT NULL, wall REAL NOT NULL, key TEXT NOT NULL,
    sender TEXT NOT NULL, seq INTEGER NOT NULL, kind TEXT NOT NULL, body TEXT NOT NULL, payload BLOB
);
CREATE INDEX IF NOT EXISTS messages_time ON messages(time);
CREATE INDEX IF NOT EXISTS messages_kind ON messages(kind);
CREATE TABLE IF NOT EXISTS peers (
    name TEXT NOT NULL, kind TEXT NOT NULL, pid INTEGER, started REAL, ended REAL, exit_code INTEGER,
    instance INTEGER NOT NULL DEFAULT 0
);
"""


def open_db(path: str | Path) -> sqlite3.Connection:
    con = sqlite3.connect(str(path))
    con.execute("PRAGMA journal_mode=WAL")
    con.executescript(SCHEMA)
    return con


class RecorderSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    path: str = "session.sqlite"
    commit_every: float = 0.2  # wall seconds between commits


class Recorder(Peer):
    """Records every message once. Restarted after a crash (``restart = "on-failure"``, the launcher's default
    for the recorder), it opens the same file, asks every publisher's cache for what it holds
    (protocols.history) and records what its file lacks: what came while it was down, and what its last life
    had received but not yet committed."""
    kind = "recorder"
    settings_type = RecorderSettings
    drain_on_stop = 0.5

    def setup(self) -> None:
        self.db = open_db(self.params.path)
        # (key, sender, seq) of what the record holds -> whether it came live (else from a cache): a message is
        # recorded once; a copy from a cache is dropped in silence, a second live copy is a replay
        self._seen: dict[tuple[str, str, int], bool] = {
            row: True for row in self.db.execute("SELECT key, sender, seq FROM messages WHERE seq >= 0 AND "
                                                 "kind != 'dropped'")}
        self._members: dict[str, str] = dict(self.db.execute(  # member -> its last recorded member_up/down
            "SELECT sender, kind FROM messages WHERE kind IN ('member_up', 'member_down') ORDER BY id"))
        if self._seen:
            self.log.info("recorder back: %d messages in %s already; fetching what the publishers cache",
                          len(self._seen), self.params.path)
        self._rows: list[tuple] = []
        self._last_commit = time.monotonic()
        self._audit_prefix = self.keys.audit("x")[:-1]
        self._dt: float | None = None  # the clock's tick length, once a tick came
        # back after a crash: the clock is at least where the record left it
        last_tick = self.db.execute("SELECT coalesce(max(time), 0) FROM messages WHERE kind = 'tick'").fetchone()[0]
        self.now = float(last_tick)
        self._early: list[tuple] = []  # (key, envelope, payload) that came before the first tick
        self.subscribe(self.keys.everything, self._record, raw=True)
        if self.settings.restarted:
            self.fetch_cached(self.keys.everything, self._cached)  # what came while it was down
        self.watch_members()

    def _dropped_row(self, d: Dropped) -> tuple:
        body = msgspec.json.encode({"by": d.by, "reason": d.reason, "kind": d.kind, "team": d.team,
                                    **({"more": d.more} if d.more else {})}).decode()
        return (self.now, d.wall or time.time(), d.key, d.sender, d.seq, "dropped", body, None)

    def _cached(self, key: str, payload: bytes) -> None:
        self._record(key, payload, cached=True)

    def _record(self, key: str, payload: bytes, cached: bool = False) -> None:
        if key.startswith(self._audit_prefix):  # a peer's report of what it refused
            d = decode_dropped(payload)
            reporter = key[len(self._audit_prefix):]
            if d is not None and d.by == reporter:
                self._rows.append(self._dropped_row(d))
            else:
                self._rows.append(self._dropped_row(Dropped(by=self.name, key=key, sender=reporter,
                                                            reason="a malformed or forged audit report")))
            return
        env = codec.decode(payload)
        if isinstance(env, codec.DecodeError):
            self._rows.append((self.now, time.time(), key, "", -1, "invalid", msgspec.json.encode(env).decode(),
                               payload))
        elif self._dt is None and not isinstance(env.body, Tick):
            self._early.append((key, env, payload, cached))  # judged at the first tick, once we know the time
        else:
            if isinstance(env.body, Tick) and self._check(key, env) is None:
                # (a tick from a cache is older than the clock: time never goes back)
                self.now, first, self._dt = max(self.now, env.body.time), self._dt is None, env.body.dt
                if first:
                    early, self._early = self._early, []
                    for item in early:
                        self._append(self._judged(*item))
            self._append(self._judged(key, env, payload, cached))
        if time.monotonic() - self._last_commit >= self.params.commit_every:
            self.flush()

    def _check(self, key: str, env) -> str | None:
        return self.guard.check(key, env, "record", take=False, late_ok=True)

    def _append(self, row: tuple | None) -> None:
        if row is not None:
            self._rows.append(row)

    def _judged(self, key: str, env, payload: bytes, cached: bool = False) -> tuple | None:
        """The row of a decoded message: as it came, or 'dropped' with the reason (the guard's, a second live
        copy, or a stamp far ahead of the clock: a forgery; judged whole, so a refused message moves no
        sender's replay window); None for a copy from a cache of what the record holds."""
        ident = (key, env.sender, env.seq)
        live = self._seen.get(ident)
        why = None
        if live is not None:
            if cached or not live:  # a cache's copy, or the live copy of what a cache gave first
                self._seen[ident] = live or not cached
                return None
            why = f"replay: a copy of {env.sender!r}'s message #{env.seq} on this key, which the record holds"
        why = why or self._check(key, env)
        far = max(FAR_S, FAR_TICKS * (self._dt or 0.0))
        # (not for a cache's copy: it was published while this recorder was down, and its clock is behind until the
        # live ticks come: lockstep time does not wait for a recorder, so the outage may span minutes of it)
        if why is None and not cached and self._dt is not None and env.time > self.now + far:
            why = f"far-future stamp: t={env.time:.2f}, more than {far:g} s ahead of the clock t={self.now:.2f}"
        if why is not None:
            self.dropped += 1
            return self._dropped_row(self.guard.dropped(self.name, key, env, why))
        self.guard.take(key, env, "record")
        self._seen[ident] = not cached
        return (env.time, time.time(), key, env.sender, env.seq, env.kind, msgspec.json.encode(env.body).decode(),
                payload)

    def on_idle(self) -> None:
        self.flush()  # no backlog: make what came durable now (batches form only under load)

    def on_member(self, member: str, alive: bool) -> None:
        kind = "member_up" if alive else "member_down"
        if self._members.get(member) == kind:
            return  # a restarted recorder hears the members up again: recorded already
        self._members[member] = kind
        self._rows.append((self.now, time.time(), self.keys.alive(member), member, -1, kind, "{}", None))
        self.flush()  # membership changes are rare and matter: keep them on disk at once

    def flush(self) -> None:
        if self._rows:
            self.db.executemany(
                "INSERT INTO messages(time, wall, key, sender, seq, kind, body, payload) VALUES (?,?,?,?,?,?,?,?)",
                self._rows)
            self.db.commit()
            self._rows.clear()
        self._last_commit = time.monotonic()

    def teardown(self) -> None:
        for item in self._early:  # no tick ever came (a team without a clock): recorded as they came
            self._append(self._judged(*item))
        self._early = []
        self.flush()
        self.db.close()
