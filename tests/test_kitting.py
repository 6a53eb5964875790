"""The kitting team in the SAPIEN world, end to end: planner, world, participant, Fetch and
recorder, each its own process."""
from __future__ import annotations

import json
import sqlite3

import pytest

from .conftest import REPO, pid_alive, run_team

KITTING = (REPO / "deploy" / "kitting.toml").read_text()
PRESETS = ("lead", "collaborative-lead", "collaborative-follow", "follow", "error-prone")


def _session(root, persona: str, clock: str = "") -> tuple[dict, object]:
    text = KITTING.replace('persona = "collaborative-follow"', f'persona = "{persona}"')
    if clock:
        text = text.replace('mode = "lockstep"', clock)
    path = root / f"{persona}.toml"
    path.write_text(text)
    result = run_team(path, root / persona)
    assert result.outcome == "completed", result.reason
    return result.summary, root / persona


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    root = tmp_path_factory.mktemp("kitting")
    return {p: _session(root, p) for p in PRESETS}


@pytest.mark.parametrize("persona", PRESETS)
def test_every_persona_fills_the_pattern_in_physics(sessions, persona):
    summary, out = sessions[persona]
    assert summary["persona"] == persona and summary["pattern"] == "A"
    assert summary["all_placed_correctly"] is True
    assert summary["zone_violations"] == 0
    assert all(m["fixed_by"] for m in summary["misplaced"])  # every wrong block taken away and replaced
    assert sum(summary["placed_by"].values()) == 20
    con = sqlite3.connect(out / "session.sqlite")
    pids = [pid for (pid,) in con.execute("SELECT pid FROM peers")]
    spots = json.loads(con.execute("SELECT body FROM messages WHERE kind = 'world_state' ORDER BY time DESC, seq DESC "
                                   "LIMIT 1").fetchone()[0])["spots"]
    board = json.loads(con.execute("SELECT body FROM messages WHERE kind = 'task_board' ORDER BY time DESC, seq DESC "
                                   "LIMIT 1").fetchone()[0])
    placed = con.execute("SELECT count(*) FROM messages WHERE kind = 'block_placed'").fetchone()[0]
    con.close()
    assert len(pids) == len(set(pids)) == 5 and not any(pid_alive(p) for p in pids)
    assert spots == board["pattern"]  # physics agrees with the board: every block on its spot
    assert placed == 20 + len(summary["misplaced"])


def test_leader_and_follower_in_physics(sessions):
    lead, _ = sessions["lead"]
    follow, _ = sessions["follow"]
    assert lead["belief"]["alpha_f"] < follow["belief"]["alpha_f"]
    assert lead["assigned_by"]["fetch"] < follow["assigned_by"]["fetch"]


def test_error_prone_blocks_are_returned_by_the_robot(sessions):
    sloppy, out = sessions["error-prone"]
    assert len(sloppy["misplaced"]) >= 2
    assert any(m["fixed_by"] == "fetch" for m in sloppy["misplaced"])
    con = sqlite3.connect(out / "session.sqlite")
    delivered = con.execute("SELECT count(*) FROM messages WHERE kind = 'block_delivered'").fetchone()[0]
    con.close()
    assert delivered >= 1  # a returned block rode the conveyor to the human's side
    careful, careful_out = sessions["collaborative-follow"]  # the same persona but for its memory of the pattern
    # the estimate over the session (the final one only remembers the last few actions, k = 3)
    assert _mean_over_time(out, "mean_error") > _mean_over_time(careful_out, "mean_error")


def _mean_over_time(out, field: str) -> float:
    """The time average of a belief mean over the session (a step function of the belief messages)."""
    con = sqlite3.connect(out / "session.sqlite")
    rows = [(t, json.loads(b)[field]) for t, b in con.execute(
        "SELECT time, body FROM messages WHERE kind = 'belief' ORDER BY time, seq")]
    end = con.execute("SELECT max(time) FROM messages").fetchone()[0]
    con.close()
    spans = [(t1 - t0) * v for (t0, v), (t1, _) in zip(rows, rows[1:] + [(end, None)])]
    return sum(spans) / (end - rows[0][0])


def test_fast_clock_session_places_every_block_right(tmp_path):
    """The fast clock at 40x: the session completes in physics. How fast it runs is a figure of
    `mixteam bench session`, not an assertion here (a busy machine is slower for reasons of its own)."""
    summary, _ = _session(tmp_path, "collaborative-follow", 'mode = "fast"\nspeed = 40.0')
    assert summary["all_placed_correctly"] is True
    assert summary["clock"]["mode"] == "fast" and summary["zone_violations"] == 0
