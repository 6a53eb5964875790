import itertools
import random

import pytest
from .kitting_checker import check_schedule

from protocols.kitting import HUMAN, ROBOT, KittingTiming, ScheduledTask, build_tau_new, make_subtasks
DRAW_ORDER = ("green", "pink", "orange", "blue")  # the order these random instances were drawn in
from planner.bounds import carlier_bound, jackson_preemptive
from planner.kitting.scheduling import ScheduleParams, solve_schedule


def semi_active(nodes, seqs):
    """Earliest starts for given member sequences, or None if they contradict precedence."""
    prev = {}
    for seq in seqs.values():
        for a, b in zip(seq, seq[1:]):
            prev[b] = a
    start, done = {}, set()
    while len(done) < len(nodes):
        progress = False
        for i, nd in enumerate(nodes):
            if i in done:
                continue
            deps = list(nd.preds) + ([prev[i]] if i in prev else [])
            if all(p in done for p in deps):
                start[i] = max([0.0] + [start[p] + nodes[p].duration for p in deps])
                done.add(i)
                progress = True
        if not progress:
            return None
    return start


def v_set(nodes, mem):
    """V of 000 eqs. 21-22: the robot's placements free to start now (never an assignment or a fix)."""
    return [i for i in mem[ROBOT] if not nodes[i].preds and nodes[i].kind == "place"]


def brute_force(nodes, robot_must_start):
    """Every pair of member orders; eqs. 21-22 as printed: some node of V starts at 0 (when V is not empty)."""
    mem = {m: [i for i, nd in enumerate(nodes) if nd.member == m] for m in (HUMAN, ROBOT)}
    v = v_set(nodes, mem)
    best = float("inf")
    for ph in itertools.permutations(mem[HUMAN]):
        for pr in itertools.permutations(mem[ROBOT]):
            st = semi_active(nodes, {HUMAN: ph, ROBOT: pr})
            if st is None or (robot_must_start and v and min(st[i] for i in v) > 1e-9):
                continue
            best = min(best, max(st[i] + nodes[i].duration for i in st))
    return best


def random_nodes(rng, n_spots):
    """tau_new of a random small board: a few spots spread over workspaces, random allocation and fixes;
    assignments take zero time (000 Appendix B, the planner's default) or one second."""
    timing = KittingTiming(assign_s=rng.choice([0.0, 1.0]))
    subtasks = make_subtasks([rng.choice(DRAW_ORDER) for _ in range(20)], timing)
    spots = sorted(rng.sample(range(1, 21), n_spots))
    alloc = {i: rng.choice([HUMAN, ROBOT]) for i in spots}
    misplaced = {i for i in spots if rng.random() < 0.2}
    needs = {i: alloc[i] == HUMAN and rng.random() < 0.6 for i in spots}
    return build_tau_new(spots, alloc, subtasks, timing, needs_assign=needs, misplaced=misplaced)


@pytest.mark.parametrize("seed", range(25))
def test_schedule_matches_brute_force_on_small_instances(seed):
    rng = random.Random(seed)
    nodes = random_nodes(rng, rng.randint(2, 5))
    if sum(nd.member == ROBOT for nd in nodes) > 6 or sum(nd.member == HUMAN for nd in nodes) > 6:
        pytest.skip("too big for brute force")
    must = rng.random() < 0.7
    res = solve_schedule(nodes, robot_must_start=must, params=ScheduleParams(time_limit_s=2.0))
    assert res.feasible and res.proven_optimal
    mk = check_schedule(nodes, res.entries, must)
    assert mk == pytest.approx(res.makespan)
    assert res.makespan == pytest.approx(brute_force(nodes, must), abs=1e-6)
    assert res.lower_bound <= res.makespan + 1e-9


def test_in_progress_subtasks_start_now_and_block_their_member():
    nodes = (
        ScheduledTask("place", 1, ROBOT, 10.0, (), True),
        ScheduledTask("place", 2, ROBOT, 25.0, (0,)),
        ScheduledTask("place", 6, ROBOT, 25.0, ()),
        ScheduledTask("place", 11, HUMAN, 3.0, (), True),
        ScheduledTask("place", 12, HUMAN, 5.0, (3,)),
    )
    res = solve_schedule(nodes, robot_must_start=True)
    check_schedule(nodes, res.entries, True)
    assert res.makespan == pytest.approx(60.0)
    assert res.proven_optimal


def test_jackson_bound():
    # one machine, jobs (release, duration, tail): preemptive optimum by hand; the schedule and the formula agree
    for jobs, want in (([(0, 4, 0), (1, 1, 10)], 12.0), ([(0, 1, 0), (0, 2, 0), (0, 3, 0)], 6.0)):
        assert jackson_preemptive(list(jobs)) == pytest.approx(want)
        assert carlier_bound(list(jobs)) == pytest.approx(want)
    rng = random.Random(5)
    for _ in range(300):
        jobs = [(rng.uniform(0, 20), rng.uniform(0, 10), rng.uniform(0, 20)) for _ in range(rng.randint(1, 8))]
        assert jackson_preemptive(list(jobs)) == pytest.approx(carlier_bound(list(jobs)))


def cpsat_makespan(nodes, must):
    cp_model = pytest.importorskip("ortools.sat.python.cp_model")
    scale = 1000
    m = cp_model.CpModel()
    d = [int(round(nd.duration * scale)) for nd in nodes]
    hor = sum(d) + 1
    s = [m.NewIntVar(0, hor, "") for _ in nodes]
    ivs = {HUMAN: [], ROBOT: []}
    for i, nd in enumerate(nodes):
        ivs[nd.member].append(m.NewIntervalVar(s[i], d[i], s[i] + d[i], ""))
        for p in nd.preds:
            m.Add(s[i] >= s[p] + d[p])
    for v in ivs.values():
        m.AddNoOverlap(v)
    v = [i for i, nd in enumerate(nodes) if nd.member == ROBOT and not nd.preds]
    if must and v:
        lits = [m.NewBoolVar("") for _ in v]
        for lit, i in zip(lits, v):
            m.Add(s[i] == 0).OnlyEnforceIf(lit)
        m.AddBoolOr(lits)
    z = m.NewIntVar(0, hor, "")
    for i in range(len(nodes)):
        m.Add(z >= s[i] + d[i])
    m.Minimize(z)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = 10
    solver.parameters.num_workers = 1
    assert solver.Solve(m) == cp_model.OPTIMAL
    return solver.ObjectiveValue() / scale


@pytest.mark.parametrize("seed", range(8))
def test_schedule_matches_cpsat_on_kitting_sized_instances(seed):
    rng = random.Random(100 + seed)
    nodes = random_nodes(rng, rng.randint(8, 14))
    res = solve_schedule(nodes, robot_must_start=True, params=ScheduleParams(time_limit_s=5.0))
    check_schedule(nodes, res.entries, True)
    ref = cpsat_makespan(nodes, True)
    # durations are rounded to 1 ms for CP-SAT
    tol = 1e-3 * len(nodes)
    assert res.proven_optimal
    assert res.makespan == pytest.approx(ref, abs=tol)


@pytest.mark.parametrize("seed", range(25))
def test_branch_and_bound_alone_matches_brute_force(seed):
    """The exact search from a poor incumbent (no heuristic help) proves the brute-force optimum."""
    from planner.kitting.bnb import branch_and_bound
    from planner.kitting.instance import Instance

    rng = random.Random(1000 + seed)
    nodes = random_nodes(rng, rng.randint(2, 5))
    if sum(nd.member == ROBOT for nd in nodes) > 6 or sum(nd.member == HUMAN for nd in nodes) > 6:
        pytest.skip("too big for brute force")
    must = rng.random() < 0.7
    inst = Instance(nodes, must)
    ub = sum(inst.d) + 1.0
    res = branch_and_bound(inst.d, inst.member, [sorted(p) for p in inst.preds], inst.topo, inst.tail, inst.V, ub,
                           root_lb=inst.lb, before_v=inst.Z0)
    assert res.proven and res.seqs is not None
    val, start = inst.evaluate(res.seqs)
    assert val == pytest.approx(res.value)
    assert val == pytest.approx(brute_force(nodes, must), abs=1e-6)


@pytest.mark.parametrize("seed", range(6))
def test_milp_only_and_bnb_only_agree(seed):
    """Either exact method alone (the other switched off) proves the same optimum on kitting-sized steps."""
    rng = random.Random(300 + seed)
    nodes = random_nodes(rng, rng.randint(8, 12))
    a = solve_schedule(nodes, params=ScheduleParams(time_limit_s=5.0, use_bnb=False))
    b = solve_schedule(nodes, params=ScheduleParams(time_limit_s=5.0, milp_fallback=False))
    for r in (a, b):
        assert r.proven_optimal
        assert check_schedule(nodes, r.entries, True) == pytest.approx(r.makespan)
        assert r.lower_bound <= r.makespan + 1e-9
    assert a.makespan == pytest.approx(b.makespan, abs=1e-6)


def test_node_limit_makes_the_search_deterministic():
    """With node_limit the branch and bound stops on its node budget, not on time: repeated runs agree."""
    rng = random.Random(7)
    timing = KittingTiming()
    subtasks = make_subtasks([rng.choice(DRAW_ORDER) for _ in range(20)], timing)
    spots = list(range(1, 21))
    alloc = {i: ROBOT if rng.random() < 0.6 else HUMAN for i in spots}
    nodes = build_tau_new(spots, alloc, subtasks, timing, needs_assign={i: alloc[i] == HUMAN for i in spots})
    p = ScheduleParams(time_limit_s=30.0, node_limit=3, milp_fallback=False)
    runs = [solve_schedule(nodes, params=p) for _ in range(2)]
    assert runs[0].sequences == runs[1].sequences and runs[0].proven_optimal == runs[1].proven_optimal
    check_schedule(nodes, runs[0].entries, True)


def random_nodes_in_progress(rng, n_spots):
    """Like random_nodes, but a member may be mid-way through a subtask that has no predecessor."""
    nodes = random_nodes(rng, n_spots)
    busy = {}
    for m in (HUMAN, ROBOT):
        free = [i for i, nd in enumerate(nodes) if nd.member == m and not nd.preds]
        if free and rng.random() < 0.5:
            busy[m] = rng.choice(free)
    return tuple(
        ScheduledTask(nd.kind, nd.subtask, nd.member, round(nd.duration * rng.uniform(0.1, 1.0), 2), nd.preds, True)
        if busy.get(nd.member) == i else nd
        for i, nd in enumerate(nodes)
    )


@pytest.mark.parametrize("seed", range(30))
def test_reversed_search_matches_brute_force(seed):
    """The time-reversed problem (one per V node forced first, eqs. 21-22) has the brute-force optimum as its best
    value, and its schedules map back to forward schedules of the same makespan."""
    from planner.kitting.bnb import branch_and_bound
    from planner.kitting.instance import Instance, reversed_instance

    rng = random.Random(5000 + seed)
    nodes = random_nodes_in_progress(rng, rng.randint(2, 5))
    if sum(nd.member == ROBOT for nd in nodes) > 6 or sum(nd.member == HUMAN for nd in nodes) > 6:
        pytest.skip("too big for brute force")
    must = rng.random() < 0.7
    inst = Instance(nodes, must)
    best = float("inf")
    for v in inst.V or [None]:
        ri = reversed_instance(inst, v)
        res = branch_and_bound(ri.d, ri.member, [sorted(p) for p in ri.preds], ri.topo, ri.tail, (),
                               sum(ri.d) + 1.0, root_lb=ri.lb)
        assert res.proven and res.seqs is not None
        assert ri.lb <= res.value + 1e-9
        fwd = [list(reversed(res.seqs[0])), list(reversed(res.seqs[1]))]
        ev = inst.evaluate(fwd)
        assert ev is not None and ev[0] <= res.value + 1e-6  # the forward semi-active schedule is no longer
        best = min(best, ev[0])
    assert best == pytest.approx(brute_force_in_progress(nodes, must), abs=1e-6)


def brute_force_in_progress(nodes, robot_must_start):
    """brute_force, with a subtask in progress started now on its member (only zero-time nodes before it) and the
    robot's V rule only when idle."""
    mem = {m: [i for i, nd in enumerate(nodes) if nd.member == m] for m in (HUMAN, ROBOT)}
    prog = {nd.member: i for i, nd in enumerate(nodes) if nd.in_progress}
    v = v_set(nodes, mem) if ROBOT not in prog else []
    best = float("inf")
    for ph in itertools.permutations(mem[HUMAN]):
        for pr in itertools.permutations(mem[ROBOT]):
            st = semi_active(nodes, {HUMAN: ph, ROBOT: pr})
            if st is None or any(st[i] > 1e-9 for i in prog.values()):
                continue
            if robot_must_start and v and min(st[i] for i in v) > 1e-9:
                continue
            best = min(best, max(st[i] + nodes[i].duration for i in st))
    return best


@pytest.mark.parametrize("seed", range(20))
@pytest.mark.parametrize("reverse_share", [0.0, 1.0])
def test_exact_search_from_a_poor_incumbent_matches_brute_force(seed, reverse_share):
    """The search of solve_schedule (reverse only, or forward only) proves the brute-force optimum from a poor
    incumbent, with subtasks in progress."""
    from planner.kitting.instance import Instance
    from planner.kitting.scheduling import exact_search

    rng = random.Random(7000 + seed)
    nodes = random_nodes_in_progress(rng, rng.randint(2, 5))
    if sum(nd.member == ROBOT for nd in nodes) > 6 or sum(nd.member == HUMAN for nd in nodes) > 6:
        pytest.skip("too big for brute force")
    must = rng.random() < 0.7
    inst = Instance(nodes, must)
    # a poor but feasible incumbent: the in-progress/V node first, then topological order
    seqs = [[i for i in inst.topo if inst.member[i] == m] for m in (0, 1)]
    if inst.V:
        seqs[1].remove(inst.V[0])
        seqs[1].insert(0, inst.V[0])
    ev = inst.evaluate(seqs)
    assert ev is not None
    params = ScheduleParams(bnb_reverse_share=reverse_share)
    import time as _time
    val, out, proven = exact_search(inst, ev[0], seqs, params, None, _time.perf_counter() + 30.0)
    assert proven
    assert inst.evaluate(out)[0] == pytest.approx(val)
    assert val == pytest.approx(brute_force_in_progress(nodes, must), abs=1e-6)
    assert brute_force_in_progress(nodes, must) <= ev[0] + 1e-9


@pytest.mark.parametrize("seed", range(6))
def test_reverse_and_forward_search_agree_on_kitting_sized_steps(seed):
    rng = random.Random(900 + seed)
    nodes = random_nodes_in_progress(rng, rng.randint(10, 16))
    a = solve_schedule(nodes, params=ScheduleParams(time_limit_s=20.0, bnb_reverse_share=0.0, milp_fallback=False))
    b = solve_schedule(nodes, params=ScheduleParams(time_limit_s=20.0, bnb_reverse_share=1.0, milp_fallback=False))
    for r in (a, b):
        assert r.proven_optimal
        assert check_schedule(nodes, r.entries, True) == pytest.approx(r.makespan)
    assert a.makespan == pytest.approx(b.makespan, abs=1e-6)


def test_the_schedule_names_the_method_that_produced_it():
    """With a node budget (lockstep) the MILP never runs: the branch and bound decides (or the list schedule at
    the lower bound); with the search off the HiGHS MILP does."""
    from planner.kitting.scheduling import METHOD_BNB, METHOD_BOUND, METHOD_MILP_ONLY

    rng = random.Random(301)
    nodes = random_nodes(rng, 10)
    budget = solve_schedule(nodes, params=ScheduleParams(time_limit_s=30.0, node_limit=1))
    assert budget.method in (METHOD_BNB, METHOD_BOUND) and budget.milp_s == 0.0
    milp = solve_schedule(nodes, params=ScheduleParams(time_limit_s=5.0, use_bnb=False))
    assert milp.method == (METHOD_BOUND if milp.status.value == "bound" else METHOD_MILP_ONLY)
