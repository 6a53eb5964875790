"""The dispatch teams' planner and world killed and restarted (issue 29): the fetch/build planner rebuilds its loop
from the recording (``planner.dispatch.recovery``) and the team goes on as if it had not died (lockstep: the
members' record is that of the run without the kill, message by message); in the pilot and the fetch/build teams
in physics the world (``world.dispatch.restore``) and then the planner are killed and restarted, and the session
completes with the audit passing."""
from __future__ import annotations

import sqlite3

import pytest

from deploy.record.audit import audit

from .conftest import REPO, messages, run_team
from .test_team import _canonical

NOMINAL = (REPO / "deploy" / "fetchbuild-nominal.toml").read_text()
PILOT = (REPO / "deploy" / "pilot.toml").read_text()
PHYSICS = (REPO / "deploy" / "fetchbuild.toml").read_text()


def _restartable(text: str, *names_kinds: tuple[str, str]) -> str:
    for name, kind in names_kinds:
        head = f'name = "{name}"\nkind = "{kind}"'
        assert head in text, head
        text = text.replace(head, head + '\nrestart = "on-failure"')
    return text


def _kill(member: str, at: float) -> str:
    return f'\n[[faults]]\nat = {at}\nmember = "{member}"\nfault = "kill"\n'


def _members_only(rows: list[tuple]) -> list[tuple]:
    """The members' messages: the planner's own are left out (back, it says its schedule again, and the clock's
    tick lists that publication among those a member waits for), and the clock's list of who is up."""
    out = []
    for t, sender, seq, kind, body in rows:
        if sender in ("recorder", "planner"):
            continue
        if kind == "tick":
            body = {k: v for k, v in body.items() if k not in ("alive", "expect")}
        out.append((t, sender, seq, kind, body))
    return out


def test_a_killed_fetchbuild_planner_comes_back_from_the_recording_and_nothing_changes(write_team, tmp_path):
    team = _restartable(NOMINAL, ("planner", "fetchbuild-planner"))
    plain = run_team(write_team(team), tmp_path / "plain")
    killed = run_team(write_team(team + _kill("planner", 200.0), "killed.toml"), tmp_path / "killed")
    assert plain.outcome == killed.outcome == "completed", (plain.reason, killed.reason)
    assert {(p["name"], p["exit_code"]) for p in killed.summary["peers"]} >= {("planner", -9), ("planner", 0)}
    log = "".join(p.read_text() for p in (tmp_path / "killed" / "logs").glob("planner*.log"))
    assert "recovered from" in log and "schedule matches the last one published" in log
    # work was dispatched, started and finished after the restart: the replay did not leave the loop idle
    back = next(m[0] for m in messages(tmp_path / "killed", "kind = 'member_up' AND sender = 'planner'")
                if m[0] > 150.0)
    assert [m for m in messages(tmp_path / "killed", "kind = 'dispatch'") if m[0] > back]
    a, b = _members_only(_canonical(tmp_path / "plain")), _members_only(_canonical(tmp_path / "killed"))
    assert len(a) > 1000 and a == b
    rep = audit(tmp_path / "killed")
    assert rep.ok and rep.lost == [] and rep.duplicated == [], rep.as_dict()
    con = sqlite3.connect(tmp_path / "killed" / "session.sqlite")
    ends = con.execute("SELECT COUNT(*) FROM messages WHERE kind = 'session_end'").fetchone()[0]
    con.close()
    assert ends == 1


@pytest.mark.parametrize("lab, kill_world, kill_planner", [("pilot", 60.0, 130.0), ("fetchbuild", 300.0, 500.0)])
def test_a_dispatch_world_and_then_its_planner_killed_in_physics_the_session_completes(write_team, tmp_path, lab,
                                                                                      kill_world, kill_planner):
    """The world rebuilds the lab from the recording (the fetch/build world did not: the fault study found its
    restore reading fields the dispatch wing's recording no longer has, and the restarted world died at once),
    then the planner its loop; the session completes, audited."""
    text = PILOT if lab == "pilot" else PHYSICS
    team = _restartable(text, ("world", f"{lab}-world"), ("planner", f"{lab}-planner"))
    out = tmp_path / "run"
    res = run_team(write_team(team + _kill("world", kill_world) + _kill("planner", kill_planner)), out)
    assert res.outcome == "completed", res.reason
    exits = {(p["name"], p["exit_code"]) for p in res.summary["peers"]}
    assert {("world", -9), ("world", 0), ("planner", -9), ("planner", 0)} <= exits
    logs = {p.name: p.read_text() for p in (out / "logs").glob("*.log")}
    assert any("the lab rebuilt from" in t for n, t in logs.items() if n.startswith("world"))
    assert any("recovered from" in t for n, t in logs.items() if n.startswith("planner"))
    rep = audit(out)
    assert rep.ok and rep.lost == [] and rep.duplicated == [], rep.as_dict()
    # parts were built after both restarts: the team went on with the rebuilt world and planner
    assert [m for m in messages(out, "kind = 'kit_built'") if m[0] > kill_planner + 1.0]
