"""serve / request: the skill interface pattern (query, hand-off to the loop, reply)."""
from __future__ import annotations

import threading

from protocols.messages import Rejection, SkillReply, SkillRequest
from protocols.peer import Peer, wait_for
from protocols.session import PeerSettings, ZenohSettings, free_endpoint, open_session


class Body(Peer):
    kind = "body"

    def setup(self) -> None:
        self.requests = []
        self.serve(self.keys.skill("robot"), self.on_skill)

    def on_skill(self, env):
        self.requests.append(env.body)
        if not isinstance(env.body, SkillRequest):
            return SkillReply(accepted=False, reason=f"a {env.kind} is not a skill request")
        if env.body.color not in ("pink", "green", "orange", "blue"):
            return SkillReply(accepted=False, reason=f"no {env.body.color} blocks in this lab")
        return SkillReply(accepted=True, expected_duration=25.0)


def test_request_reply_and_refusals():
    endpoint = free_endpoint()
    with open_session(ZenohSettings(mode="router", listen=(endpoint,))):
        body = Body(PeerSettings(name="world", kind="body", team="q", zenoh=ZenohSettings(mode="client", connect=(endpoint,))))
        asker = Peer(PeerSettings(name="robot", kind="peer", team="q", zenoh=ZenohSettings(mode="client", connect=(endpoint,))))
        threads = [threading.Thread(target=p.run) for p in (body, asker)]
        for t in threads:
            t.start()
        try:
            assert wait_for(lambda: asker.session is not None and body._running and asker._running, 10)
            key = asker.keys.skill("robot")
            ok = asker.request(key, SkillRequest(member="robot", skill="pick_and_place", subtask=3, color="pink"))
            assert isinstance(ok.body, SkillReply) and ok.body.accepted and ok.body.expected_duration == 25.0
            assert ok.sender == "world"
            no = asker.request(key, SkillRequest(member="robot", skill="pick_and_place", subtask=3, color="teal"))
            assert not no.body.accepted and "no teal blocks" in no.body.reason
            raw = list(asker.session.get(key, payload=b"\x00garbage", timeout=5.0))
            assert raw and raw[0].ok is not None
            from protocols import codec
            answer = codec.decode(raw[0].ok.payload.to_bytes())
            assert isinstance(answer.body, Rejection) and answer.body.of_kind == "invalid"
            assert asker.request(asker.keys.skill("nobody"), SkillRequest(member="x", skill="navigate"), 0.5) is None
        finally:
            body.stop()
            asker.stop()
            for t in threads:
                t.join(10)
    assert len(body.requests) == 2
