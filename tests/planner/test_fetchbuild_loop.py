"""The fetch/build planner's pure decision loop (planner.fetchbuild.loop) driven with scripted messages:
allocation by authority mode (001 5.1, 003 III.A), dispatch and rescheduling (003 IV.F), the SAGAT probe
(001 section 3.1.3), and the refusals of invalid or infeasible messages. No Zenoh, no world."""
from __future__ import annotations

import msgspec
import pytest

from planner.engine import check
from planner.fetchbuild.loop import FetchBuildLoop
from planner.fetchbuild.problem import fetch_ids, load_problem, prefetched, with_handoff, with_robot_seconds
from planner.fetchbuild.settings import FetchBuildPlannerSettings, Send
from planner.silence import SILENCE_FACTOR
from protocols.events import KitFetched, SkillDone, SkillFailed, ZoneViolation
from protocols.messages import (AckFinish, AckStart, AllocationChoice, AllocationRequest, Dispatch, Envelope,
                                Rejection, SagatAnswer, SagatFreeze, SagatRating, SagatResponse, Schedule, SessionEnd, Tick)
from tests.conftest import REPO

PROBLEM_FILE = str(REPO / "deploy" / "problems" / "fetchbuild.json")
BASE = load_problem(PROBLEM_FILE, "robot")


def make_loop(**params) -> FetchBuildLoop:
    settings = FetchBuildPlannerSettings(problem=PROBLEM_FILE, solve_seconds=0.2, **params).resolved({})
    base = load_problem(PROBLEM_FILE, settings.robot, fetch_ids(settings.prefetched))
    return FetchBuildLoop(base, settings, seed=3)


class Script:
    """The team around the loop: members that start what they are dispatched at the first tick of its
    window and finish after their expected time (``factor`` times it for the subtasks named)."""

    def __init__(self, loop: FetchBuildLoop, factor: dict[str, float] | None = None) -> None:
        self.loop = loop
        self.factor = factor or {}
        self.t = 0.0
        self.seq = 0
        self.sent: list[Send] = []
        self.todo: dict[str, Dispatch] = {}  # member -> its dispatched, unstarted subtask
        self.doing: dict[str, tuple[str, float]] = {}  # member -> (subtask, finish time)

    def env(self, sender: str, body, t: float | None = None) -> Envelope:
        self.seq += 1
        return Envelope(v=1, team="fb", sender=sender, seq=self.seq, time=self.t if t is None else t, body=body)

    def act(self, sender: str, body, t: float | None = None) -> list[Send]:
        out = self.loop.on_action(self.env(sender, body, t), self.t)
        self._take(out)
        return out

    def _take(self, out: list[Send]) -> None:
        self.sent.extend(out)
        for s in out:
            if isinstance(s.body, Dispatch) and s.member not in self.doing:
                self.todo[s.member] = s.body

    def tick(self) -> list[Send]:
        out = self.loop.on_tick(Tick(tick=int(self.t), time=self.t, dt=1.0, mode="lockstep"), self.t)
        self._take(out)
        return out

    def step(self) -> None:
        """One second: the members report what is due, then the loop's tick."""
        for m, (sid, end) in list(self.doing.items()):
            if self.t >= end:
                del self.doing[m]
                self.act(m, AckFinish(member=m, subtask=sid))
        for m, d in list(self.todo.items()):
            if m not in self.doing and self.t >= d.earliest_start:
                del self.todo[m]
                dur = BASE.subtasks[[t.id for t in BASE.subtasks].index(d.subtask)].durations[m].expected
                self.doing[m] = (d.subtask, self.t + round(dur * self.factor.get(d.subtask, 1.0)))
                self.act(m, AckStart(member=m, subtask=d.subtask))
        self.tick()
        self.t += 1.0

    def run(self, until: float = 3000.0) -> SessionEnd:
        while self.t < until:
            self.step()
            end = self.of(SessionEnd)
            if end:
                return end[-1]
        raise AssertionError(f"no session end by {until:g} s")

    def of(self, kind: type, member: str | None = None) -> list:
        return [s.body for s in self.sent if isinstance(s.body, kind) and (member is None or s.member == member)]


def _a_member_dies_at_work() -> tuple[FetchBuildLoop, Script, str, str]:
    """A team with a world (its events heard) whose first member at work dies: it reports nothing more."""
    loop = make_loop(authority="autonomous")
    sc = Script(loop)
    while not sc.doing:
        sc.step()
    loop.on_world(sc.env("world", SkillFailed(member="robot", skill="noop", reason="a world is here")), sc.t)
    member, (sid, _end) = next(iter(sc.doing.items()))
    del sc.doing[member]
    sc.todo.pop(member, None)
    return loop, sc, member, sid


@pytest.mark.parametrize("word", ["none", "skill_failed"])
def test_a_dead_members_subtask_goes_back_to_the_pool_and_to_a_member_still_up(word):
    """With a world (its events heard), a dead member's subtask in progress waits for the world's word on what
    the body did: its skill_failed sends it back to the pool at once; without a word, twice its longest duration
    does (planner.silence). Either way someone still up does it (the dead member kept its durations only while
    the subtask was started: the reschedule gave it back to the dead robot before), and every subtask is done."""
    loop, sc, member, sid = _a_member_dies_at_work()
    loop.on_member(member, False)
    before = len(sc.of(Dispatch, member))
    sc.step()
    assert sid in loop.liveness.awaiting
    if word == "skill_failed":
        loop.on_world(sc.env("world", SkillFailed(member=member, skill="fetch", reason=f"{member} went down",
                                                  subtask=sid)), sc.t)
    else:
        for _ in range(int(SILENCE_FACTOR * loop.session.subs[sid].durations[member].ub) - 2):
            sc.step()
        assert sid in loop.liveness.awaiting  # not before its time
    end = sc.run()
    assert sid not in loop.liveness.awaiting
    done = {r["subtask"]: r for r in end.details["executed"]}
    assert set(done) == {t.id for t in BASE.subtasks}
    assert done[sid]["member"] != member
    assert not sc.of(Dispatch, member)[before:]  # nothing for the dead member


def test_a_member_that_dies_the_tick_its_body_finishes_keeps_the_worlds_word():
    """The world's SkillDone heard before the member's DELETE is acted on (it died at the tick its body finished:
    the fault study's fetchbuild-101, a PR2 killed at 119.5 s with its fetch done at 119.6): the subtask is done by
    the world's word, not left waiting for a word that came already (it waited twice its upper bound, went back to
    the pool, and the session stalled to max_time)."""
    loop, sc, member, sid = _a_member_dies_at_work()
    loop.on_world(sc.env("world", SkillDone(member=member, skill="fetch", subtask=sid)), sc.t)  # first the word
    loop.on_member(member, False)  # then the DELETE, acted on at the next tick
    sc.step()
    assert sid not in loop.liveness.awaiting and sid in loop.execution.finished
    end = sc.run()
    done = {r["subtask"]: r for r in end.details["executed"]}
    assert set(done) == {t.id for t in BASE.subtasks} and done[sid]["member"] == member


def _manual_allocation(loop: FetchBuildLoop) -> dict[str, str]:
    return {t.id: ("robot" if t.kind == "fetch" else "assistant" if int(t.id[-1]) % 2 else "subject")
            for t in loop.session.base.subtasks}


# --- the problem's transforms ---------------------------------------------------------------------------------
def test_problem_transforms_drop_prefetched_kits_and_take_the_robots_times():
    p = prefetched(BASE, {"fetch1"})
    assert "fetch1" not in {t.id for t in p.subtasks} and "build1" in {t.id for t in p.subtasks}
    assert all("fetch1" not in (e.before, e.after) for e in p.precedence)
    with pytest.raises(ValueError, match="unknown"):
        prefetched(BASE, {"fetch99"})
    r = with_robot_seconds(BASE, "robot", {"fetch2": 41.3})
    d = next(t for t in r.subtasks if t.id == "fetch2").durations["robot"]
    assert (d.lb, d.ub, d.expected) == (41.3, 42.0, 42.0)
    h = with_handoff(BASE, 2.0, 3.0)
    d0, d1 = BASE.subtasks[0].durations, h.subtasks[0].durations
    assert all(d1[m].ub == d0[m].ub + 5.0 and d1[m].expected == d0[m].expected + 2.0 for m in d0)


def test_a_missing_problem_file_is_a_clear_error():
    with pytest.raises(ValueError, match="params.problem"):
        load_problem("", "robot")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_problem("/nonexistent/fetchbuild.json", "robot")


def test_settings_check_the_authority_mode_and_take_the_scenarios_defaults():
    s = FetchBuildPlannerSettings(problem=PROBLEM_FILE).resolved({"authority": "semi", "sagat_at": 100})
    assert (s.authority, s.preference, s.sagat_at) == ("semi", "neutral", 100.0)
    with pytest.raises(ValueError, match="authority"):
        FetchBuildPlannerSettings(problem=PROBLEM_FILE, authority="boss").resolved({})


# --- autonomous: the robot allocates, dispatches and the team finishes ----------------------------------------
def test_autonomous_dispatches_a_checked_schedule_and_ends_with_the_figures():
    loop = make_loop(authority="autonomous")
    sc = Script(loop)
    sc.step()
    assert loop.phase == "executing" and not sc.of(AllocationRequest)
    sched = sc.of(Schedule)[0]
    assert check(loop.execution.problem, [msgspec.structs.asdict(e) for e in sched.entries]) == []
    end = sc.run()
    assert not sc.of(Rejection)
    done = end.details["executed"]
    assert {r["subtask"] for r in done} == {t.id for t in BASE.subtasks}
    assert end.details["check_errors"] == [] and end.details["window_violations"] == []
    assert end.details["station_overlaps"] == [] and end.details["kits_built"] == 8
    assert end.figures["assembly_time"] == end.details["assembly_time"] > 0
    # every dispatch came in its member's order, once what it waits for was done
    starts = {r["subtask"]: r["start"] for r in done}
    finishes = {r["subtask"]: r["finish"] for r in done}
    assert all(finishes[e.before] <= starts[e.after] for e in BASE.precedence)


def test_world_events_are_counted_by_type_and_zone_violations_by_class():
    loop = make_loop()
    sc = Script(loop)
    for body in (KitFetched(member="robot", kit=2), KitFetched(member="robot", kit=3),
                 SkillDone(member="robot", skill="fetch"), ZoneViolation(member="robot", zone="z", depth=0.1)):
        assert loop.on_world(sc.env("world", body), 0.0) == []
    assert loop.world_events == {"kit_fetched": 2, "skill_done": 1, "zone_violation": 1}
    assert loop.zone_violations == 1
    end = sc.run()
    assert end.details["world_events"] == {"kit_fetched": 2, "skill_done": 1, "zone_violation": 1}
    assert end.details["zone_violations"] == 1


# --- manual and semi-autonomous: the participant allocates ------------------------------------------------------
def test_manual_asks_the_participant_and_applies_its_allocation():
    loop = make_loop(authority="manual")
    sc = Script(loop)
    sc.step()
    req = sc.of(AllocationRequest, "subject")
    assert len(req) == 1 and req[0].mode == "manual" and loop.phase == "asking"
    assert {i.subtask for i in req[0].items} == {t.id for t in BASE.subtasks}
    assert not sc.of(Dispatch)
    good = _manual_allocation(loop)
    sc.t = 5.0
    sc.act("subject", AllocationChoice(member="subject", mode="manual", assignments=good))
    assert loop.phase == "executing" and not sc.of(Rejection)
    planned = {e.subtask: e.member for e in sc.of(Schedule)[0].entries}
    assert planned == good
    end = sc.run()
    assert {r["subtask"]: r["member"] for r in end.details["executed"]} == good
    assert end.details["participant_decision_seconds"] == 5.0 and end.details["allocation"] == good


def test_an_infeasible_or_invalid_allocation_is_refused_with_a_reason_and_changes_nothing():
    loop = make_loop(authority="manual")
    sc = Script(loop)
    sc.step()
    sc.sent.clear()
    # leaves subtasks out
    sc.act("subject", AllocationChoice(member="subject", mode="manual", assignments={"fetch1": "robot"}))
    rej = sc.of(Rejection)
    assert rej and "missing" in rej[0].reason and loop.phase == "asking"
    assert loop.allocation.attempt == 1 and sc.of(AllocationRequest)[-1].attempt == 1
    assert loop.execution.schedule is None and not sc.of(Schedule)
    sc.sent.clear()
    # the robot cannot build
    bad = {t.id: "robot" for t in BASE.subtasks}
    sc.act("subject", AllocationChoice(member="subject", mode="manual", assignments=bad, attempt=1))
    assert "cannot do build" in sc.of(Rejection)[0].reason and loop.phase == "asking"
    sc.sent.clear()
    # someone else than the participant; an answer to an old request; a start nobody dispatched
    sc.act("assistant", AllocationChoice(member="assistant", mode="manual", assignments={}, attempt=2))
    assert "only the participant" in sc.of(Rejection)[-1].reason
    sc.act("subject", AllocationChoice(member="subject", mode="manual", assignments=_manual_allocation(loop),
                                       attempt=0))
    assert "attempt 0" in sc.of(Rejection)[-1].reason and loop.phase == "asking"
    sc.act("robot", AckStart(member="robot", subtask="fetch1"))
    assert "not dispatched" in sc.of(Rejection)[-1].reason and loop.execution.started == {}
    sc.act("robot", AckStart(member="subject", subtask="fetch1"))
    assert "cannot speak for" in sc.of(Rejection)[-1].reason
    sc.act("stranger", AckStart(member="stranger", subtask="fetch1"))
    assert "not a member" in sc.of(Rejection)[-1].reason
    assert not sc.of(Schedule) and not sc.of(Dispatch)
    # a good allocation: planned; a start by the wrong member is refused
    sc.t = 5.0
    sc.act("subject", AllocationChoice(member="subject", mode="manual", assignments=_manual_allocation(loop),
                                       attempt=2))
    assert loop.phase == "executing" and loop.allocation.decision_seconds == 1.0 + 0.0 + 4.0  # request to answer
    sc.t = 6.0
    sc.tick()
    d = sc.of(Dispatch)[0]
    wrong = "subject" if d.member != "subject" else "assistant"
    sc.act(wrong, AckStart(member=wrong, subtask=d.subtask), t=7.0)
    assert isinstance(sc.sent[-1].body, Rejection) and loop.execution.started == {}
    sc.act(d.member, AckStart(member=d.member, subtask=d.subtask), t=7.0)
    assert loop.execution.started == {d.subtask: (d.member, 7.0)}


def test_after_max_attempts_the_robot_allocates():
    loop = make_loop(authority="manual", max_attempts=2)
    sc = Script(loop)
    sc.step()
    for attempt in range(2):
        sc.act("subject", AllocationChoice(member="subject", mode="manual", assignments={}, attempt=attempt))
    assert loop.phase == "executing" and "robot allocated" in loop.allocation.fallback
    assert len(sc.of(Rejection)) == 2 and sc.of(Schedule)


def test_semi_autonomous_keeps_the_participants_picks_and_allocates_the_rest():
    loop = make_loop(authority="semi")
    sc = Script(loop)
    sc.step()
    assert sc.of(AllocationRequest)[0].mode == "semi"
    picks = {"build1": "subject", "build2": "subject"}
    sc.act("subject", AllocationChoice(member="subject", mode="semi", assignments=picks))
    planned = {e.subtask: e.member for e in sc.of(Schedule)[0].entries}
    assert {s for s, m in planned.items() if m == "subject"} == set(picks)
    sc.act("subject", AllocationChoice(member="subject", mode="semi", assignments=picks))
    assert "no allocation was asked for" in sc.of(Rejection)[-1].reason


def test_a_preference_setting_asks_only_for_the_preference():
    loop = make_loop(authority="autonomous", preference="positive")
    sc = Script(loop)
    sc.step()
    req = sc.of(AllocationRequest)[0]
    assert req.mode == "preference" and req.items == ()
    sc.act("subject", AllocationChoice(member="subject", mode="preference"))
    assert "prefer to fetch or to build" in sc.of(Rejection)[-1].reason and loop.phase == "asking"
    sc.act("subject", AllocationChoice(member="subject", mode="preference", prefers="build", attempt=1))
    assert loop.phase == "executing" and loop.allocation.prefers == "build"


def test_no_answer_within_the_timeout_and_the_robot_allocates():
    loop = make_loop(authority="manual", answer_timeout=10.0)
    sc = Script(loop)
    for _ in range(11):
        sc.step()
    assert loop.phase == "asking"
    sc.step()
    assert loop.phase == "executing" and "within 10 s" in loop.allocation.fallback


# --- rescheduling ---------------------------------------------------------------------------------------------------
def test_an_overrun_triggers_a_reschedule_and_the_team_still_finishes():
    loop = make_loop()
    first = next(t.id for t in BASE.subtasks if t.kind == "build")
    sc = Script(loop, factor={first: 2.5})
    end = sc.run()
    resched = end.details["reschedules"]
    assert resched and any("upper bound" in r["reason"] and r["subtask"] == first for r in resched)
    assert all(r["check_errors"] == [] for r in resched)
    assert len(sc.of(Schedule)) == 1 + len(resched)
    assert end.figures["reschedules"] == float(len(resched))
    assert {r["subtask"] for r in end.details["executed"]} == {t.id for t in BASE.subtasks}


def test_an_overrunning_subtask_keeps_its_expected_end_through_other_reschedules():
    """Past its upper bound a member is expected to need overrun_margin of it more: that end stays where it
    is through the reschedules other members cause, and moves only when the member runs past it too (a
    person on the tablet waiting for the shown end of their work saw it move at every reschedule)."""
    loop = make_loop()
    first = next(t.id for t in BASE.subtasks if t.kind == "build")
    sc = Script(loop, factor={first: 3.0})
    exe = loop.execution

    def overruns() -> int:
        return sum(r["subtask"] == first and "upper bound" in r["reason"] for r in exe.reschedules)

    def shown_end() -> float:
        return next(e.finish for e in sc.of(Schedule)[-1].entries if e.subtask == first)

    while overruns() == 0 and sc.t < 3000:
        sc.step()
    assert overruns() == 1, "the scenario needs the subtask to run past its upper bound"
    end = shown_end()
    assert end > sc.t
    for _ in range(3):  # another member's event makes the planner reschedule before that end
        before = len(sc.of(Schedule))
        exe.reschedule("another member's event (the test)", next(iter(set(exe.started) - {first}), first))
        sc.step()  # its schedule goes out with the next tick's messages
        assert len(sc.of(Schedule)) > before and sc.t < end
        assert shown_end() == pytest.approx(end), (sc.t, end, shown_end())
    while overruns() == 1 and sc.t < 3000:  # once the member runs past that end, it moves
        sc.step()
    assert overruns() == 2 and shown_end() > end


def test_a_failure_is_done_again():
    loop = make_loop()
    sc = Script(loop)
    while not loop.execution.started:
        sc.step()
    sid, (m, _) = next(iter(loop.execution.started.items()))
    del sc.doing[m]
    sc.act(m, AckFinish(member=m, subtask=sid, ok=False, detail="dropped the kit"))
    assert sid not in loop.execution.started and loop.execution.failures[0]["subtask"] == sid
    assert "failed" in loop.execution.reschedules[-1]["reason"]
    end = sc.run()
    assert sid in {r["subtask"] for r in end.details["executed"]} and end.details["failures"]


# --- the SAGAT probe --------------------------------------------------------------------------------------------------
def test_sagat_freezes_at_sagat_at_and_scores_the_answers():
    loop = make_loop(sagat_at=120.0, prefetched=("1", "fetch5"))
    sc = Script(loop)
    while not sc.of(SagatFreeze):
        sc.step()
        assert sc.t < 400
    fz = sc.of(SagatFreeze, "subject")[0]
    assert fz.at - loop.execution.plan_t0 >= 120.0 and fz.at - loop.execution.plan_t0 < 121.0
    truth = loop.probe.result["truth"]
    assert set(truth) == {1, 5, 9, 13, 17}
    every = {t for q in truth.values() for ts in q.values() for t in ts}
    assert "fetch1" not in every and "fetch5" not in every
    # a perfect answer scores zero (eqs. 1-2), one with a wrong task scores two for question 1
    responses = tuple(SagatResponse(question=q, agent=a, tasks=tuple(ts))
                      for q, d in truth.items() for a, ts in d.items())
    sc.act("assistant", SagatAnswer(member="assistant", at=fz.at, responses=responses))
    assert "only the participant" in sc.of(Rejection)[-1].reason
    sc.act("subject", SagatAnswer(member="subject", at=fz.at + 5, responses=responses))
    assert "no SAGAT probe" in sc.of(Rejection)[-1].reason
    sc.act("subject", SagatAnswer(member="subject", at=fz.at, responses=responses))
    assert loop.probe.result["score"] == 0
    end = sc.run()
    assert end.details["sa_score"] == 0 == end.figures["sa_score"]
    assert len(sc.of(SagatFreeze)) == 1


def test_with_sagat_ends_the_session_ends_once_the_answers_are_scored():
    """001 6.2.1 (experiment 1 concluded after the questionnaire): with ``sagat_ends`` the planner ends the session
    at the tick after it scored the answers, with the score and question 17's truth in its end; the work not done
    is left out of the executed record, not reported finished."""
    loop = make_loop(sagat_at=300.0, sagat_ends=True)
    sc = Script(loop)
    while not sc.of(SagatFreeze):
        sc.step()
    fz = sc.of(SagatFreeze, "subject")[0]
    truth = loop.probe.result["truth"]
    responses = tuple(SagatResponse(question=q, agent=a, tasks=tuple(ts)) for q, d in truth.items() for a, ts in d.items())
    sc.act("subject", SagatAnswer(member="subject", at=fz.at, responses=responses))
    end = sc.run(until=sc.t + 3)
    assert "SAGAT" in end.reason and end.details["sa_score"] == 0 and "17" in end.details["sagat"]["truth"]
    executed = end.details["executed"]
    assert executed and len(executed) < len(BASE.subtasks) and all(r["finish"] is not None for r in executed)


def test_sagat_stores_the_likert_ratings_and_the_sa_score_ignores_them():
    """Table 1's Likert statements (2-4, 6-8, 10-12, 14-16, 18-20) come with the answer; the summary keeps
    them next to the SA score, which stays eqs. 1-2 over the objective questions."""
    scores = {}
    for ratings in ((), tuple(SagatRating(question=q, value=1 + q % 5) for q in (2, 3, 4, 6, 7, 8, 10, 11, 12, 14, 15, 16, 18, 19, 20))):
        # bounded by work, not seconds: the two runs must plan alike on a busy machine too (with 0.2 s each they
        # did not, in a clean-clone `make test`: 17 against 19)
        loop = make_loop(sagat_at=120.0, prefetched=("1", "fetch5"), search_iterations=2000)
        sc = Script(loop)
        while not sc.of(SagatFreeze):
            sc.step()
        fz = sc.of(SagatFreeze, "subject")[0]
        assert fz.statements == (2, 3, 4, 6, 7, 8, 10, 11, 12, 14, 15, 16, 18, 19, 20)  # Table 1 whole
        truth = loop.probe.result["truth"]
        responses = tuple(SagatResponse(question=q, agent=a, tasks=tuple(sorted(ts))[:1])  # some wrong, some right
                          for q, d in truth.items() for a, ts in d.items())
        if ratings:  # a statement rated twice is refused, nothing stored
            twice = ratings + (SagatRating(question=2, value=5),)
            sc.act("subject", SagatAnswer(member="subject", at=fz.at, responses=responses, ratings=twice))
            assert "rated once" in sc.of(Rejection)[-1].reason and "score" not in loop.probe.result
        sc.act("subject", SagatAnswer(member="subject", at=fz.at, responses=responses, ratings=ratings))
        end = sc.run()
        sagat = end.details["sagat"]
        assert sagat["ratings"] == {str(r.question): r.value for r in ratings}
        # rated: what the ratings are; not rated (a simulated participant): marked so, nothing invented
        assert ("not scored" if ratings else "not simulated") in sagat["ratings_note"]
        scores[bool(ratings)] = (end.details["sa_score"], end.figures["sa_score"], sagat["per_question"])
    assert scores[True] == scores[False]
    assert sorted(sagat["ratings"], key=int)[:3] == ["2", "3", "4"] and sagat["ratings"]["20"] == 1


def test_a_rating_out_of_the_likert_format_does_not_decode():
    ok = msgspec.msgpack.encode(SagatRating(question=2, value=5))
    assert msgspec.msgpack.decode(ok, type=SagatRating).value == 5
    for bad in ({"question": 2, "value": 6}, {"question": 2, "value": 0}, {"question": 5, "value": 3},
                {"question": 21, "value": 3}):
        with pytest.raises(msgspec.ValidationError):
            msgspec.msgpack.decode(msgspec.msgpack.encode(bad), type=SagatRating)


def test_no_probe_without_sagat_at():
    loop = make_loop()
    end = Script(loop).run()
    assert "sagat" not in end.details and "sa_score" not in end.figures


# --- the thin peer --------------------------------------------------------------------------------------------------
def _peer(params: dict, scenario: dict | None = None) -> tuple:
    from planner.fetchbuild.peer import FetchBuildPlanner
    from protocols.session import PeerSettings

    sent: list[tuple[str, object]] = []
    pl = FetchBuildPlanner(PeerSettings(name="planner", kind="fetchbuild-planner", team="fb", params=params,
                                        scenario=scenario or {}))
    pl.subscribe = lambda key, handler, **kw: sent.append(("subscribed", key))
    pl.publish = lambda key, body: sent.append((key, body))
    pl.watch_members = lambda: sent.append(("watching", pl.keys.all_alive))  # members that die (issue 17)
    return pl, sent


def test_the_peer_publishes_what_the_loop_returns_on_the_teams_keys():
    pl, sent = _peer({"problem": PROBLEM_FILE, "solve_seconds": 0.2, "robot_seconds": {"fetch1": 100.5},
                      "robot_seconds_from": "lab.toml"}, {"authority": "manual", "prefetched": ["fetch2"]})
    pl.setup()
    subscribed = {k for what, k in sent if what == "subscribed"}
    assert subscribed == {pl.keys.action(m) for m in ("subject", "robot", "assistant")} | {pl.keys.world_event,
                                                                                           pl.keys.estop}
    assert ("watching", pl.keys.all_alive) in sent  # the team's liveliness: a member that dies is gone
    assert "fetch2" not in pl.loop.session.subs  # the scenario's prefetched kit
    assert pl.loop.session.subs["fetch1"].durations["robot"].ub == 101.0  # the launcher's robot seconds
    pl.on_tick(Tick(tick=0, time=0.0, dt=1.0, mode="lockstep"))
    key, body = sent[-1]
    assert key == pl.keys.command("subject") and isinstance(body, AllocationRequest)
    pl.on_action(Envelope(v=1, team="fb", sender="robot", seq=3, time=0.0,
                          body=AckStart(member="robot", subtask="fetch1")))
    key, body = sent[-1]
    assert key == pl.keys.command("robot") and isinstance(body, Rejection) and body.of_seq == 3


def test_the_peer_needs_its_problem_file():
    pl, _ = _peer({})
    with pytest.raises(ValueError, match="params.problem"):
        pl.setup()


def test_a_reschedule_after_a_death_gets_the_reschedule_budget(monkeypatch):
    """In lockstep the first schedule has LOCKSTEP_ITERATIONS and 25 exact nodes an iteration; a reschedule (here
    after the robot went down) LOCKSTEP_RESCHEDULE_ITERATIONS and 2: at the full budget its exact search took up to
    4 s while the team waited (the fault study's early PR2 kill), against 0.5 s asked for failure to schedule."""
    import planner.fetchbuild.settings as fs
    from planner.engine import (EXACT_NODES_PER_ITERATION, LOCKSTEP_ITERATIONS, LOCKSTEP_RESCHEDULE_ITERATIONS,
                                RESCHEDULE_NODES_PER_ITERATION)
    budgets: list[tuple[int, int]] = []
    real = fs.solve

    def spy(p, **kw):
        budgets.append((kw["search_iterations"], kw["nodes_per_iteration"]))
        return real(p, **kw)

    monkeypatch.setattr(fs, "solve", spy)
    loop = make_loop(authority="autonomous", search_iterations=LOCKSTEP_ITERATIONS,
                     reschedule_iterations=LOCKSTEP_RESCHEDULE_ITERATIONS)
    sc = Script(loop)
    while sc.t < 43:
        sc.step()
    assert budgets == [(LOCKSTEP_ITERATIONS, EXACT_NODES_PER_ITERATION)]
    loop.on_member("robot", False)
    sc.tick()
    assert budgets[1:] == [(LOCKSTEP_RESCHEDULE_ITERATIONS, RESCHEDULE_NODES_PER_ITERATION)]
    assert loop.execution.reschedules[-1]["reason"] == "robot went down"
    assert loop.execution.reschedules[-1]["makespan"] is not None
    assert "robot" not in {a.member for a in loop.execution.schedule.assignments
                           if a.subtask not in loop.execution.started}
