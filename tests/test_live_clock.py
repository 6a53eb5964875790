"""Time that holds on a busy machine: on the wall clock the world owns time (a tick once its physics reached it,
the simulated members kept within the clock's slack), skills have ids and end exactly once, and a member that
gives up cancels and waits for the world. Asserted as behaviour, never as a speed."""
from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
from collections import defaultdict

from .conftest import REPO, run_team

KITTING = (REPO / "deploy" / "kitting.toml").read_text()


def _busy(n: int = 2) -> list[subprocess.Popen]:
    """Processes that hold the cores, as other work on a shared machine does (stopped by pid by the caller)."""
    return [subprocess.Popen([sys.executable, "-c", "while 1: pass"]) for _ in range(n)]


def _team(tmp_path, clock: str, extra: str = "", persona: str = "collaborative-follow"):
    text = KITTING.replace('mode = "lockstep"', clock).replace('persona = "collaborative-follow"', f'persona = "{persona}"')
    path = tmp_path / "team.toml"
    path.write_text(text + extra)
    return path


def skill_ends(out) -> dict[tuple[str, int], set[str]]:
    """(member, request id) -> the kinds of the ends the world reported for it."""
    con = sqlite3.connect(out / "session.sqlite")
    ends = defaultdict(set)
    for kind, body in con.execute("SELECT kind, body FROM messages WHERE kind IN ('skill_done', 'skill_failed')"):
        b = json.loads(body)
        if b.get("request") is not None:
            ends[(b["member"], b["request"])].add(kind)
    con.close()
    return ends


def assert_world_and_members_agree(out) -> None:
    """Every request ended once, either way; each member reported done exactly the skills the world did; the
    last board and the last poses agree spot by spot."""
    ends = skill_ends(out)
    assert ends and all(len(kinds) == 1 for kinds in ends.values()), {k: v for k, v in ends.items() if len(v) > 1}
    con = sqlite3.connect(out / "session.sqlite")
    for member in ("participant", "fetch"):
        done = sum(1 for (m, _), kinds in ends.items() if m == member and kinds == {"skill_done"})
        acked = sum(1 for (body,) in con.execute("SELECT body FROM messages WHERE kind = 'ack_finish' AND sender = ?",
                                                 (member,)) if json.loads(body)["ok"])
        assert acked == done, f"{member}: reported {acked} skills done, the world finished {done}"
    spots = json.loads(con.execute("SELECT body FROM messages WHERE kind = 'world_state' ORDER BY id DESC LIMIT 1")
                       .fetchone()[0])["spots"]
    board = json.loads(con.execute("SELECT body FROM messages WHERE kind = 'task_board' ORDER BY id DESC LIMIT 1")
                       .fetchone()[0])
    con.close()
    assert spots == board["pattern"]


def test_fast_clock_holds_with_both_cores_busy(tmp_path):
    """Two busy processes hold both cores; the kitting team at fast x40 still completes, every spot right, the
    board agreeing with physics, no skill reported both failed and done, and no member far behind the clock."""
    busy = _busy()
    try:
        result = run_team(_team(tmp_path, 'mode = "fast"\nspeed = 40.0', persona="lead"), tmp_path / "run")
    finally:
        for p in busy:
            p.kill()
            p.wait()
    s = result.summary
    assert result.outcome == "completed", result.reason
    assert s["all_placed_correctly"] is True and s["zone_violations"] == 0
    assert s["clock_owner"] == "world"
    assert_world_and_members_agree(tmp_path / "run")
    # the clock keeps the simulated members within its slack (2 s) of it: a lag is a tick or two more at most
    assert all(v["lag_max_s"] <= 3.0 for m, v in s["lag"].items() if m != "recorder"), s["lag"]


def test_an_injected_failure_cancels_the_skill_in_physics(tmp_path):
    """fail_task on the Fetch mid-task (fast clock): the Fetch cancels its skill, the world stops it where physics
    has it and confirms, the Fetch reports the failure only then, and the team still fills the pattern."""
    fault = '\n[[faults]]\nat = 30.0\nmember = "fetch"\nfault = "fail_task"\n'
    result = run_team(_team(tmp_path, 'mode = "fast"\nspeed = 20.0', fault), tmp_path / "run")
    assert result.outcome == "completed", result.reason
    assert result.summary["all_placed_correctly"] is True
    ends = skill_ends(tmp_path / "run")
    con = sqlite3.connect(tmp_path / "run" / "session.sqlite")
    cancelled = [json.loads(b) for (b,) in con.execute("SELECT body FROM messages WHERE kind = 'skill_failed'")
                 if json.loads(b)["reason"] == "cancelled"]
    failed_acks = [json.loads(b) for (b,) in con.execute(
        "SELECT body FROM messages WHERE kind = 'ack_finish' AND sender = 'fetch'") if not json.loads(b)["ok"]]
    con.close()
    assert [c["member"] for c in cancelled] == ["fetch"] and ends[("fetch", cancelled[0]["request"])] == {"skill_failed"}
    assert [a["detail"] for a in failed_acks] == ["injected failure"]
    assert_world_and_members_agree(tmp_path / "run")


def test_emergency_stop_from_the_command_line_pauses_the_team(tmp_path):
    """`mixteam estop RUN` mid-session (fast clock): while it is engaged the planner sends the robot nothing and the
    Fetch stays where it stopped; released, the session goes on and completes with every spot right."""
    import threading
    import time

    from deploy.run.estop_command import send_estop

    out = tmp_path / "run"
    box = {}
    runner = threading.Thread(target=lambda: box.update(r=run_team(_team(tmp_path, 'mode = "fast"\nspeed = 10.0'), out)))
    runner.start()
    try:
        while not (out / "endpoint.json").exists() and runner.is_alive():
            time.sleep(0.1)
        time.sleep(4.0)  # some way into the session
        t_on = send_estop(str(out), engaged=True, reason="test")
        time.sleep(3.0)  # 30 simulated s at x10 (less on a busy machine)
        t_off = send_estop(str(out), engaged=False)
    finally:
        runner.join(600)
    result = box["r"]
    assert result.outcome == "completed", result.reason
    assert result.summary["all_placed_correctly"] is True
    assert t_off > t_on > 0
    con = sqlite3.connect(out / "session.sqlite")
    stops = [(t, json.loads(b)["engaged"]) for t, b in con.execute(
        "SELECT time, body FROM messages WHERE kind = 'estop' ORDER BY id")]
    commands = [t for (t,) in con.execute("SELECT time FROM messages WHERE kind = 'command' AND sender = 'planner'")]
    poses = [(t, json.loads(b)["poses"][0]) for t, b in con.execute(
        "SELECT time, body FROM messages WHERE kind = 'world_state' ORDER BY id")]
    con.close()
    assert [e for _, e in stops] == [True, False]
    on, off = stops[0][0], stops[1][0]
    assert not [t for t in commands if on + 1.0 < t < off], "the planner dispatched while the stop was engaged"
    # the Fetch's base comes to rest within its braking time and stays there until the release
    held = [p for t, p in poses if on + 3.0 < t < off]
    assert held and max(abs(p[1] - held[0][1]) + abs(p[2] - held[0][2]) for p in held) < 1e-3
