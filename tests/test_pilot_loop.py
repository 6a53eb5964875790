"""The pilot planner's loop (planner/pilot/loop.py) fed scripted messages, no processes: 004's roles first, Kooka's
failure from its liveliness or its failed task, the autonomous replan without it, the manual condition's request,
choice and refusals, and the world's word on a dead member's subtask."""
from __future__ import annotations

import msgspec
import pytest

from deploy.team.resolve import member_params
from planner.pilot.loop import PilotLoop, PilotPlannerSettings
from planner.pilot.problem import pilot_problem
from protocols import codec
from protocols.events import KitFetched, SkillFailed
from protocols.messages import AckFinish, AckStart, AllocationChoice, AllocationRequest, Dispatch, Rejection, Schedule, Tick

M = ("human", "burra", "kooka")


@pytest.fixture(scope="module")
def durations():
    return member_params("pilot-planner", "planner", {"lab": "deploy/scenarios/pilot-lab.toml"}, {})


def _loop(durations, authority):
    s = msgspec.convert({**durations, "authority": authority, "solve_seconds": 0.3, "reschedule_seconds": 0.2},
                        PilotPlannerSettings)
    return PilotLoop(pilot_problem(M, s.robot_seconds, s.human_fetch_seconds, s.human_build), s)


class Script:
    def __init__(self, loop):
        self.loop, self.t, self.seq = loop, 0.0, {}

    def env(self, sender, body):
        self.seq[sender] = self.seq.get(sender, 0) + 1
        return codec.make("pilot", sender, self.seq[sender], self.t, body)

    def tick(self):
        out = self.loop.on_tick(Tick(tick=int(self.t), time=self.t, dt=1.0, mode="lockstep"), self.t)
        self.t += 1.0
        return out

    def act(self, sender, body):
        return self.loop.on_action(self.env(sender, body), self.t)

    def world(self, body):
        return self.loop.on_world(self.env("world", body), self.t)

    def do(self, member, sid):
        """The member starts and finishes ``sid`` (as dispatched)."""
        self.act(member, AckStart(member=member, subtask=sid))
        if sid.startswith("fetch"):
            self.world(KitFetched(member=member, kit=int(sid[5:])))
        self.t += 5.0
        return self.act(member, AckFinish(member=member, subtask=sid))


def _dispatches(out):
    return [(s.body.member, s.body.subtask) for s in out if isinstance(s.body, Dispatch)]


def _kooka_three(sc):
    """004's start: Kooka fetches three bins (and is sent for a fourth)."""
    out = sc.tick()
    assert any(isinstance(s.body, Schedule) for s in out)
    first = _dispatches(out)
    assert [m for m, _ in first] == ["kooka"]  # 004's roles: only Kooka can start (every build needs its bin)
    done = []
    while len(done) < 3:
        out = sc.tick()
        for m, sid in first + _dispatches(out):
            if m == "kooka" and sid not in done:
                sc.do(m, sid)
                done.append(sid)
        first = []
    return done


def test_autonomous_kooka_down_replans_without_it(durations):
    loop = _loop(durations, "autonomous")
    sc = Script(loop)
    done = _kooka_three(sc)
    assert all(s.startswith("fetch") for s in done)
    out = sc.tick()
    running = [sid for m, sid in _dispatches(out) if m == "kooka"]
    for sid in running:
        sc.act("kooka", AckStart(member="kooka", subtask=sid))
    loop.on_member("kooka", False)
    out = sc.tick()
    sched = [s.body for s in out if isinstance(s.body, Schedule)]
    assert len(sched) == 1, "a new schedule at the tick after the DELETE"
    assert all(e.member != "kooka" for e in sched[0].entries if e.subtask not in loop.started)
    # the fetch its body was doing waits for the world's word; a failure puts it back
    assert set(running) <= loop.awaiting.keys()
    for sid in running:
        sc.world(SkillFailed(member="kooka", skill="fetch", reason="kooka went down", subtask=sid))
        assert sid not in loop.started and sid not in loop.finished
    assert loop.failure["kooka_bins"] == sorted(done)
    assert not [d for d in _dispatches(sc.tick()) if d[0] == "kooka"]


def test_manual_asks_and_takes_only_a_complete_allocation(durations):
    loop = _loop(durations, "manual")
    sc = Script(loop)
    _kooka_three(sc)
    loop.on_member("kooka", False)
    out = sc.tick()
    req = [s.body for s in out if isinstance(s.body, AllocationRequest)]
    assert len(req) == 1 and "independent" in req[0].note and "burra_fetches" in req[0].note
    assert "kooka" not in req[0].members
    assert loop.phase == "deciding"
    assert _dispatches(sc.tick()) == []  # nothing new while the participant decides
    items = [str(i.subtask) for i in req[0].items]
    bad = sc.act("human", AllocationChoice(member="human", mode="manual", assignments={i: "kooka" for i in items}))
    assert [s.body for s in bad if isinstance(s.body, Rejection)]
    half = sc.act("human", AllocationChoice(member="human", mode="manual",
                                            assignments={i: "human" for i in items[:3]}))
    assert [s.body for s in half if isinstance(s.body, Rejection)]
    sc.t += 40.0
    ok = sc.act("human", AllocationChoice(member="human", mode="manual",
                                          assignments={i: "burra" if i.startswith("fetch") else "human" for i in items}))
    assert [s.body for s in ok if isinstance(s.body, Schedule)]
    assert loop.option == "burra_fetches" and loop.phase == "executing"
    assert loop.decision_seconds == pytest.approx(sc.t - loop.asked_at)
    assigned = {a.subtask: a.member for a in loop.schedule.assignments}
    assert all(assigned[i] == ("burra" if i.startswith("fetch") else "human") for i in items)


def test_a_failed_task_of_kooka_goes_by_the_world_and_counts_it_out(durations):
    loop = _loop(durations, "autonomous")
    sc = Script(loop)
    _kooka_three(sc)
    out = sc.tick()
    sid = next(s for m, s in _dispatches(out) if m == "kooka")
    sc.act("kooka", AckStart(member="kooka", subtask=sid))
    sc.world(KitFetched(member="kooka", kit=int(sid[5:])))
    out = sc.act("kooka", AckFinish(member="kooka", subtask=sid, ok=False, detail="injected failure"))
    assert sid in loop.finished and loop.disagreements
    assert "kooka" in loop.down
    assert [s.body for s in out if isinstance(s.body, Schedule)]


def test_a_subtask_the_world_never_heard_of_goes_back_to_the_pool(durations):
    """Kooka acknowledges the start of a fetch and dies before its skill request reaches the world (seen in a fault
    study: Burra killed at 223 s, the session ran into max_time with 12 subtasks never done): the world never says
    a word on it, so after twice its longest duration the fetch goes back to the pool and someone else gets it."""
    loop = _loop(durations, "autonomous")
    sc = Script(loop)
    _kooka_three(sc)
    out = sc.tick()
    running = [sid for m, sid in _dispatches(out) if m == "kooka"]
    assert running
    sid = running[0]
    sc.act("kooka", AckStart(member="kooka", subtask=sid))
    loop.on_member("kooka", False)
    sc.tick()
    assert sid in loop.awaiting and sid in loop.started
    ub = loop.subs[sid].durations["kooka"].ub
    scheds = []
    for _ in range(int(2 * ub) + 3):
        scheds += [s.body for s in sc.tick() if isinstance(s.body, Schedule)]
    assert sid not in loop.awaiting and sid not in loop.started
    assert scheds and [e.member for e in scheds[-1].entries if e.subtask == sid] in (["human"], ["burra"])
