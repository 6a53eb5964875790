"""The record survives its recorder (issue 29): a kill -9 of the recorder mid-session, restarted by the launcher,
and what the members published while it was down taken from their caches (protocols.history). Lockstep, same
seed: the record equals that of a run without the kill, message by message, and the audit finds no gap."""
from __future__ import annotations

import sqlite3

import pytest

from deploy.record.audit import audit
from deploy.record.gaps import record_gaps

from .conftest import DEMO, messages, run_team
from .test_team import _canonical

KILL = '\n[[faults]]\nat = 40.0\nmember = "recorder"\nfault = "kill"\n'


def _members_only(rows: list[tuple]) -> list[tuple]:
    """What the members published: the recorder's own acknowledgements and the clock's list of who is up (the
    recorder among them, or not while it is down) are the two things a dead recorder changes by itself."""
    out = []
    for t, sender, seq, kind, body in rows:
        if sender == "recorder":
            continue
        if kind == "tick":
            body = {k: v for k, v in body.items() if k != "alive"}
        out.append((t, sender, seq, kind, body))
    return out


@pytest.mark.parametrize("security", ["off", "on"])  # on: the router's access control lets the caches answer
def test_a_killed_recorder_comes_back_and_its_record_is_complete(tmp_path, write_team, security):
    plain = run_team(write_team(DEMO), tmp_path / "plain")
    secured = f'\n[security]\nenabled = "{security}"\n'
    killed = run_team(write_team(DEMO + KILL + secured, "killed.toml"), tmp_path / "killed")
    assert plain.outcome == killed.outcome == "completed", (plain.reason, killed.reason)
    peers = {(p["name"], p["exit_code"]) for p in killed.summary["peers"]}
    assert ("recorder", -9) in peers and ("recorder", 0) in peers  # killed, then back until the end
    lost_while_down = [m for m in messages(tmp_path / "killed", "sender != 'recorder' AND time > 40.5")
                       if m[0] < 60.0]
    assert lost_while_down, "nothing was published while the recorder was down: the test shows nothing"
    a, b = _members_only(_canonical(tmp_path / "plain")), _members_only(_canonical(tmp_path / "killed"))
    assert len(a) > 500 and a == b
    con = sqlite3.connect(tmp_path / "killed" / "session.sqlite")
    dup = con.execute("SELECT key, sender, seq, COUNT(*) FROM messages WHERE seq >= 0 AND kind != 'dropped' "
                      "GROUP BY key, sender, seq HAVING COUNT(*) > 1").fetchall()
    con.close()
    assert dup == []  # what the caches gave back that the recorder had is not recorded twice
    rep = audit(tmp_path / "killed")
    assert rep.gaps == [] and rep.ok, rep.as_dict()


def test_the_audit_reports_a_message_missing_from_the_record(tmp_path, write_team):
    """The gap check can fail: a member's message taken out of a complete record is found, with its numbers."""
    run_team(write_team(DEMO), tmp_path / "run")
    db = tmp_path / "run" / "session.sqlite"
    con = sqlite3.connect(db)
    assert record_gaps(con) == []
    (seq, t), = con.execute("SELECT seq, time FROM messages WHERE sender = 'participant' AND kind = 'select_task' "
                            "ORDER BY seq LIMIT 1").fetchall()
    con.execute("DELETE FROM messages WHERE sender = 'participant' AND seq = ?", (seq,))
    con.commit()
    gaps = record_gaps(con)
    con.close()
    assert [(g.sender, g.instance, g.first, g.last) for g in gaps] == [("participant", 0, seq, seq)]
    assert gaps[0].before[0] <= t <= gaps[0].after[0]
    rep = audit(tmp_path / "run")
    assert not rep.ok and "participant#0: 1 message missing" in rep.gaps[0]
