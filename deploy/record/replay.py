"""``mixteam replay``: publish a recording again, on its keys, at any speed."""
from __future__ import annotations

import sqlite3
import time
from pathlib import Path

import zenoh

from protocols.session import ZenohSettings, open_session


LINK_TIMEOUT = 10.0
SETTLE = 0.5  # s for the far side's subscriptions to reach us once linked


def _wait_for_link(session, timeout: float) -> None:
    """Publishing before the listeners' subscriptions arrive would drop the first messages."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if list(session.info.peers_zid()) or list(session.info.routers_zid()):
            time.sleep(SETTLE)
            return
        time.sleep(0.01)


def _team_and_members(con: sqlite3.Connection) -> tuple[str, list[tuple[str, str]]]:
    """The recorded team's name (from its keys) and members (the peers table), for the live view."""
    key = con.execute("SELECT key FROM messages WHERE key LIKE 'mixteam/%' LIMIT 1").fetchone()
    team = key[0].split("/")[1] if key else "team"
    try:
        members = list(dict.fromkeys(con.execute("SELECT name, kind FROM peers ORDER BY rowid").fetchall()))
    except sqlite3.OperationalError:
        members = []
    return team, members


def replay_run(rundir: str | Path, *, speed: float = 1.0, connect: tuple[str, ...] = (),
               listen: tuple[str, ...] = (), on_start=None, live: str | None = None, on_live=None) -> int:
    """Publish every recorded payload in recorded order, paced by its simulation time
    divided by ``speed`` (``speed=0``: as fast as possible). Returns the number published.
    ``live``: HOST:PORT of the experimenter's live view of the replay (``on_live(url)`` once it is served)."""
    db = Path(rundir) / "session.sqlite"
    if not db.exists():
        raise FileNotFoundError(f"{db} not found: give a run folder made by `mixteam run`")
    if speed < 0:
        raise ValueError("--speed must be >= 0")
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    rows = con.execute("SELECT time, key, payload FROM messages WHERE payload IS NOT NULL ORDER BY id").fetchall()
    team, members = _team_and_members(con)
    con.close()
    if not connect and not listen:
        listen = ("tcp/127.0.0.1:7447",)
    n = 0
    with open_session(ZenohSettings(mode="peer", connect=connect, listen=listen)) as session:
        view = None
        if live is not None:  # it hears the replay's own publications (Zenoh delivers them locally too)
            from deploy.web.live import LiveView

            view = LiveView(session, team, members, mode="replay", address=live)
            url = view.start()
            if on_live:
                on_live(url)
        publishers = {}
        _wait_for_link(session, LINK_TIMEOUT if connect else 0.0)
        if on_start:
            on_start()
        t0_wall = time.monotonic()
        t0_sim = rows[0][0] if rows else 0.0
        for sim, key, payload in rows:
            if speed > 0:
                pause = t0_wall + (sim - t0_sim) / speed - time.monotonic()
                if pause > 0:
                    time.sleep(pause)
            pub = publishers.get(key) or publishers.setdefault(
                key, session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK))  # lose nothing
            pub.put(payload)
            n += 1
        for pub in publishers.values():
            pub.undeclare()
        if view is not None:
            view.stop()
    return n
