import random

import pytest
from .kitting_checker import check_schedule

from planner.kitting.belief import BeliefState
from planner.kitting.planner import BoardState, Busy, PlannerParams, decide, plan
from protocols.kitting import SUBTASK_IDS

PATTERN = ("green", "pink", "orange", "blue", "green") * 4
WORK = PlannerParams().with_work_limit()  # bounded by work, not seconds: the same plans on a busy machine


def board(states=None, busy=None, pattern=PATTERN):
    st = {i: "initial" for i in SUBTASK_IDS}
    st.update(states or {})
    return BoardState(tuple(pattern), st, busy or {})


def check(result, b):
    assert result.schedule is not None and result.schedule.feasible
    mk = check_schedule(result.tau_new, result.schedule.entries, "robot" not in b.busy)
    assert mk == pytest.approx(result.makespan)
    remaining = {i for i in SUBTASK_IDS if b.states[i] != "placed_correct"}
    assert set(result.allocation) == remaining
    placed = {e.subtask for e in result.schedule.entries if e.kind == "place"}
    assert placed == remaining


def test_initial_board_robot_acts_now():
    b = board()
    res = plan(b, BeliefState.initial(), WORK)
    check(res, b)
    assert res.action.code == "R1"  # eqs. 21-22: the robot starts by placing a block
    timed = min((e for e in res.schedule.entries if e.member == "robot" and e.finish > e.start),
                key=lambda e: e.start)
    assert timed.start == pytest.approx(0.0) and timed.subtask == res.action.subtask
    assert res.timings["total_s"] > 0


def test_pattern_b_empty_board_the_robot_starts_with_a_placement(params=WORK):
    """000 Appendix B: V holds the subtasks the robot can do at once "by placing the blocks"; assignments (R2)
    take zero seconds and go out with it. On Pattern B's empty board the robot places a block now (R1), the
    assignments it schedules now are issued at once, and no schedule that starts otherwise is shorter."""
    from protocols.patterns import pattern

    b = board(pattern=pattern("B").colors)
    res = plan(b, BeliefState.initial(), params)
    check(res, b)
    assert res.action.code == "R1"
    assert b.state(res.action.subtask).value == "initial"
    robot = [e for e in res.schedule.entries if e.member == "robot"]
    physical_first = min((e for e in robot if e.finish > e.start), key=lambda e: e.start)
    assert physical_first.kind == "place" and physical_first.start == pytest.approx(0.0)
    now = {a.subtask for a in res.zero_time_actions if a.code == "R2"}
    assert now and now == {e.subtask for e in robot if e.kind == "assign" and e.start <= 1e-9}
    # the same problem with any robot node allowed first (the rule this replaces) is no shorter
    from planner.kitting.scheduling import solve_schedule
    free = solve_schedule(res.tau_new, robot_must_start=False, params=params.schedule)
    assert res.proven_optimal and res.makespan == pytest.approx(free.makespan)


def test_misplaced_block_is_fixed_before_its_spot():
    b = board({1: "placed_correct", 2: "misplaced"})
    res = plan(b, BeliefState.initial(), WORK)
    check(res, b)
    t = res.schedule_table()
    assert t[("fix", 2)][0] == "robot"
    assert t[("fix", 2)][2] <= t[("place", 2)][1] + 1e-9
    assert t[("place", 2)][2] <= t[("place", 3)][1] + 1e-9


def test_wrong_assignment_is_rejected_first():
    b = board({1: "assigned_robot_incorrect"})
    res = plan(b, BeliefState.initial(), WORK)
    assert res.zero_time_actions[0].code == "R6" and res.zero_time_actions[0].subtask == 1


def test_human_assignments_get_assign_subtasks():
    b = board({6: "assigned_human"})
    res = plan(b, BeliefState.initial(), WORK)
    check(res, b)
    kinds = {(nd.kind, nd.subtask) for nd in res.tau_new}
    for i, m in res.allocation.items():
        if m == "human" and i != 6:
            assert ("assign", i) in kinds
    assert ("assign", 6) not in kinds


def test_busy_robot_waits_and_busy_members_start_now():
    b = board({1: "placed_correct"}, busy={"robot": Busy(2, "place", 10.0), "human": Busy(6, "place", 2.0)})
    res = plan(b, BeliefState.initial(), WORK)
    check(res, b)
    assert res.action.code == "wait"
    t = res.schedule_table()
    assert t[("place", 2)] == ("robot", 0.0, 10.0)
    assert t[("place", 6)] == ("human", 0.0, 2.0)


def test_finished_board_has_empty_schedule():
    b = board({i: "placed_correct" for i in SUBTASK_IDS})
    res = plan(b, BeliefState.initial(), WORK)
    assert res.makespan == 0.0 and res.action.code == "wait"


def test_leading_human_gets_fewer_subtasks_than_following_human():
    b = board()
    follower = BeliefState.initial()
    leader = BeliefState.initial()
    for _ in range(6):
        follower = follower.observe_follow("F2")
        leader = leader.observe_follow("F1")
    n_h = lambda r: sum(m == "human" for m in r.allocation.values())  # noqa: E731
    assert n_h(plan(b, follower, WORK)) > n_h(plan(b, leader, WORK))


def test_decide_updates_belief_and_uses_previous():
    b = board()
    belief, first = decide(b, BeliefState.initial(), [("F1", None)])
    assert belief.p_follow < BeliefState.initial().p_follow
    b2 = board({1: "placed_correct"})
    belief, second = decide(b2, belief, [("F2", "M2")], previous=first)
    check(second, b2)
    assert "decision_s" in second.timings


def test_invalid_board_is_refused():
    with pytest.raises(ValueError):
        plan(board({3: "bogus"}), BeliefState.initial())
    with pytest.raises(ValueError):
        plan(board(busy={"robot": Busy(4, "fix")}), BeliefState.initial())


@pytest.mark.parametrize("seed", range(6))
def test_random_boards_give_feasible_plans(seed):
    rng = random.Random(seed)
    states = {}
    for w in range(4):
        k = rng.randint(0, 5)
        for s in range(k):
            states[w * 5 + s + 1] = "placed_correct"
        if k < 5:
            states[w * 5 + k + 1] = rng.choice(["initial", "misplaced", "assigned_human", "assigned_robot_correct"])
    pattern = [rng.choice(["green", "pink", "orange", "blue"]) for _ in SUBTASK_IDS]
    b = board(states, pattern=pattern)
    res = plan(b, BeliefState.initial(), WORK)
    check(res, b)


def test_c_v_acts_on_the_robots_own_assignments_and_a_correct_human_assignment_is_honoured():
    """000 eq. 10's c_v: moving a subtask the robot already assigned to the human (R5) costs c_v, so with c_v = 0
    the robot takes W4-1 back and at the default it leaves it. A correct assignment from the human is honoured
    (R4, the eq. 4 constraint of plan): even a following human with an orange spot (near for the human, far for
    the robot) does not get it back, and no R6 goes out for it."""
    from planner.kitting.allocation import AllocationParams
    from planner.kitting.belief import binomial_prior

    follower = BeliefState(binomial_prior(0.9), binomial_prior(0.1))
    b = board({16: "assigned_human"})
    free = plan(b, follower, PlannerParams(allocation=AllocationParams(c_v=0.0)).with_work_limit())
    assert free.allocation[16] == "robot" and ("R5", 16) in [(a.code, a.subtask) for a in free.zero_time_actions]
    sticky = plan(b, follower, WORK)
    assert sticky.allocation[16] == "human" and not any(a.code == "R5" for a in sticky.zero_time_actions)
    b = board({1: "placed_correct", 2: "placed_correct", 3: "assigned_robot_correct"})
    assert PATTERN[2] == "orange"
    kept = plan(b, follower, WORK)
    check(kept, b)
    assert kept.allocation[3] == "robot" and kept.action.code == "R4" and kept.action.subtask == 3
    assert not any(a.code == "R6" for a in kept.zero_time_actions)


def test_the_robot_assigns_while_its_arm_is_busy():
    """Assignments take zero seconds (000 Appendix B): a robot in the middle of a placement still tells the
    human what to do next (R2 now), and its own next placement waits for the arm."""
    from planner.kitting.belief import binomial_prior

    b = board({1: "placed_correct"}, busy={"robot": Busy(16, "place", 20.0)})
    res = plan(b, BeliefState(binomial_prior(0.9), binomial_prior(0.1)), WORK)
    check(res, b)
    now = [a.subtask for a in res.zero_time_actions if a.code == "R2"]
    assert now and all(res.allocation[s] == "human" for s in now)
    assert res.action.code == "wait"
