"""The fetch/build planner's objective (003 eq. 12 by default, the makespan as an option): the engine problem
it builds carries the objective, and the session's summary says which objective and which method produced
the schedule."""
from __future__ import annotations

import pytest

from planner.fetchbuild.loop import FetchBuildLoop
from planner.fetchbuild.problem import fetch_ids, load_problem
from planner.fetchbuild.settings import FetchBuildPlannerSettings
from protocols.messages import Schedule
from tests.planner.test_fetchbuild_loop import PROBLEM_FILE, Script


def make_loop(**params) -> FetchBuildLoop:
    settings = FetchBuildPlannerSettings(problem=PROBLEM_FILE, **params).resolved({})
    return FetchBuildLoop(load_problem(PROBLEM_FILE, settings.robot, fetch_ids(settings.prefetched)), settings, seed=3)


def test_the_default_objective_is_003s_and_a_wrong_one_is_refused():
    assert FetchBuildPlannerSettings(problem=PROBLEM_FILE).objective == "max_workload"
    with pytest.raises(ValueError, match="objective"):
        FetchBuildPlannerSettings(problem=PROBLEM_FILE, objective="tardiness").resolved({})


@pytest.mark.parametrize("objective", ["max_workload", "makespan"])
def test_the_schedule_and_the_summary_say_which_objective_and_method(objective):
    loop = make_loop(authority="autonomous", objective=objective, solve_seconds=3.0)
    sc = Script(loop)
    sc.step()
    first = loop.execution.schedules[0]
    assert first["objective"] == objective and first["status"] == "optimal" and first["method"]
    msg = sc.of(Schedule)[0]
    assert msg.method.startswith(objective + ":") and first["method"] in msg.method
    end = sc.run()
    d = end.details
    assert d["objective"] == objective and d["planner_method"] == first["method"]
    assert end.figures["planned_max_workload"] == pytest.approx(first["max_workload"])
    if objective == "max_workload":
        # 003 eq. 12's optimum on the team's problem (the handoff planned into every subtask included): no
        # member's work above it, proven by the allocation MILP
        assert "003 eq. 12" in first["method"]
        assert first["lower_bound"] == pytest.approx(first["max_workload"])
    else:
        assert first["lower_bound"] == pytest.approx(first["makespan"])
