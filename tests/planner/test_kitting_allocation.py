import itertools
import random

import pytest

from planner.kitting.allocation import OpenSubtask, AllocationParams, expected_costs, solve_allocation


def brute_force(items, pf, pe, params, hl, rl, exclude):
    best = None
    for bits in itertools.product((0, 1), repeat=len(items)):
        alloc = {it.subtask: ("human" if b else "robot") for it, b in zip(items, bits)}
        u = [it for it in items if it.robot_can_start_now]
        if u and all(alloc[it.subtask] == "human" for it in u):
            continue  # eq. 14
        if any(alloc == ex for ex in exclude):
            continue  # constraint 3
        h = hl + sum(expected_costs(it, pf, pe, params)[0] for it in items if alloc[it.subtask] == "human")
        r = rl + sum(expected_costs(it, pf, pe, params)[1] for it in items if alloc[it.subtask] == "robot")
        z = max(h, r)
        if best is None or z < best:
            best = z
    return best


def random_items(rng, n):
    return [
        OpenSubtask(i + 1, rng.choice([4.5, 7.6, 6.0]), rng.choice([25.0, 45.0, 30.0]),
                       rng.choice([None, None, "human", "robot"]), rng.random() < 0.4)
        for i in range(n)
    ]


@pytest.mark.parametrize("seed", range(12))
def test_allocation_matches_brute_force(seed):
    rng = random.Random(seed)
    items = random_items(rng, rng.randint(1, 9))
    pf, pe = rng.random(), rng.random()
    hl, rl = rng.choice([0.0, 5.0]), rng.choice([0.0, 15.0])
    # the model's optimum, not the planner's real-time budget (0.05 s of wall time: on a busy machine HiGHS
    # stops before it has proved the optimum, and the test would measure the machine)
    params = AllocationParams(time_limit_s=30.0)
    res = solve_allocation(items, pf, pe, params, human_fixed_load=hl, robot_fixed_load=rl)
    assert res.proven_optimal
    assert res.objective == pytest.approx(brute_force(items, pf, pe, AllocationParams(), hl, rl, []), abs=1e-6)
    u = [it.subtask for it in items if it.robot_can_start_now]
    if u:
        assert any(res.allocation[i] == "robot" for i in u)  # eq. 14


def test_exclusions_are_honoured_and_match_brute_force():
    rng = random.Random(7)
    items = random_items(rng, 6)
    params = AllocationParams(time_limit_s=30.0)  # the optimum, not the real-time budget
    exclude = []
    for _ in range(4):
        res = solve_allocation(items, 0.6, 0.2, params, exclude=exclude)
        assert res.feasible
        assert all(res.allocation != ex for ex in exclude)
        assert res.objective == pytest.approx(brute_force(items, 0.6, 0.2, params, 0, 0, exclude), abs=1e-6)
        exclude.append(res.allocation)


def test_all_allocations_excluded_is_infeasible():
    items = [OpenSubtask(1, 5.0, 25.0, None, True)]
    # with U = {1}, eq. 14 forces the robot; excluding that leaves nothing
    res = solve_allocation(items, 0.7, 0.1, exclude=[{1: "robot"}])
    assert not res.feasible


def test_preference_moves_work():
    items = [OpenSubtask(i, 5.0, 25.0) for i in range(1, 9)]
    follower = solve_allocation(items, 0.95, 0.0)
    leader = solve_allocation(items, 0.02, 0.0, AllocationParams(c_f=60.0))
    n_h = lambda r: sum(m == "human" for m in r.allocation.values())  # noqa: E731
    assert n_h(follower) > n_h(leader)


def test_switch_penalty_keeps_previous_allocation():
    # two identical subtasks; one already allocated to the robot: the penalty decides
    items = [OpenSubtask(1, 10.0, 10.0, "robot"), OpenSubtask(2, 10.0, 10.0, None)]
    res = solve_allocation(items, 1.0, 0.0, AllocationParams(c_v=5.0))
    assert res.allocation == {1: "robot", 2: "human"}
