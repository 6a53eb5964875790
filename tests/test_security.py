"""Security (issue #16): credentials and TLS at the router, the ACL generated from the key table,
and the peers' second-line checks. Real routers and clients on 127.0.0.1."""
from __future__ import annotations

import json
import sqlite3
import stat
import threading
import time
from pathlib import Path
from typing import Callable

import pytest
import zenoh

from deploy.team.security import (SecurityError, check_keys, issue_token, make_keys, roster, router_config,
                             security_on, verify_token)
from deploy.run.launcher import RunResult
from deploy.team.teamfile import load_team
from protocols import codec
from protocols.actions import SelectTask
from protocols.keys import TeamKeys
from protocols.messages import EmergencyStop, Fault, SessionEnd, Tick
from protocols.peer import Peer, wait_for
from protocols.session import PeerSettings, ZenohSettings, free_endpoint, open_session
from protocols.security import SEQ_STEP, Guard, RateLimit, access_control

from .conftest import DEMO, OPEN, messages, run_team
from .test_team import _canonical

TEAM = "demo"
K = TeamKeys(TEAM)


def _env(sender: str, seq: int, body, team: str = TEAM) -> bytes:
    return codec.encode(codec.make(team, sender, seq, 1.0, body))


@pytest.fixture
def team(write_team):
    return load_team(write_team(DEMO))


class Router:
    """A router opened the way the launcher opens it: usrpwd, the team's ACL and (optionally) TLS."""

    def __init__(self, team, tmp_path, tls: bool):
        self.keys = make_keys(team, tmp_path / "keys")
        self.tls = tls
        port = free_endpoint().rsplit(":", 1)[1]
        self.endpoint = f"{'tls' if tls else 'tcp'}/127.0.0.1:{port}"
        path = tmp_path / "router.json"
        path.write_text(json.dumps(router_config(team, self.keys, tls)))
        self.session = open_session(ZenohSettings(mode="router", listen=(self.endpoint,), router_config=str(path)))

    def client_settings(self, name: str | None, *, credential: str | None = None, ca: str | None = None) -> ZenohSettings:
        cred = credential if credential is not None else (str(self.keys.credential(name)) if name else "")
        return ZenohSettings(mode="client", connect=(self.endpoint,), credential=cred,
                             root_ca=ca if ca is not None else (str(self.keys.ca) if self.tls else ""))

    def client(self, name: str | None, **kw) -> zenoh.Session:
        return open_session(self.client_settings(name, **kw))

    def close(self) -> None:
        self.session.close()


def test_keys_folder_holds_one_credential_each_with_owner_only_secrets(team, tmp_path):
    keys = make_keys(team, tmp_path / "keys")
    names = {p.stem for p in (keys.root / "credentials").glob("*.json")}
    assert names == {"recorder", "planner", "participant", "fetch", "experimenter"}
    for path in [keys.users, keys.router_key, keys.root / "ca.key", *(keys.root / "credentials").iterdir()]:
        assert stat.S_IMODE(path.stat().st_mode) == 0o600, path
    users = dict(line.split(":", 1) for line in keys.users.read_text().split())
    assert users["fetch"] == json.loads(keys.credential("fetch").read_text())["password"]
    assert len(set(users.values())) == len(users)  # no two members share a password
    assert check_keys(team, keys.root) == keys
    keys.credential("fetch").chmod(0o644)
    with pytest.raises(SecurityError, match="readable by others.*chmod 600"):
        check_keys(team, keys.root)
    with pytest.raises(SecurityError, match="not empty"):
        make_keys(team, keys.root)


def test_security_is_on_by_default_loopback_included(write_team):
    """On by default (issue 29: on an open loopback team any local process could end the session); ``off`` is
    the explicit way out, and ``auto`` keeps the old rule (on only off loopback)."""
    assert security_on(load_team(write_team(DEMO)))
    lan = DEMO.replace('[[peers]]', '[zenoh]\nrouter = "tcp/0.0.0.0:7447"\n\n[[peers]]', 1)
    assert security_on(load_team(write_team(lan, "lan.toml")))
    assert not security_on(load_team(write_team(DEMO + OPEN, "off.toml")))
    assert not security_on(load_team(write_team(lan + '\n[security]\nenabled = false\n', "false.toml")))
    auto = '\n[security]\nenabled = "auto"\n'
    assert not security_on(load_team(write_team(DEMO + auto, "auto.toml")))
    assert security_on(load_team(write_team(lan + auto, "lan-auto.toml")))


def test_acl_lets_the_participant_publish_only_on_its_own_keys(team):
    acl = access_control(TEAM, roster(team))
    assert acl["default_permission"] == "deny"
    puts = {k for r in acl["rules"] if r["id"].startswith("participant/ingress/put") for k in r["key_exprs"]}
    assert puts == {K.action("participant"), K.tick_ack("participant"), K.audit("participant")}
    planner = {k for r in acl["rules"] if r["id"] == "planner/ingress/put" for k in r["key_exprs"]}
    assert {K.board, K.schedule, K.belief, K.session, "mixteam/demo/command/*"} <= planner
    assert K.clock not in planner and K.estop not in planner and "mixteam/demo/fault/*" not in planner
    experimenter = {k for r in acl["rules"] if r["id"] == "experimenter/ingress/put" for k in r["key_exprs"]}
    assert {K.estop, K.session, "mixteam/demo/fault/*"} <= experimenter and K.board not in experimenter
    queries = {k for r in acl["rules"] if r["id"] == "participant/ingress/query" for k in r["key_exprs"]}
    assert {q for q in queries if "/@adv/" not in q} == {K.skill("participant")}
    # and the caches of what it may hear, for what it missed while its link was cut (protocols.link); no other's
    hears = {k for r in acl["rules"] if r["id"] == "participant/egress/put" for k in r["key_exprs"]}
    cached = {q.removesuffix("/@adv/**").removesuffix("/@early") for q in queries if "/@adv/" in q}
    assert cached == hears and K.action("planner") not in cached


@pytest.mark.parametrize("tls", [False, True], ids=["tcp", "tls"])
def test_no_credential_wrong_password_or_untrusted_certificate_cannot_join(team, tmp_path, tls):
    router = Router(team, tmp_path, tls)
    try:
        wrong = tmp_path / "wrong.json"
        wrong.write_text(json.dumps({"user": "fetch", "password": "guessed"}))
        unknown = tmp_path / "unknown.json"
        unknown.write_text(json.dumps({"user": "eve", "password": "x"}))
        attempts = [dict(name=None), dict(name=None, credential=str(wrong)), dict(name=None, credential=str(unknown))]
        if tls:
            other = make_keys(team, tmp_path / "other-keys")
            attempts.append(dict(name="fetch", ca=str(other.ca)))  # the right password, an untrusted router
        for kw in attempts:
            with pytest.raises(Exception, match="Unable to connect"):
                router.client(**kw).close()
        # the team runs on: members with their own credentials still talk through the router
        got = []
        with router.client("planner") as planner, router.client("participant") as participant:
            sub = planner.declare_subscriber(K.action("participant"), lambda s: got.append(s.payload.to_bytes()))
            time.sleep(0.3)  # the subscription reaches the router
            participant.put(K.action("participant"), _env("participant", 0, SelectTask(actor="human", subtask=1, color="pink")))
            assert wait_for(lambda: got, 5)
            sub.undeclare()
    finally:
        router.close()


def test_participant_credential_cannot_publish_control_or_others_keys(team, tmp_path):
    router = Router(team, tmp_path, tls=True)
    heard: dict[str, list[str]] = {"recorder": [], "fetch": [], "planner": []}
    sessions, subs = [], []
    try:
        def listen(name, *keys):
            s = router.client(name)
            sessions.append(s)
            for key in keys:
                subs.append(s.declare_subscriber(key, lambda smp, n=name: heard[n].append(str(smp.key_expr))))
        listen("recorder", K.everything)
        listen("fetch", K.command("fetch"), K.fault("fetch"), K.board, K.schedule, K.clock, K.session, K.estop)
        listen("planner", K.all_actions, K.session)
        attacker = router.client("participant")
        sessions.append(attacker)
        time.sleep(0.5)  # every subscription reaches the router
        forged = [(K.action("fetch"), SelectTask(actor="human", subtask=2, color="pink")), (K.board, Tick(tick=9, time=9.0, dt=1.0, mode="lockstep")),
                  (K.schedule, Tick(tick=9, time=9.0, dt=1.0, mode="lockstep")),
                  (K.clock, Tick(tick=9, time=9.0, dt=1.0, mode="lockstep")),
                  (K.session, SessionEnd(reason="forged")), (K.fault("fetch"), Fault(member="fetch", fault="fail_task")),
                  (K.estop, EmergencyStop(engaged=True, reason="forged"))]
        for seq, (key, body) in enumerate(forged):
            attacker.put(key, _env("participant", seq, body))
        assert list(attacker.get(K.skill("fetch"), timeout=1.0)) == []  # another member's skill: no answer
        attacker.put(K.action("participant"), _env("participant", 99, SelectTask(actor="human", subtask=1, color="pink")))
        # one link, one FIFO: once its last put is heard, anything before it that passed would be too
        assert wait_for(lambda: K.action("participant") in heard["recorder"], 5)
        assert wait_for(lambda: K.action("participant") in heard["planner"], 5)
        assert heard["recorder"] == [K.action("participant")]
        assert heard["planner"] == [K.action("participant")]
        assert heard["fetch"] == []
        # the router's own session (the launcher: clock, faults) still reaches the members
        router.session.put(K.clock, _env("clock", 0, Tick(tick=0, time=0.0, dt=1.0, mode="lockstep")))
        assert wait_for(lambda: K.clock in heard["fetch"], 5)
    finally:
        for sub in subs:
            sub.undeclare()
        for s in sessions:
            s.close()
        router.close()


class Listener(Peer):
    kind = "listener"

    def setup(self) -> None:
        self.taken = []
        self.subscribe(self.keys.action("participant"), self.taken.append)
        self.subscribe(self.keys.board, self.taken.append)


def test_a_member_subscribed_to_the_whole_team_hears_only_what_its_role_may(team, tmp_path):
    """Every peer declares one subscription on the team's root (protocols.inbox); the router's egress rules decide
    what reaches it: the participant does not hear the Fetch's commands nor its faults, but hears its own and
    the board."""
    router = Router(team, tmp_path, tls=False)
    heard: list[str] = []
    sessions = []
    try:
        member = router.client("participant")
        sessions.append(member)
        sub = member.declare_subscriber(K.everything, lambda smp: heard.append(str(smp.key_expr)))
        planner, launcher = router.client("planner"), router.client("experimenter")
        sessions += [planner, launcher]
        time.sleep(0.5)
        planner.put(K.command("fetch"), _env("planner", 0, SessionEnd(reason="not for the participant")))
        launcher.put(K.fault("fetch"), _env("experimenter", 0, Fault(member="fetch", fault="fail_task")))
        planner.put(K.command("participant"), _env("planner", 1, SessionEnd(reason="for the participant")))
        planner.put(K.board, _env("planner", 2, SessionEnd(reason="for everyone")))
        assert wait_for(lambda: K.board in heard, 5)
        assert heard == [K.command("participant"), K.board]
        sub.undeclare()
    finally:
        for s in sessions:
            s.close()
        router.close()


def test_forged_and_replayed_envelopes_are_dropped_with_their_reason_recorded(team, tmp_path):
    """Without credentials (the second line alone): a sender that is not the key's member, another
    team's envelope, a replay and a control message from a member are each dropped and recorded."""
    from deploy.record.recorder import Recorder

    endpoint = free_endpoint()
    cast = roster(team)
    db = tmp_path / "s.sqlite"
    with open_session(ZenohSettings(mode="router", listen=(endpoint,))) as router:
        net = ZenohSettings(mode="client", connect=(endpoint,))
        recorder = Recorder(PeerSettings(name="recorder", kind="recorder", team=TEAM, zenoh=net, roster=cast,
                                         params={"path": str(db)}))
        planner = Listener(PeerSettings(name="planner", kind="listener", team=TEAM, zenoh=net, roster=cast))
        threads = [threading.Thread(target=p.run) for p in (recorder, planner)]
        for t in threads:
            t.start()
        try:
            assert wait_for(lambda: recorder._running and planner._running, 10)
            time.sleep(0.3)
            good = _env("participant", 5, SelectTask(actor="human", subtask=1, color="pink"))
            sends = [(K.action("participant"), _env("fetch", 0, SelectTask(actor="human", subtask=2, color="pink"))),          # sender mismatch
                     (K.action("participant"), _env("participant", 1, SelectTask(actor="human", subtask=3, color="pink"), team="other")),
                     (K.action("participant"), good),
                     (K.action("participant"), good),                                                # replay
                     (K.board, _env("participant", 6, Tick(tick=1, time=1.0, dt=1.0, mode="lockstep"))),
                     (K.board, _env("intruder", 0, Tick(tick=1, time=1.0, dt=1.0, mode="lockstep"))),
                     (K.action("participant"), _env("participant", 7, SelectTask(actor="human", subtask=4, color="pink")))]
            for key, payload in sends:
                router.put(key, payload)
            assert wait_for(lambda: len(planner.taken) >= 2 and planner.dropped >= 5, 5)
            assert [(e.sender, e.seq) for e in planner.taken] == [("participant", 5), ("participant", 7)]
        finally:
            planner.stop()
            recorder.stop()
            for t in threads:
                t.join(15)
    assert all(not t.is_alive() for t in threads) and planner.exit_code == 0  # it kept running and closed cleanly
    con = sqlite3.connect(db)
    rows = con.execute("SELECT key, sender, seq, body FROM messages WHERE kind = 'dropped'").fetchall()
    kept = con.execute("SELECT sender, seq FROM messages WHERE kind = 'select_task'").fetchall()
    con.close()
    by: dict[str, list[tuple[str, int, str]]] = {}
    for key, sender, seq, body in rows:
        b = json.loads(body)
        by.setdefault(b["by"], []).append((sender, seq, b["reason"]))
    for who in ("planner", "recorder"):  # the peer reported its drops; the recorder saw them itself too
        reasons = sorted(r.split(":")[0] for _, _, r in by[who])
        assert reasons == ["not allowed", "replay", "sender mismatch", "unknown sender", "wrong team"], (who, by[who])
    assert ("fetch", 0) in [(s, q) for s, q, _ in by["planner"]]
    assert sorted(kept) == [("participant", 5), ("participant", 7)]  # the replay is not in the record as taken


def test_guard_takes_honest_traffic_and_a_restarted_members_numbering():
    guard = Guard(K, {"participant": "member", "planner": "planner", "clock": "clock"})
    for seq in range(3):
        assert guard.check(K.action("participant"), codec.decode(_env("participant", seq, SelectTask(actor="human", subtask=1, color="pink")))) is None
    # a restarted member numbers on from instance << 32 (protocols.peer), above anything it sent before
    assert guard.check(K.action("participant"), codec.decode(_env("participant", 1 << 32, SelectTask(actor="human", subtask=1, color="pink")))) is None
    assert "replay" in guard.check(K.action("participant"), codec.decode(_env("participant", 2, SelectTask(actor="human", subtask=1, color="pink"))))
    assert guard.check(K.clock, codec.decode(_env("clock", 0, Tick(tick=0, time=0.0, dt=1.0, mode="lockstep")))) is None
    assert "not allowed" in guard.check(K.clock, codec.decode(_env("planner", 0, Tick(tick=0, time=0.0, dt=1.0, mode="lockstep"))))


def test_a_flood_of_forged_messages_leaves_the_session_as_it_was(tmp_path, write_team):
    """Forged session ends, ticks, boards and actions, another team's envelopes and garbage, sent
    without credentials while the team runs: the launcher takes the planner's end only, and the
    record minus the dropped and invalid rows is the undisturbed session's, message by message."""
    endpoint = free_endpoint()
    text = DEMO.replace('[[peers]]', f'[zenoh]\nrouter = "{endpoint}"\n\n[[peers]]', 1) + OPEN
    out = tmp_path / "run"
    stop = threading.Event()

    def forge():
        session = None
        while session is None and not stop.is_set():
            try:
                session = open_session(ZenohSettings(mode="client", connect=(endpoint,)))
            except Exception:  # noqa: BLE001 - the router is not up yet
                time.sleep(0.05)
        seq = 0
        tick = Tick(tick=3, time=1.5, dt=0.5, mode="lockstep")
        while not stop.is_set() and seq < 400:  # about 3000 messages, spread over the session
            for sender, team in (("intruder", TEAM), ("participant", TEAM), ("planner", "other")):
                session.put(K.session, _env(sender, seq, SessionEnd(reason="forged end"), team=team))
            session.put(K.clock, _env("participant", seq, tick))
            session.put(K.board, _env("fetch", seq, tick))
            session.put(K.action("participant"), _env("fetch", seq, SelectTask(actor="human", subtask=1, color="pink")))
            session.put(K.fault("fetch"), _env("participant", seq, Fault(member="fetch", fault="fail_task")))
            session.put(K.board, b"\x93garbage" * (seq % 5))  # (on an action key the planner would answer it)
            seq += 1
            time.sleep(0.005)
        stop.wait()
        session.close()

    forger = threading.Thread(target=forge)
    forger.start()
    try:
        result = run_team(write_team(text), out)
    finally:
        stop.set()
        forger.join(10)
    assert result.outcome == "completed", result.reason
    assert result.reason.startswith("planner:") and "forged" not in result.reason
    assert all(p["exit_code"] == 0 for p in result.summary["peers"])
    dropped = messages(out, "kind = 'dropped'")
    assert len(dropped) > 100
    honest = tmp_path / "honest"
    run_team(write_team(DEMO, "honest.toml"), honest)
    attacked = [r for r in _canonical(out) if r[3] not in ("dropped", "invalid")]
    assert attacked == _canonical(honest)
    launcher = {json.loads(body)["reason"].split(":")[0] for _, _, _, _, body, _ in dropped
                if json.loads(body)["by"] == "launcher"}
    assert {"unknown sender", "not allowed", "wrong team"} <= launcher


def test_the_guard_judges_a_message_whole_before_it_moves_the_replay_window():
    guard = Guard(K, {"participant": "member"})
    key = K.action("participant")

    def env(seq: int):
        return codec.decode(_env("participant", seq, SelectTask(actor="human", subtask=1, color="pink")))

    assert guard.check(key, env(1 << 40)).startswith("implausible seq")  # 256 restarts on: a forgery
    assert guard.check(key, env(5), take=False) is None  # judged, not taken (another check may refuse it)
    assert guard.check(key, env(3)) is None  # the window did not move
    assert guard.check(key, env(3)).startswith("replay")
    assert guard.check(key, env(4 + SEQ_STEP + 1)).startswith("implausible seq")
    assert guard.check(key, env((1 << 32) + 7)) is None  # a restarted member numbers on from instance << 32
    guard.take(key, env(2))  # taking an older one never moves the window back
    assert guard.check(key, env((1 << 32) + 7)).startswith("replay")


def test_a_rate_limit_refuses_what_comes_faster_and_queues_nothing():
    limit = RateLimit(rate=100.0, burst=10.0)
    start = time.monotonic()
    taken = sum(limit.allow(("participant", "k")) for _ in range(1000))
    elapsed = time.monotonic() - start
    assert 10 <= taken <= 10 + 100.0 * elapsed + 1 and limit.refused == 1000 - taken
    assert limit.allow(("fetch", "k"))  # per sender and key


class Clocked(Listener):
    def on_tick(self, tick) -> None:
        self.ticks = getattr(self, "ticks", 0) + 1


def test_a_stamp_far_ahead_of_the_clock_is_refused_not_held(tmp_path):
    """Wall clock: a message a little ahead of our clock (a sender whose tick came sooner) waits for the clock;
    one stamped far ahead (FAR_S, FAR_TICKS) is refused at once, with its reason, and moves nothing."""
    endpoint = free_endpoint()
    with open_session(ZenohSettings(mode="router", listen=(endpoint,))) as router:
        peer = Clocked(PeerSettings(name="planner", kind="listener", team=TEAM,
                                    zenoh=ZenohSettings(mode="client", connect=(endpoint,)),
                                    roster={"participant": "member", "clock": "clock", "planner": "planner"}))
        thread = threading.Thread(target=peer.run)
        thread.start()
        try:
            assert wait_for(lambda: peer._running, 10)
            time.sleep(0.3)

            def act(seq: int, t: float) -> bytes:
                return codec.encode(codec.make(TEAM, "participant", seq, t, SelectTask(actor="human", subtask=1,
                                                                                       color="pink")))

            def tick(n: int, t: float) -> bytes:
                return codec.encode(codec.make(TEAM, "clock", n, t, Tick(tick=n, time=t, dt=0.5, mode="fast")))

            router.put(K.clock, tick(1, 10.0))
            assert wait_for(lambda: getattr(peer, "ticks", 0) == 1, 5)
            router.put(K.action("participant"), act(1, 10.5))  # now
            router.put(K.action("participant"), act(2, 12.0))  # 4 ticks ahead: held for the clock
            router.put(K.action("participant"), act(1 << 20, 1e6))  # far ahead: refused
            router.put(K.action("participant"), act(3, 10.5))  # the far one moved no window: taken
            assert wait_for(lambda: len(peer.taken) == 2 and peer.dropped == 1, 5)
            assert [e.seq for e in peer.taken] == [1, 3] and peer.stamps["future"] == 1
            router.put(K.clock, tick(2, 12.0))
            assert wait_for(lambda: len(peer.taken) == 3, 5)
            assert [e.seq for e in peer.taken] == [1, 3, 2]
        finally:
            peer.stop()
            thread.join(15)
    assert peer.exit_code == 0


def _flood_while_it_runs(team: Path, out: Path, client: Callable[[], ZenohSettings],
                         batch: Callable[[int], list[tuple[str, bytes]]], count: int) -> tuple[RunResult, int]:
    """Run ``team`` while a client (``client()``'s settings, tried until the router and its keys are up) puts
    ``batch(i)`` for i = 0, 1, ... once every peer is up, until ``count`` messages; the result and how many went."""
    stop, sent = threading.Event(), [0]

    def forge():
        session = None
        while session is None and not stop.is_set():
            try:
                session = open_session(client())
            except Exception:  # noqa: BLE001 - the router (or the keys) not there yet
                time.sleep(0.05)
        if session is None:
            return
        up: set[str] = set()
        tokens = session.liveliness().declare_subscriber(K.all_alive, lambda s: up.add(str(s.key_expr)), history=True)
        while len(up) < 4 and not stop.is_set():  # the team is running: every peer hears what comes now
            time.sleep(0.01)
        i = 0
        while not stop.is_set() and sent[0] < count:
            msgs = batch(i)
            for key, payload in msgs:
                session.put(key, payload)
            sent[0] += len(msgs)
            i += 1
            if i % 25 == 0:
                time.sleep(0.002)
        stop.wait()
        tokens.undeclare()
        session.close()

    forger = threading.Thread(target=forge)
    forger.start()
    try:
        result = run_team(team, out)
    finally:
        stop.set()
        forger.join(30)
    return result, sent[0]


@pytest.mark.parametrize("count", [20_000, pytest.param(100_000, marks=pytest.mark.slow)])
def test_far_future_stamps_and_huge_sequence_numbers_cannot_take_a_members_place(tmp_path, write_team, count):
    """20 000 (and, marked slow, 100 000) hostile messages into an open team while it runs: actions in the participant's name stamped far
    in the future or numbered far beyond its own (which, taken, moved its replay window past every real action
    to come, and the session stalled), oversized and malformed payloads, another team's and unknown senders'.
    Each is refused whole (nothing of it changes a peer's state) and the session is the undisturbed one."""
    endpoint = free_endpoint()
    text = DEMO.replace('[[peers]]', f'[zenoh]\nrouter = "{endpoint}"\n\n[[peers]]', 1) + OPEN
    out = tmp_path / "run"
    act = SelectTask(actor="human", subtask=1, color="pink")
    big = b"\x93" + b"x" * 200_000

    def batch(i: int) -> list[tuple[str, bytes]]:
        return [
            (K.action("participant"), codec.encode(codec.make(TEAM, "participant", i, 1e6 + i, act))),  # far ahead
            (K.action("participant"), codec.encode(codec.make(TEAM, "participant", (1 << 40) + i, 0.5, act))),
            (K.action("fetch"), codec.encode(codec.make(TEAM, "fetch", (1 << 50) + i, 0.5, act))),
            (K.board, codec.encode(codec.make(TEAM, "planner", (1 << 45) + i, 1e9, Tick(tick=1, time=1.0, dt=0.5,
                                                                                        mode="lockstep")))),
            (K.session, _env("intruder", i, SessionEnd(reason="forged end"))),
            (K.session, _env("planner", i, SessionEnd(reason="forged end"), team="other")),
            (K.board, big if i % 50 == 0 else b"\x93garbage" * (i % 7)),
            (K.world_event, b"\xc1" * (i % 13 + 1)),
        ]

    result, sent = _flood_while_it_runs(write_team(text), out,
                                        lambda: ZenohSettings(mode="client", connect=(endpoint,)), batch, count)
    # the flood came while the team ran (how much of it depends on how fast the team ran beside it: the
    # forger shares this process with the launcher; the peers' reasons below show it reached them)
    print(f"flood: {sent} of {count} hostile messages sent while the session ran")  # (pytest -s shows it)
    assert sent >= 1_000, sent
    assert result.outcome == "completed", result.reason
    assert result.reason.startswith("planner:") and "forged" not in result.reason
    honest = tmp_path / "honest"
    run_team(write_team(DEMO, "honest.toml"), honest)
    attacked = [r for r in _canonical(out) if r[3] not in ("dropped", "invalid")]
    assert attacked == _canonical(honest)
    reasons = {json.loads(body)["reason"].split(":")[0] for *_, body, _ in messages(out, "kind = 'dropped'")
               if json.loads(body)["by"] == "planner"}
    assert {"far-future stamp", "implausible seq"} <= reasons, reasons


def test_an_insiders_flood_with_its_own_credential_reaches_only_its_own_key_and_stalls_nobody(tmp_path, write_team):
    """A process holding the participant's own credential (the secure default: fresh keys in the run folder) floods
    the team while it runs: on its own action key actions stamped far ahead, numbered far beyond the
    participant's, in another member's name, malformed and oversized; on every other key what the ACL refuses
    (session ends, ticks, boards, faults, other members' actions). The router lets through only its own key, the
    peers refuse each of those whole, and the session completes with the planner's end."""
    endpoint = free_endpoint()
    text = DEMO.replace('[[peers]]', f'[zenoh]\nrouter = "{endpoint}"\n\n[[peers]]', 1)
    out = tmp_path / "run"
    act = SelectTask(actor="human", subtask=1, color="pink")
    tick = Tick(tick=1, time=1.0, dt=0.5, mode="lockstep")

    def batch(i: int) -> list[tuple[str, bytes]]:
        return [  # its own key: through the router, refused by the peers
            (K.action("participant"), codec.encode(codec.make(TEAM, "participant", i, 1e6 + i, act))),
            (K.action("participant"), codec.encode(codec.make(TEAM, "participant", (1 << 40) + i, 0.5, act))),
            (K.action("participant"), codec.encode(codec.make(TEAM, "fetch", i, 0.5, act))),
            (K.action("participant"), b"\x93" + b"x" * 200_000 if i % 50 == 0 else b"\x93garbage" * (i % 7)),
            # every other key: refused by the router's ACL
            (K.session, _env("planner", i, SessionEnd(reason="forged end"))),
            (K.clock, _env("clock", (1 << 30) + i, tick)),
            (K.board, _env("planner", (1 << 30) + i, tick)),
            (K.fault("fetch"), _env("experimenter", i, Fault(member="fetch", fault="fail_task"))),
            (K.action("fetch"), _env("fetch", (1 << 30) + i, act)),
        ]

    credential = out / "keys" / "credentials" / "participant.json"  # written by the launcher as it starts
    result, sent = _flood_while_it_runs(
        write_team(text), out, lambda: ZenohSettings(mode="client", connect=(endpoint,), credential=str(credential)),
        batch, 20_000)
    print(f"insider flood: {sent} of 20000 messages sent while the session ran")  # (pytest -s shows it)
    assert sent >= 1_000, sent
    assert result.outcome == "completed", result.reason
    assert result.reason.startswith("planner:") and "forged" not in result.reason
    # nothing on another key got past the router: the recorder heard the insider on its own key only
    assert not messages(out, "body LIKE '%forged end%'")
    assert not messages(out, f"key IN ('{K.action('fetch')}', '{K.board}', '{K.clock}') AND seq >= {1 << 30}")
    # not asserted: that the record is the undisturbed one. The insider shares the participant's sender and key, so
    # the per-sender rate limit can drop the participant's own action among the flood (seen once in 4 runs on a
    # busy machine: its first select_task, and the session ran 16 rows longer); an insider harms its own member only
    answers = [b for *_, k, b in _canonical(out) if k == "rejection" and b.get("of_kind") == "invalid"]
    assert answers and all(b["of_sender"] == "participant" for b in answers)
    reasons = {json.loads(body)["reason"].split(":")[0] for *_, body, _ in messages(out, "kind = 'dropped'")
               if json.loads(body)["by"] == "planner"}
    assert {"far-future stamp", "implausible seq"} <= reasons, reasons


def test_secure_session_has_the_same_lockstep_record(tmp_path, write_team):
    """A full session with credentials, TLS and the ACL on loopback: the same record, message by message."""
    plain = run_team(write_team(DEMO), tmp_path / "plain")
    secure_text = DEMO + '\n[security]\nenabled = "on"\ntls = "on"\n'
    secure = run_team(write_team(secure_text, "secure.toml"), tmp_path / "secure")
    assert plain.outcome == secure.outcome == "completed", (plain.reason, secure.reason)
    assert secure.summary["router"].startswith("tls/")
    assert _canonical(tmp_path / "plain") == _canonical(tmp_path / "secure")
    assert messages(tmp_path / "secure", "kind = 'dropped'") == []
    # no secret in the record or the logs
    passwords = [json.loads(p.read_text())["password"] for p in (tmp_path / "secure" / "keys" / "credentials").iterdir()]
    blobs = [p.read_bytes() for p in (tmp_path / "secure").rglob("*") if p.is_file() and "keys" not in p.parts]
    assert passwords and not any(pw.encode() in blob for pw in passwords for blob in blobs)


def test_gateway_tokens_are_short_lived_and_unforgeable(team, tmp_path):
    keys = make_keys(team, tmp_path / "keys")
    token = issue_token(keys, "participant", ttl=60, now=1000.0)
    assert verify_token(keys, token, now=1030.0) == "participant"
    with pytest.raises(SecurityError, match="expired"):
        verify_token(keys, token, now=1061.0)
    member, expiry, sig = token.split(".")
    with pytest.raises(SecurityError, match="forged"):
        verify_token(keys, f"fetch.{expiry}.{sig}", now=1030.0)
    with pytest.raises(SecurityError, match="no credential"):
        issue_token(keys, "nobody")


def test_keys_command_writes_a_folder_and_refuses_a_used_one(tmp_path, write_team):
    from click.testing import CliRunner

    from deploy.cli import main

    team = write_team(DEMO)
    out = tmp_path / "k"
    first = CliRunner().invoke(main, ["keys", str(team), "--out", str(out), "--host", "192.168.1.5"])
    assert first.exit_code == 0, first.output
    assert "credentials for experimenter, fetch, participant, planner, recorder" in first.output
    password = json.loads((out / "credentials" / "fetch.json").read_text())["password"]
    assert password not in first.output  # never printed
    again = CliRunner().invoke(main, ["keys", str(team), "--out", str(out)])
    assert again.exit_code != 0 and "is not empty" in again.output
    external = DEMO.replace('name = "fetch"\nkind = "fetch"', 'name = "fetch"\nkind = "fetch"\nexternal = true\nlockstep = false')
    secured = external + f'\n[security]\nenabled = "on"\nkeys = "{tmp_path / "missing"}"\n'
    from deploy.run.launcher import LaunchError

    with pytest.raises(LaunchError, match="holds no team keys.*mixteam keys"):
        run_team(write_team(secured, "ext.toml"), tmp_path / "run")
    no_keys = external + '\n[security]\nenabled = "on"\n'
    with pytest.raises(LaunchError, match="external members need their credentials before the run"):
        run_team(write_team(no_keys, "ext2.toml"), tmp_path / "run2")
