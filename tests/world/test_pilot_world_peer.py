"""The pilot world peer's request and liveliness handling (world/pilot/peer.py) with Zenoh replaced by lists, in
SAPIEN physics: a member that goes down between its accepted request and the tick that would start it."""
from __future__ import annotations

from protocols.events import KitFetched, SkillFailed
from protocols.messages import Envelope, SkillRequest, Tick
from protocols.session import PeerSettings
from tests.conftest import REPO
from world.pilot.peer import PilotWorldPeer

LAB = REPO / "deploy" / "scenarios" / "pilot-lab.toml"


def test_a_request_accepted_before_its_member_went_down_ends_failed_and_never_starts():
    """Kooka's fetch is accepted at t = 0 (it would start with the next tick) and Kooka's token goes before that
    tick: the world ends that request with a skill_failed naming it (the planner's only word on it: a fault-study
    session waited on such a fetch until max_time), Burra's request goes on, and no body moves Kooka's bin."""
    peer = PilotWorldPeer(PeerSettings(name="world", kind="pilot-world", team="t",
                                       params={"lab": str(LAB), "state_every": 5.0}))
    sent = []
    peer.serve = lambda key, handler: None
    peer.watch_members = lambda: None
    peer.publish = lambda key, body: sent.append((key, body))
    peer.setup()

    def ask(member, rid, subtask, t=0.0):
        return peer.on_skill(Envelope(v=1, team="t", sender=member, seq=rid, time=t,
                                      body=SkillRequest(member=member, skill="fetch", subtask=subtask, seconds=None,
                                                        id=rid)))

    assert ask("kooka", 7, "fetch11").accepted
    assert ask("burra", 8, "fetch12").accepted
    peer.on_member("kooka", False)
    for i in range(1, 4):
        peer.on_tick(Tick(tick=i, time=float(i), dt=1.0, mode="fast"))
    events = [b for k, b in sent if k.endswith("world/event")]
    failed = [e for e in events if isinstance(e, SkillFailed) and e.member == "kooka"]
    assert [(e.request, str(e.subtask)) for e in failed] == [(7, "fetch11")]
    assert "went down before it started" in failed[0].reason
    assert not peer.queued  # nothing left to start
    assert not [e for e in events if isinstance(e, SkillFailed) and e.member == "burra"]
    assert "kooka" not in peer.world._runs and "burra" in peer.world._runs  # only Burra's body moves
    for i in range(4, 200):
        peer.on_tick(Tick(tick=i, time=float(i), dt=1.0, mode="fast"))
    fetched = [e for k, e in sent if k.endswith("world/event") and isinstance(e, KitFetched)]
    assert all(e.member != "kooka" for e in fetched)


def _peer(**settings):
    peer = PilotWorldPeer(PeerSettings(name="world", kind="pilot-world", team="t",
                                       params={"lab": str(LAB), "state_every": 5.0}, **settings))
    sent = []
    peer.serve = lambda key, handler: None
    peer.subscribe = lambda key, handler: None
    peer.watch_members = lambda: None
    peer.publish = lambda key, body: sent.append((key, body))
    peer.setup()
    return peer, sent


def test_a_skill_request_is_cancelled_where_physics_has_it():
    """The pilot's members ask through ``SkillClient`` (issue 27): a cancel of a running request stops Kooka's fetch
    where physics has it, and its end, a SkillFailed "cancelled", names the request."""
    from protocols.messages import SkillCancel

    peer, sent = _peer()
    req = SkillRequest(member="kooka", skill="fetch", subtask="fetch11", seconds=None, id=3)
    assert peer.on_skill(Envelope(v=1, team="t", sender="kooka", seq=1, time=0.0, body=req)).accepted
    for i in range(1, 6):
        peer.on_tick(Tick(tick=i, time=float(i), dt=1.0, mode="fast"))
    assert peer.world.running("kooka").request == 3
    reply = peer.on_skill(Envelope(v=1, team="t", sender="kooka", seq=2, time=5.0,
                                   body=SkillCancel(member="kooka", id=3)))
    assert reply.accepted
    peer.on_tick(Tick(tick=6, time=6.0, dt=1.0, mode="fast"))
    ends = [b for k, b in sent if isinstance(b, SkillFailed)]
    assert [(e.member, e.request, e.reason) for e in ends] == [("kooka", 3, "cancelled")]
    assert peer.world.running("kooka") is None and peer.world.bins[11].reserved_by is None


def test_a_restarted_pilot_world_rebuilds_the_lab_from_the_recording(tmp_path):
    """After a restart the pilot world is the lab as recorded (``world.dispatch.restore``): its clock at the last
    tick, a bin fetched at its drop, a bin built set aside, the youBots and the human where they last stood."""
    import json

    from deploy.record.recorder import open_db

    db = tmp_path / "session.sqlite"
    rows = [(1.0, "tick", {}),
            (30.0, "kit_fetched", {"member": "kooka", "kit": 11}),
            (40.0, "kit_fetched", {"member": "kooka", "kit": 12}),
            (60.0, "kit_built", {"member": "human", "kit": 11, "station": "bench1"}),
            (61.0, "world_state", {"poses": [["kooka", 0.5, 1.0, 0.0, 1.2], ["burra", 1.5, 1.2, 0.0, 0.0],
                                             ["human", -1.0, -1.5, 0.0, 0.3], ["bin11", 0, 0, 0, 0]]}),
            (62.0, "tick", {})]
    con = open_db(db)
    con.executemany("INSERT INTO messages(time, wall, key, sender, seq, kind, body, payload) VALUES (?,?,?,?,?,?,?,?)",
                    [(t, 0.0, "k", "world", i, kind, json.dumps({"kind": kind, **body}), None)
                     for i, (t, kind, body) in enumerate(rows)])
    con.commit()
    con.close()
    peer, _ = _peer(restarted=1, recording=str(db))
    w, lab = peer.world, peer.lab
    assert peer.now == 62.0 and abs(w.t - 62.0) < 1e-9
    assert w.bin_state()[11] == "used" and w.bin_state()[12] == "dropped" and w.bin_state()[13] == "shelf"
    w.step(1.0)  # the rebuilt bins lie still where they were put
    for b, place in ((11, lab.empties_place(11)), (12, lab.drop_place(12))):
        p = w.bins[b].pose.p
        assert max(abs(p[0] - place[0]), abs(p[1] - place[1]), abs(p[2] - place[2])) < 0.01, (b, p, place)
    assert [round(float(v), 3) for v in w.bots["kooka"].robot.qpos()[:3]] == [0.5, 1.0, 1.2]
    assert w.avatar.xy == (-1.0, -1.5) and w.avatar.heading == 0.3
