"""The fault study, short (#17): ten sessions of the kitting and fetch/build teams, each with a kill -9 of a member
drawn at random at a time drawn at random (the planner started again), every session audited: 0 subtasks lost,
0 duplicated, each kill followed by a new schedule. And the audit itself fails a recording that loses work."""
from __future__ import annotations

import json
import shutil
import sqlite3

from deploy.record.audit import audit
from deploy.studies.faults import run_faults_study

from .conftest import REPO

STUDY = f"""
study = "faults"
sessions = 10
seed = 3
clock = "lockstep"

[[teams]]
name = "kitting"
file = "{REPO / 'deploy' / 'demo.toml'}"
victims = ["fetch", "planner"]
restart = ["planner"]
window = [5.0, 60.0]

[[teams]]
name = "fetchbuild"
file = "{REPO / 'deploy' / 'fetchbuild-nominal.toml'}"
victims = ["robot"]
window = [20.0, 400.0]
"""


def test_ten_killed_members_lose_and_duplicate_nothing(tmp_path):
    path = tmp_path / "faults.toml"
    path.write_text(STUDY)
    summary = run_faults_study(path, out=tmp_path / "study", jobs=2)
    a = summary["analysis"]
    rows = summary["sessions"]
    assert a["sessions"] == 10 and {r["team"] for r in rows} == {"kitting", "fetchbuild"}
    assert len({(r["victim"], r["at"]) for r in rows}) == 10  # drawn, not one case ten times
    assert a["completed"] == 10, [(r["name"], r["reason"][:200]) for r in rows if r["outcome"] != "completed"]
    assert a["lost"] == 0 and a["duplicated"] == 0
    assert a["audit_passed"] == 10, [(r["name"], r["audit_failed"]) for r in rows if not r["audit_ok"]]
    workers = sum(r["part"] == "worker" for r in rows)  # the planner's kills: its return is the answer
    assert workers >= 5 and a["down_to_schedule_s"]["n"] >= workers - 2  # (a kill after the last start needs none)
    assert {r["part"] for r in rows if r["victim"] == "planner"} <= {"planner"}
    assert json.loads((tmp_path / "study" / "summary.json").read_text())["analysis"]["lost"] == 0


def test_the_audit_fails_a_recording_that_lost_a_placement(tmp_path):
    """The check can fail: the same recording with the last placement's block_placed and board rows taken out."""
    path = tmp_path / "faults.toml"
    path.write_text(STUDY.replace("sessions = 10", "sessions = 1"))
    summary = run_faults_study(path, out=tmp_path / "study", jobs=1)
    run = tmp_path / "study" / "sessions" / summary["sessions"][0]["name"]
    assert audit(run).ok
    broken = tmp_path / "broken"
    shutil.copytree(run, broken)
    con = sqlite3.connect(broken / "session.sqlite")
    last = con.execute("SELECT max(id) FROM messages WHERE kind = 'ack_finish' AND body LIKE '%\"ok\":true%'").fetchone()[0]
    con.execute("DELETE FROM messages WHERE id >= ? AND kind IN ('ack_finish', 'task_board', 'block_placed', "
                "'world_state', 'session_end')", (last,))
    con.commit()
    con.close()
    assert not audit(broken).ok
