"""``mixteam audit`` (issue 17): a real recording passes; the same recording with one subtask's completion
taken out (lost) or written twice (duplicated) fails, as does a message taken twice and a failure with no new
schedule after it. The bad recordings are copies of a real one with rows edited, not hand-written sessions."""
from __future__ import annotations

import json
import shutil
import sqlite3
import subprocess
import sys

import pytest

from deploy.record.audit import audit

from .conftest import REPO, run_team

NOMINAL = REPO / "deploy" / "fetchbuild-nominal.toml"
DEMO = REPO / "deploy" / "demo.toml"


@pytest.fixture(scope="module")
def fetchbuild_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("audit-fb") / "run"
    res = run_team(NOMINAL, out)
    assert res.outcome == "completed", res.reason
    return out


@pytest.fixture(scope="module")
def kitting_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("audit-kit") / "run"
    res = run_team(DEMO, out)
    assert res.outcome == "completed", res.reason
    return out


def _copy(run, tmp_path, name):
    dst = tmp_path / name
    shutil.copytree(run, dst)
    con = sqlite3.connect(dst / "session.sqlite")
    con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    return dst, con


def _cli(run) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "deploy.cli", "audit", str(run)], cwd=REPO, capture_output=True,
                          text=True, timeout=60)


def test_good_fetchbuild_recording_passes(fetchbuild_run):
    rep = audit(fetchbuild_run)
    assert rep.ok, rep.as_dict()
    assert rep.scenario == "fetchbuild" and not rep.lost and not rep.duplicated
    r = _cli(fetchbuild_run)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "completed once" in r.stdout and "passed" in r.stdout


def test_lost_subtask_fails(fetchbuild_run, tmp_path):
    run, con = _copy(fetchbuild_run, tmp_path, "lost")
    sid, body = con.execute("SELECT id, body FROM messages WHERE kind = 'ack_finish' ORDER BY id LIMIT 1").fetchone()
    con.execute("DELETE FROM messages WHERE id = ?", (sid,))
    con.commit()
    con.close()
    rep = audit(run)
    assert not rep.ok
    assert rep.lost == [json.loads(body)["subtask"]]
    r = _cli(run)
    assert r.returncode == 1 and "VIOLATION" in r.stdout


def test_duplicated_subtask_fails(fetchbuild_run, tmp_path):
    run, con = _copy(fetchbuild_run, tmp_path, "dup")
    row = con.execute("SELECT time, wall, key, sender, seq, kind, body, payload FROM messages WHERE kind = 'ack_finish' "
                      "ORDER BY id LIMIT 1").fetchone()
    top = con.execute("SELECT MAX(seq) FROM messages WHERE sender = ?", (row[3],)).fetchone()[0]
    # the member reports the same subtask done a second time, later, under a new sequence number
    con.execute("INSERT INTO messages (time, wall, key, sender, seq, kind, body, payload) VALUES (?,?,?,?,?,?,?,?)",
                (row[0] + 5, row[1] + 0.1, row[2], row[3], top + 1, row[5], row[6], row[7]))
    con.commit()
    con.close()
    rep = audit(run)
    assert not rep.ok
    assert rep.duplicated == [json.loads(row[6])["subtask"]]
    assert _cli(run).returncode == 1


def test_message_taken_twice_fails(fetchbuild_run, tmp_path):
    run, con = _copy(fetchbuild_run, tmp_path, "twice")
    con.execute("INSERT INTO messages (time, wall, key, sender, seq, kind, body, payload) SELECT time, wall, key, "
                "sender, seq, kind, body, payload FROM messages WHERE kind = 'ack_start' ORDER BY id LIMIT 1")
    con.commit()
    con.close()
    rep = audit(run)
    acted = next(c for c in rep.checks if c.name == "acted once")
    assert acted.ok is False, rep.as_dict()


def test_failure_without_new_schedule_fails(fetchbuild_run, tmp_path):
    run, con = _copy(fetchbuild_run, tmp_path, "nosched")
    # the first finish reported failed, and every schedule after it taken out
    sid = con.execute("SELECT id FROM messages WHERE kind = 'ack_finish' ORDER BY id LIMIT 1").fetchone()[0]
    con.execute("UPDATE messages SET body = json_set(body, '$.ok', json('false')) WHERE id = ?", (sid,))
    con.execute("DELETE FROM messages WHERE kind = 'schedule' AND id > ?", (sid,))
    con.commit()
    con.close()
    check = next(c for c in audit(run).checks if c.name == "failure -> schedule")
    assert check.ok is False


def test_kitting_recording_passes_and_an_unplaced_spot_fails(kitting_run, tmp_path):
    rep = audit(kitting_run)
    assert rep.scenario == "kitting" and rep.ok, rep.as_dict()
    run, con = _copy(kitting_run, tmp_path, "kit-lost")
    sid, body = con.execute("SELECT id, body FROM messages WHERE kind = 'task_board' ORDER BY id DESC LIMIT 1").fetchone()
    board = json.loads(body)
    board["states"][3] = "initial"  # the last board: spot 4 never placed
    con.execute("UPDATE messages SET body = ? WHERE id = ?", (json.dumps(board), sid))
    con.commit()
    con.close()
    rep = audit(run)
    assert not rep.ok and rep.lost == ["spot4"]


def test_not_a_run_folder(tmp_path):
    r = _cli(tmp_path)
    assert r.returncode != 0 and "no recording here" in (r.stdout + r.stderr)


def test_the_team_stopping_at_the_end_needs_no_new_schedule(fetchbuild_run, tmp_path):
    """A member going down at the session end's time, recorded just before the end's row (the recorder's
    liveliness notes can overtake it under load), is the team stopping: not a failure to replan."""
    run, con = _copy(fetchbuild_run, tmp_path, "endrace")
    end_id, end_t = con.execute("SELECT id, time FROM messages WHERE kind = 'session_end' ORDER BY id LIMIT 1").fetchone()
    top = con.execute("SELECT MAX(id) FROM messages").fetchone()[0]
    key = con.execute("SELECT key FROM messages WHERE kind = 'member_down' LIMIT 1").fetchone()
    con.execute("UPDATE messages SET id = ? WHERE id = ?", (top + 10, end_id))
    con.execute("INSERT INTO messages (id, time, wall, key, sender, seq, kind, body, payload) "
                "VALUES (?, ?, 0, ?, 'recorder', -1, 'member_down', '{}', x'')",
                (end_id, end_t, key[0] if key else "mixteam/fetchbuild/alive/subject"))
    con.commit()
    con.close()
    check = next(c for c in audit(run).checks if c.name == "failure -> schedule")
    assert check.ok is not False, check


@pytest.mark.parametrize("whose", ["robot", "human"])
def test_a_skill_failing_because_its_member_went_down_is_that_failure(fetchbuild_run, tmp_path, whose):
    """The robot goes down, the planner reschedules, and only then is the world's skill_failed for the robot's
    skill recorded (the order seen in a loaded CI run): one failure, followed by a schedule. The same skill_failed
    of a member still up is a failure of its own that needs a schedule after it."""
    run, con = _copy(fetchbuild_run, tmp_path, f"downfail-{whose}")
    end_id, t = con.execute("SELECT id, time FROM messages WHERE kind = 'session_end' ORDER BY id LIMIT 1").fetchone()
    top = con.execute("SELECT MAX(id) FROM messages").fetchone()[0]
    con.execute("UPDATE messages SET id = ? WHERE id = ?", (top + 10, end_id))
    sched = con.execute("SELECT key, sender, body, payload FROM messages WHERE kind = 'schedule' LIMIT 1").fetchone()
    rows = [(top + 1, "mixteam/fetchbuild/alive/robot", "recorder", -1, "member_down", "{}", b""),
            (top + 2, sched[0], sched[1], 9000, "schedule", sched[2], sched[3]),
            (top + 3, "mixteam/fetchbuild/world/event", "world", 9001, "skill_failed",
             json.dumps({"kind": "skill_failed", "member": whose, "skill": "fetch", "reason": f"{whose} went down"}),
             b"")]
    for i, key, sender, seq, kind, body, payload in rows:
        con.execute("INSERT INTO messages (id, time, wall, key, sender, seq, kind, body, payload) "
                    "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)", (i, t - 1, i * 1e-3, key, sender, seq, kind, body, payload))
    con.commit()
    con.close()
    check = next(c for c in audit(run).checks if c.name == "failure -> schedule")
    if whose == "robot":  # (a member with no work left in the schedule needs no new one: no failure at all)
        assert check.ok is not False, check
    else:
        assert check.ok is False and "human's fetch failed" in check.detail, check
