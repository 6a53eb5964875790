"""Launched teams: real peer processes over real Zenoh on 127.0.0.1."""
from __future__ import annotations

from pathlib import Path

import json
import signal
import sqlite3
import subprocess
import sys
import threading
import time

from protocols.session import free_endpoint

from .conftest import DEMO, REPO, messages, pid_alive, run_team


def test_demo_team_runs_records_everything_and_leaves_no_process(tmp_path, write_team):
    out = tmp_path / "run"
    result = run_team(write_team(DEMO), out)
    assert result.outcome == "completed", result.reason
    summary = json.loads((out / "summary.json").read_text())
    assert summary["team"] == "demo" and summary["seed"] == 7 and summary["clock"]["mode"] == "lockstep"
    assert summary["figures"]["placed_by_human"] + summary["figures"]["placed_by_robot"] >= 20
    assert 0 < summary["figures"]["makespan"] <= summary["sim_duration"]
    names = {p["name"] for p in summary["peers"]}
    assert names == {"recorder", "planner", "participant", "fetch"}

    # every message each peer published is in the recording: sequence numbers without a gap
    rows = messages(out, "seq >= 0")
    by_sender: dict[str, list[int]] = {}
    for _, sender, seq, *_ in rows:
        by_sender.setdefault(sender, []).append(seq)
    assert set(by_sender) >= {"clock", "planner", "participant", "fetch"}
    for sender, seqs in by_sender.items():
        assert sorted(seqs) == list(range(len(seqs))), f"{sender} has gaps or repeats"
    kinds = {r[3] for r in rows}
    assert {"task_board", "select_task", "command", "ack_start", "ack_finish", "tick", "tick_ack",
            "session_end"} <= kinds

    con = sqlite3.connect(out / "session.sqlite")
    peers = con.execute("SELECT name, pid, exit_code FROM peers").fetchall()
    con.close()
    assert {p[0] for p in peers} == names and all(p[2] == 0 for p in peers)
    for _, pid, _ in peers:
        assert not pid_alive(pid)
    assert all((out / "logs" / f"{n}.log").exists() for n in names)


WALL_CLOCK_FIELDS = ("solve_ms", "decision_p95_ms")  # measured seconds of the machine, not of the simulation


def _without_wall_clock(body: str) -> dict:
    data = json.loads(body)
    for key in WALL_CLOCK_FIELDS:
        data.pop(key, None)
        data.get("figures", {}).pop(key, None)
    return data


def _canonical(out):
    """Everything before the tick that ended the session, and the end itself. (Within that last
    tick the others may or may not acknowledge before the launcher stops them.)"""
    (end, sender, seq, kind, body, _), = messages(out, "kind = 'session_end'")
    rows = messages(out, f"kind NOT IN ('member_up', 'member_down') AND time < {end}")
    return [(t, s, q, k, _without_wall_clock(b)) for t, s, q, k, b, _ in rows] + \
        [(end, sender, seq, kind, _without_wall_clock(body))]


def test_lockstep_is_reproducible_from_the_seed(tmp_path, write_team):
    team = write_team(DEMO)
    run_team(team, tmp_path / "a")
    run_team(team, tmp_path / "b")
    a, b = _canonical(tmp_path / "a"), _canonical(tmp_path / "b")
    assert len(a) > 500
    assert a == b
    run_team(team, tmp_path / "c", seed=8)
    assert _canonical(tmp_path / "c") != a  # the seed matters


def test_peer_that_fails_to_start_is_reported(tmp_path, write_team):
    bad = DEMO.replace('persona = "collaborative-follow"', 'persona = "collaborative-follow"\noverrides = { follow = 2.0 }')
    result = run_team(write_team(bad), tmp_path / "run")
    assert result.outcome == "failed" and result.exit_code == 1
    assert "'participant' failed to start" in result.reason and "follow must be within [0, 1]" in result.reason
    for p in result.summary["peers"]:
        assert p["exit_code"] is not None and not pid_alive(p["pid"])


def test_peer_that_dies_is_reported_with_name_code_and_log(tmp_path, write_team):
    team = write_team(DEMO.replace('mode = "lockstep"', 'mode = "realtime"'))
    from deploy.run.launcher import Launcher
    from deploy.team.teamfile import load_team
    import io
    from rich.console import Console

    launcher = Launcher(load_team(team), tmp_path / "run", console=Console(file=io.StringIO()), progress=False)
    box = {}
    thread = threading.Thread(target=lambda: box.setdefault("r", launcher.run()))
    thread.start()
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and "fetch" not in launcher.alive:
        time.sleep(0.05)
    time.sleep(1.0)
    launcher.procs["fetch"].proc.send_signal(signal.SIGKILL)
    thread.join(60)
    result = box["r"]
    assert result.outcome == "failed"
    assert "'fetch' (fetch) died unexpectedly with exit code -9" in result.reason
    assert "fetch up" in result.reason  # the tail of its log
    assert all(not pid_alive(p["pid"]) for p in result.summary["peers"])


def test_fault_plan_kill_robot_and_the_human_finishes(tmp_path, write_team):
    text = DEMO + '\n[[faults]]\nat = 30.0\nmember = "fetch"\nfault = "kill"\n'
    out = tmp_path / "run"
    result = run_team(write_team(text), out)
    assert result.outcome == "completed", result.reason
    fetch = next(p for p in result.summary["peers"] if p["name"] == "fetch")
    assert fetch["exit_code"] == -signal.SIGKILL
    late = messages(out, "sender = 'fetch' AND seq >= 0 AND time > 30")
    assert late == []
    # the kill lands between two ticks: every run has its acknowledgement of tick 30, none of a later one
    acks = [t for t, *_ in messages(out, "sender = 'fetch' AND kind = 'tick_ack'")]
    assert max(acks) == 30.0
    assert messages(out, "kind = 'member_down' AND sender = 'fetch'")


def test_sigkilled_peer_is_seen_gone_by_the_others(tmp_path):
    """Three peer processes; one is SIGKILLed; the recorder peer records its DELETE."""
    import msgspec
    import zenoh

    from protocols.session import PeerSettings, ZenohSettings, open_session

    endpoint = free_endpoint()
    procs = {}
    with open_session(ZenohSettings(mode="router", listen=(endpoint,))) as router:
        gone: dict[str, float] = {}
        up: set[str] = set()

        def on_token(sample):
            name = str(sample.key_expr).rsplit("/", 1)[-1]
            (up.add(name) if sample.kind == zenoh.SampleKind.PUT else gone.setdefault(name, time.monotonic()))

        sub = router.liveliness().declare_subscriber("mixteam/live/alive/*", on_token, history=True)
        try:
            for name, kind, params in [("recorder", "recorder", {"path": str(tmp_path / "s.sqlite")}),
                                       ("a", "echo", {}), ("b", "echo", {})]:
                spec = tmp_path / f"{name}.json"
                spec.write_bytes(msgspec.json.encode(PeerSettings(
                    name=name, kind=kind, team="live", params=params,
                    zenoh=ZenohSettings(mode="client", connect=(endpoint,)))))
                procs[name] = subprocess.Popen([sys.executable, "-m", "deploy.run.peer_main", str(spec)], cwd=REPO,
                                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            deadline = time.monotonic() + 30
            while up < {"recorder", "a", "b"} and time.monotonic() < deadline:
                time.sleep(0.01)
            assert up >= {"recorder", "a", "b"}
            time.sleep(0.3)
            killed_at, wall_killed = time.monotonic(), time.time()
            procs["a"].send_signal(signal.SIGKILL)
            while "a" not in gone and time.monotonic() < killed_at + 5:
                time.sleep(0.001)
            assert "a" in gone and gone["a"] >= killed_at  # seen within the wait (ms on a quiet machine)
            assert "b" not in gone
        finally:
            for p in procs.values():
                if p.poll() is None:
                    p.terminate()
            for p in procs.values():
                p.wait(10)
            sub.undeclare()
    con = sqlite3.connect(tmp_path / "s.sqlite")
    (wall,) = con.execute("SELECT wall FROM messages WHERE kind = 'member_down' AND sender = 'a'").fetchone()
    con.close()
    assert wall >= wall_killed  # the recorder, another peer, saw it go too (after the kill)
    assert all(p.returncode is not None for p in procs.values())


def test_planner_killed_mid_session_restarts_and_rebuilds_its_state(tmp_path, write_team):
    text = DEMO.replace('kind = "planner"', 'kind = "planner"\nrestart = "on-failure"') + \
        '\n[[faults]]\nat = 40.0\nmember = "planner"\nfault = "kill"\n'
    out = tmp_path / "run"
    result = run_team(write_team(text), out)
    assert result.outcome == "completed", result.reason
    planners = [p for p in result.summary["peers"] if p["name"] == "planner"]
    assert [(p["instance"], p["exit_code"]) for p in planners] == [(0, -signal.SIGKILL), (1, 0)]
    assert "board matches the last one published" in (out / "logs" / "planner.log").read_text()

    boards = messages(out, "kind = 'task_board' AND sender = 'planner'")
    first_instance = [b for b in boards if b[0] <= 40.0]
    after = [b for b in boards if b[0] > 40.0]
    last_before = json.loads(first_instance[-1][4])
    first_after = json.loads(after[0][4])
    assert first_after["states"] == last_before["states"] or first_after["version"] > last_before["version"]
    assert first_after["version"] > last_before["version"]
    seqs = sorted(r[2] for r in messages(out, "sender = 'planner' AND seq >= 0"))
    assert seqs == list(range(len(seqs)))  # the restarted planner continued its own numbering


def test_a_restart_waits_for_the_dead_instances_token_to_go(tmp_path, write_team):
    """Zenoh counts liveliness tokens per key: while the killed planner's token is still up (here another session
    holds the same token until 3 s after the kill; under load the router can notice a dead link late) the new
    instance's token brings no PUT. The launcher must not take the new planner as listening before it is (its next
    tick went out to nobody and the run stalled in a CI run): it restarts only once the old token is gone."""
    from protocols import codec
    from protocols.keys import TeamKeys
    from protocols.messages import Tick
    from protocols.session import ZenohSettings, open_session

    text = DEMO.replace('kind = "planner"', 'kind = "planner"\nrestart = "on-failure"') + \
        '\n[[faults]]\nat = 40.0\nmember = "planner"\nfault = "kill"\n'
    out = tmp_path / "run"
    state = {"t": 0.0, "stop": False, "held": False}

    def ghost():
        while not (out / "endpoint.json").exists() and not state["stop"]:
            time.sleep(0.05)
        if state["stop"]:
            return
        ep = json.loads((out / "endpoint.json").read_text())
        keys = TeamKeys(ep["team"])

        def on_tick(sample):
            env = codec.decode(sample.payload.to_bytes())
            if not isinstance(env, codec.DecodeError) and isinstance(env.body, Tick):
                state["t"] = max(state["t"], env.body.time)

        cred = str(Path(ep["keys"]) / "credentials" / "planner.json") if ep["keys"] else ""  # (security is on)
        with open_session(ZenohSettings(mode="client", connect=(ep["router"],), credential=cred)) as s:
            sub = s.declare_subscriber(keys.clock, on_tick)
            while state["t"] < 30.0 and not state["stop"]:
                time.sleep(0.01)
            token = s.liveliness().declare_token(keys.alive("planner"))
            state["held"] = True
            while state["t"] < 39.9 and not state["stop"]:
                time.sleep(0.01)
            time.sleep(3.0)  # the kill lands at 40 s; its token "outlives" the process by 3 s
            token.undeclare()
            sub.undeclare()

    thread = threading.Thread(target=ghost, daemon=True)
    thread.start()
    try:
        result = run_team(write_team(text), out)
    finally:
        state["stop"] = True
        thread.join(20)
    assert state["held"]
    assert result.outcome == "completed", result.reason
    planners = [p for p in result.summary["peers"] if p["name"] == "planner"]
    assert [(p["instance"], p["exit_code"]) for p in planners] == [(0, -signal.SIGKILL), (1, 0)]
    con = sqlite3.connect(out / "session.sqlite")
    (gone,) = con.execute("SELECT MIN(wall) FROM messages WHERE kind = 'member_down' AND key LIKE '%/alive/planner'"
                          ).fetchone()
    con.close()
    assert gone <= planners[1]["started"] + 1.0  # restarted once the old token was gone (it outlived the kill by 3 s)
    ups = messages(out, "kind IN ('member_up', 'member_down') AND key LIKE '%/alive/planner'")
    assert [r[3] for r in ups][:3] == ["member_up", "member_down", "member_up"]


def test_peer_closes_cleanly_on_sigterm_and_sigint(tmp_path):
    """Every declared entity and the session are closed: the process exits 0 and promptly."""
    import msgspec

    from protocols.session import PeerSettings, ZenohSettings, open_session

    endpoint = free_endpoint()
    with open_session(ZenohSettings(mode="router", listen=(endpoint,))) as router:
        for sig in (signal.SIGTERM, signal.SIGINT):
            spec = tmp_path / f"echo-{sig}.json"
            spec.write_bytes(msgspec.json.encode(PeerSettings(
                name="e", kind="echo", team="sig", zenoh=ZenohSettings(mode="client", connect=(endpoint,)))))
            proc = subprocess.Popen([sys.executable, "-m", "deploy.run.peer_main", str(spec)], cwd=REPO,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline and not list(router.liveliness().get("mixteam/sig/alive/e", timeout=0.5)):
                time.sleep(0.05)
            proc.send_signal(sig)
            out, _ = proc.communicate(timeout=10)
            assert proc.returncode == 0, out
            assert "Traceback" not in out


def test_fault_plan_fail_task_the_robots_work_is_replanned(tmp_path, write_team):
    text = DEMO + '\n[[faults]]\nat = 20.0\nmember = "fetch"\nfault = "fail_task"\n'
    out = tmp_path / "run"
    result = run_team(write_team(text), out)
    assert result.outcome == "completed", result.reason
    failed = [json.loads(r[4]) for r in messages(out, "kind = 'ack_finish' AND sender = 'fetch'")
              if not json.loads(r[4])["ok"]]
    assert len(failed) == 1 and failed[0]["detail"] == "injected failure"
    assert result.summary["all_placed_correctly"] is True  # the failed spot was planned again and done


def test_every_peer_can_run_under_the_profiler(tmp_path, write_team, monkeypatch):
    """MIXTEAM_PROFILE=DIR: each peer writes its cProfile when it ends (where a simulated second goes)."""
    import pstats

    monkeypatch.setenv("MIXTEAM_PROFILE", str(tmp_path / "prof"))
    result = run_team(write_team(DEMO), tmp_path / "run")
    assert result.outcome == "completed", result.reason
    names = {p["name"] for p in result.summary["peers"]}
    files = {f.name for f in (tmp_path / "prof").glob("*.prof")}
    assert files == {f"{n}-0.prof" for n in names}
    planner = pstats.Stats(str(tmp_path / "prof" / "planner-0.prof"))
    assert any(name == "on_tick" for (_, _, name) in planner.stats)  # the peer's own loop was profiled
