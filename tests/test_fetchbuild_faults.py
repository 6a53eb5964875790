"""The fetch/build planner and a member that dies (issue 17): in physics (deploy/fetchbuild.toml, lockstep) a kill -9
of the PR2 mid-session: the planner takes it as gone at the next tick, reallocates its work among the humans, goes
by the world for the fetch its body was doing, and the session completes with ``mixteam audit`` passing; without a
world, a PR2 with ``restart = "on-failure"`` comes back and is given work again."""
from __future__ import annotations

import json

from deploy.record.audit import audit

from .conftest import REPO, messages, run_team

PHYSICS = (REPO / "deploy" / "fetchbuild.toml").read_text()
NOMINAL = (REPO / "deploy" / "fetchbuild-nominal.toml").read_text()
KILL = '\n[[faults]]\nat = 150.0\nmember = "robot"\nfault = "kill"\n'


def _end(out) -> dict:
    return json.loads(next(m for m in messages(out, "kind = 'session_end'"))[4])


def test_pr2_killed_in_physics_the_team_completes_and_the_audit_passes(write_team, tmp_path):
    res = run_team(write_team(PHYSICS + KILL), tmp_path / "run")
    assert res.outcome == "completed", res.reason
    rep = audit(tmp_path / "run")
    assert rep.ok, rep.as_dict()
    assert rep.lost == [] and rep.duplicated == []
    down = [e for e in _end(tmp_path / "run")["details"]["members_down"] if e["event"] == "down"]
    assert [e["member"] for e in down] == ["robot"]
    assert down[0]["at"] <= 152.0  # gone for the planner at the tick after the kill at 150 s
    # nothing was dispatched to the dead PR2 after it went down
    late = [m for m in messages(tmp_path / "run", "kind = 'dispatch'") if json.loads(m[4])["member"] == "robot"
            and m[0] > down[0]["at"]]
    assert late == []
    # the new schedule leaves the PR2 out of the work not started
    sched = [json.loads(m[4]) for m in messages(tmp_path / "run", "kind = 'schedule'") if m[0] >= down[0]["at"]]
    assert sched, "no schedule after the PR2 went down"
    started_before = {json.loads(m[4])["subtask"] for m in messages(tmp_path / "run", "kind = 'ack_start'")
                      if m[0] < down[0]["at"]}
    assert all(e["member"] != "robot" for e in sched[0]["entries"] if e["subtask"] not in started_before)


def test_pr2_back_after_a_restart_is_used_again(write_team, tmp_path):
    text = NOMINAL.replace('name = "robot"\nkind = "pr2"', 'name = "robot"\nkind = "pr2"\nrestart = "on-failure"')
    assert text != NOMINAL
    res = run_team(write_team(text + KILL.replace("150.0", "60.0")), tmp_path / "run")
    assert res.outcome == "completed", res.reason
    assert audit(tmp_path / "run").ok
    events = _end(tmp_path / "run")["details"]["members_down"]
    assert [e["event"] for e in events] == ["down", "up"]
    back = events[1]["at"]
    later = [json.loads(m[4])["subtask"] for m in messages(tmp_path / "run", "kind = 'ack_start'")
             if m[1] == "robot" and m[0] >= back]
    assert later, "the PR2 came back but was given nothing"
