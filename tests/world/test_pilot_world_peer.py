"""The pilot world peer's request and liveliness handling (world/pilot/peer.py) with Zenoh replaced by lists, in
SAPIEN physics: a member that goes down between its accepted request and the tick that would start it."""
from __future__ import annotations

from protocols.events import KitFetched, SkillFailed
from protocols.messages import Envelope, SkillRequest, Tick
from protocols.peer import PeerSettings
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
