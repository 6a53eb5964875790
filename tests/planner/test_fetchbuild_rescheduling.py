"""003's rescheduling time in the pure loop (planner.fetchbuild.summary, issue 18): the simulated time from the
start of allocation to the first schedule in force, refused attempts included, the engine's wall-clock time
not in it; replanning during execution reported apart."""
from __future__ import annotations

from protocols.messages import AllocationChoice, AllocationRequest, Rejection

from .test_fetchbuild_loop import Script, _manual_allocation, make_loop


def test_the_robot_alone_takes_no_simulated_time_and_replanning_is_apart():
    loop = make_loop(authority="autonomous")
    end = Script(loop, factor={"build2": 1.6}).run()
    d = end.details
    assert d["rescheduling_time"] == 0.0 == end.figures["rescheduling_time"]
    assert d["planner_seconds_allocation"] > 0  # the engine's wall seconds: reported, not added
    assert d["replanning"]["count"] == len(d["reschedules"]) >= 1  # build2 ran past its upper bound
    assert end.figures["reschedules"] == d["replanning"]["count"]
    assert "simulated" in d["rescheduling_time_note"]


def test_the_participants_decisions_and_refused_attempts_are_the_rescheduling_time():
    loop = make_loop(authority="manual")
    sc = Script(loop)
    sc.step()  # t = 0: asked
    assert sc.of(AllocationRequest, "subject")
    sc.t = 40.0
    bad = dict(_manual_allocation(loop))
    bad["build1"] = "robot"  # the robot only fetches: refused
    sc.act("subject", AllocationChoice(member="subject", mode="manual", assignments=bad))
    assert sc.of(Rejection, "subject") and loop.phase == "asking"
    sc.t = 100.0
    sc.act("subject", AllocationChoice(member="subject", mode="manual", assignments=_manual_allocation(loop),
                                       attempt=1))
    assert loop.phase == "executing"
    end = sc.run()
    assert end.details["rescheduling_time"] == 100.0 and end.details["participant_decision_seconds"] == 100.0


def test_a_reschedule_that_finds_no_schedule_keeps_the_one_in_force():
    """When the engine finds no schedule of the rest even without the started work's windows (the
    reschedule used to crash on its makespan None), the schedule in force stays, the failed reschedule
    is recorded with the reason, and the team still finishes every subtask."""
    from planner.engine import EngineResult, SolveStatus
    loop = make_loop(authority="autonomous")
    real = loop.session.solve
    calls: list[str] = []

    def solve(p, rescheduling=False, limit=None):
        calls.append(p.name)
        if not rescheduling:  # the first schedule
            return real(p, limit=limit)
        return EngineResult(status=SolveStatus.UNKNOWN, makespan=None, lower_bound=0.0, solve_seconds=0.0,
                            message="no schedule found: made up by the test")

    loop.session.solve = solve
    end = Script(loop, factor={"build2": 1.6}).run()
    failed = end.details["reschedules"]
    assert len(calls) >= 3 and failed  # build2 ran past its upper bound: a reschedule, then its relaxed retry
    assert all(r["kept_current"] and r["makespan"] is None and "made up by the test" in r["relaxed"] for r in failed)
    assert len(end.details["schedules"]) == 1  # the first schedule stayed in force
    assert end.figures["reschedules"] == len(failed)
    assert {e["subtask"] for e in end.details["executed"]} == set(loop.session.subs)
    assert end.details["kits_built"] == sum(sid.startswith("build") for sid in loop.session.subs)
