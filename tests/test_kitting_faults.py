"""The kitting planner and a Fetch that dies and comes back (issue 29): in physics (deploy/kitting.toml, lockstep,
seed 43) a kill -9 of the Fetch at 103.5 s with ``restart = "on-failure"``. Its body goes on with the skill it was
at (the world says how it ended); the planner keeps that action the robot's until then, and gives the restarted
Fetch work again once its body is idle. Before, the planner never took the robot back while the participant,
seeing it up again, left the spots it was unsure of for the robot to assign: the session stalled to max_time."""
from __future__ import annotations

import json

from deploy.record.audit import audit

from .conftest import REPO, messages, run_team

KITTING = (REPO / "deploy" / "kitting.toml").read_text()
KILL = '\n[[faults]]\nat = 103.5\nmember = "fetch"\nfault = "kill"\n'


def test_a_restarted_fetch_is_given_work_again_once_its_body_is_idle(write_team, tmp_path):
    text = KITTING.replace('name = "fetch"\nkind = "fetch"', 'name = "fetch"\nkind = "fetch"\nrestart = "on-failure"')
    assert text != KITTING
    out = tmp_path / "run"
    res = run_team(write_team(text.replace("seed = ", "seed = 43  # was ", 1) + KILL), out)
    assert res.outcome == "completed", res.reason
    rep = audit(out)
    assert rep.ok, rep.as_dict()
    assert rep.lost == [] and rep.duplicated == []
    down = next(m[0] for m in messages(out, "kind = 'member_down' AND sender = 'fetch'"))
    # the dead member's last skill: its body finished it, and the board took the world's word for it
    ends = [json.loads(m[4]) for m in messages(out, "kind IN ('skill_done', 'skill_failed')")
            if json.loads(m[4])["member"] == "fetch" and m[0] > down]
    first_end = ends[0]
    assert first_end["request"] < 1 << 32  # a request of the first instance: the body went on without it
    commands = [m for m in messages(out, "kind = 'command'") if m[0] > down]
    assert commands, "the Fetch came back but was given nothing"
    assert min(m[0] for m in commands) >= next(m[0] for m in messages(out, "kind IN ('skill_done', 'skill_failed')")
                                               if json.loads(m[4]) == first_end)  # only once its body was idle
    placed = res.summary["placed_by"]
    assert placed.get("fetch", 0) > 0 and sum(placed.values()) == 20
