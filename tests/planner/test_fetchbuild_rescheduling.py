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
