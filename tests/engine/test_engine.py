"""Tests of the scheduling engine (planner/engine)."""
from __future__ import annotations

import json
import random
from pathlib import Path

import pytest

from planner.engine import (Dispatcher, ProblemError, check, parse_fjs, problem_from_dict, read_problem,
                            reschedule, select_schedules, solve, with_authority, with_preference_setting)
from planner.engine.authority import utilization
from planner.engine.generate import fetchbuild_instance

ROOT = Path(__file__).resolve().parents[2]
FB = ROOT / "deploy" / "problems" / "fetchbuild.json"
FJSP = ROOT / "deploy" / "problems" / "fjsp"


def small_problem(seed: int) -> dict:
    rng = random.Random(seed)
    members = ["a", "b", "c"][: rng.choice([2, 3])]
    subs = []
    n = rng.randint(5, 7)
    for i in range(n):
        dur = {}
        for m in members:
            if rng.random() < 0.75 or not dur:
                dur[m] = rng.randint(2, 9)
        subs.append({"id": f"t{i}", "duration": dur, "resource": rng.choice([None, "r1", "r2"])})
    prec, wins = [], []
    for i in range(1, n):
        if rng.random() < 0.4:
            j = rng.randrange(i)
            prec.append({"before": f"t{j}", "after": f"t{i}", "min_lag": rng.choice([0, 0, 1, 3])})
            if rng.random() < 0.5:
                wins.append({"from_start": f"t{j}", "to_finish": f"t{i}", "max": 40})
    return {"members": members, "subtasks": subs, "precedence": prec, "windows": wins, "deadlines": []}


def assert_valid(problem, sched):
    assert sched.makespan is not None, sched.message
    errs = check(problem, sched.assignments, sched.makespan)
    assert not errs, errs
    assert sched.lower_bound <= (sched.makespan if problem.preferences is None else sched.objective) + 1e-6


@pytest.mark.parametrize("seed", range(8))
def test_small_instances_match_cpsat_optimum(seed):
    cp_model = pytest.importorskip("ortools.sat.python.cp_model")  # noqa: F841
    from deploy.bench.scheduler import cpsat_solve
    p = problem_from_dict(small_problem(seed))
    ref = cpsat_solve(p, 10.0, workers=1)
    assert ref["status"] == "optimal"
    s = solve(p, time_limit=1.5)
    assert_valid(p, s)
    assert s.makespan == pytest.approx(ref["makespan"])


def test_fetchbuild_problem_file():
    p = read_problem(FB)
    assert len(p.subtasks) == 16 and p.members == ["subject", "robot", "assistant"]
    assert all("build" not in t.id or "robot" not in t.durations for t in p.subtasks)  # robot only fetches
    s = solve(p, time_limit=2.0)
    assert_valid(p, s)
    by = {a.subtask: a for a in s.assignments}
    for k in range(1, 9):  # eq. 9: build within 10 minutes of the start of the fetch
        assert by[f"build{k}"].finish - by[f"fetch{k}"].start <= 600 + 1e-6
        assert by[f"build{k}"].start >= by[f"fetch{k}"].finish - 1e-6
    assert by["fetch4"].start >= by["build3"].finish - 1e-6  # eq. 11
    for st in ("station1", "station2"):  # eq. 10
        iv = sorted((by[t.id].start, by[t.id].finish) for t in p.subtasks if t.resource == st)
        assert all(b[0] >= a[1] - 1e-6 for a, b in zip(iv, iv[1:]))
    assert s.makespan <= 880  # CP-SAT proves 825 optimal; see the report for the gap


def test_random_class_instance_feasible_and_checked():
    p = fetchbuild_instance(4, 30, seed=3)
    s = solve(p, time_limit=1.0)
    assert_valid(p, s)


def test_deadlines_respected_and_infeasible_deadline_named():
    d = small_problem(1)
    d["deadlines"] = [{"subtask": "t2", "finish_by": 30}]
    p = problem_from_dict(d)
    s = solve(p, time_limit=0.5)
    assert_valid(p, s)
    d["deadlines"] = [{"subtask": "t2", "finish_by": 1}]
    with pytest.raises(ProblemError) as e:
        problem_from_dict(d)
    assert "deadlines[0]" in str(e.value) and "t2" in str(e.value)


@pytest.mark.parametrize("mutate,expect", [
    (lambda d: d["subtasks"][0]["duration"].update({"zed": 3}), "t0"),
    (lambda d: d["subtasks"].append(dict(d["subtasks"][0])), "t0"),
    (lambda d: d["subtasks"][1].update(duration={"a": [5, 2]}), "t1"),
    (lambda d: d["subtasks"][1].update(duration={}), "t1"),
    (lambda d: d["precedence"].append({"before": "t0", "after": "nope"}), "precedence"),
    (lambda d: d["windows"].append({"from_start": "t0", "to_finish": "t0", "max": 0.5}), "windows"),
    (lambda d: d["precedence"].extend([{"before": "t3", "after": "t4"}, {"before": "t4", "after": "t3"}]), "t3"),
    (lambda d: d.pop("members"), "members"),
])
def test_malformed_problem_names_fault(mutate, expect):
    d = small_problem(2)
    d["precedence"] = []
    d["windows"] = []
    mutate(d)
    with pytest.raises(ProblemError) as e:
        problem_from_dict(d)
    assert expect in str(e.value)


def test_contradictory_window_is_infeasible_and_named():
    d = {"members": ["a"], "subtasks": [{"id": "x", "duration": {"a": 5}}, {"id": "y", "duration": {"a": 5}}],
         "precedence": [{"before": "x", "after": "y", "min_lag": 10}],
         "windows": [{"from_start": "x", "to_finish": "y", "max": 12}]}
    with pytest.raises(ProblemError) as e:
        problem_from_dict(d)
    assert "windows[0]" in str(e.value) or "precedence[0]" in str(e.value)


def test_fjs_reader_mk01():
    p = read_problem(FJSP / "Mk01.fjs")
    assert len(p.members) == 6 and len(p.subtasks) == 55
    assert len(p.precedence) == 55 - 10
    assert p.subtasks[0].id == "j1o1" and set(p.subtasks[0].durations) == {"m1", "m3"}
    s = solve(p, time_limit=2.0)
    assert_valid(p, s)
    assert 36 <= s.makespan <= 44  # best known 40


def test_fjs_malformed():
    with pytest.raises(ProblemError):
        parse_fjs("2 2\n1 1 3 5\n")


def test_authority_modes():
    p = read_problem(FB)
    manual = {t.id: ("robot" if t.kind == "fetch" and int(t.id[-1]) % 2 else
                     "subject" if int(t.id[-1]) <= 4 else "assistant") for t in p.subtasks}
    pm = with_authority(p, "manual", "subject", manual)
    s = solve(pm, time_limit=0.5)
    assert_valid(pm, s)
    assert {a.subtask: a.member for a in s.assignments} == manual
    picks = ["build1", "build2", "fetch3"]
    ps = with_authority(p, "semi", "subject", picks)
    s = solve(ps, time_limit=0.5)
    assert_valid(ps, s)
    assert sorted(a.subtask for a in s.assignments if a.member == "subject") == sorted(picks)
    pa = with_authority(p, "autonomous")
    s2 = solve(pa, time_limit=0.5)
    assert_valid(pa, s2)
    with pytest.raises(ProblemError):
        with_authority(p, "manual", "subject", {"build1": "robot"})  # robot cannot build


@pytest.mark.parametrize("setting", ["positive", "neutral", "negative", "high", "low"])
def test_preference_constraints(setting):
    p = read_problem(FB)
    builds = [t.id for t in p.subtasks if t.kind == "build"]
    pp = with_preference_setting(p, "subject", builds, setting)
    s = solve(pp, time_limit=2.0)
    assert_valid(pp, s)  # the checker verifies eqs. 16-17
    mine = [a.subtask for a in s.assignments if a.member == "subject"]
    npref = sum(1 for t in mine if t in builds)
    if setting == "positive":
        assert len(mine) - npref <= 1
    if setting == "negative":
        assert npref <= 1
    if setting == "high":
        assert len(mine) == npref
    if setting == "low":
        assert npref == 0


def test_preference_objective_and_utilization():
    p = read_problem(FB)
    fetches = [t.id for t in p.subtasks if t.kind == "fetch"]
    base = solve(p, time_limit=0.5)
    n0 = sum(1 for a in base.assignments if a.member == "subject" and a.subtask in fetches)
    pp = with_preference_setting(p, "subject", fetches, "neutral")
    from planner.engine import Preferences
    import msgspec
    pp = msgspec.structs.replace(p, preferences=Preferences("subject", fetches, alpha=0.005))  # eq. 15
    s = solve(pp, time_limit=0.5)
    assert_valid(pp, s)
    n1 = sum(1 for a in s.assignments if a.member == "subject" and a.subtask in fetches)
    assert n1 >= n0 and n1 >= 4
    pu = msgspec.structs.replace(p, preferences=Preferences("subject", [], utilization_target=200.0, utilization_weight=5.0))  # eqs. 18-19
    s = solve(pu, time_limit=0.5)
    assert_valid(pu, s)
    assert abs(utilization(pu, s, "subject") - 200.0) <= 120.0


def test_schedule_selection_eq20():
    cands = [[(100, 0, 0), (90, 0, 0)], [(95, 0, 0), (120, 0, 0)], [(91, 0, 0), (200, 0, 0)]]
    idx, z = select_schedules(cands)
    assert idx == [1, 0, 0] and z == pytest.approx((95 - 90) + 95)


def test_flexible_schedule_and_rescheduling():
    p = read_problem(FB)
    s = solve(p, time_limit=0.5)
    for a in s.assignments:
        assert a.earliest_start <= a.start + 1e-6 <= a.latest_start + 2e-6
        assert a.min_duration <= a.finish - a.start <= a.max_duration
    disp = Dispatcher(p, s)
    first = s.assignments[0]
    assert disp.record(first.subtask, "start", first.start)
    # finishing within [lb, ub] keeps the schedule; running far past ub does not
    assert disp.record(first.subtask, "finish", first.start + first.min_duration)
    disp2 = Dispatcher(p, s)
    disp2.record(first.subtask, "start", first.start)
    assert not disp2.record(first.subtask, "finish", first.start + first.max_duration + 40)
    started = {first.subtask: (first.member, first.start)}
    finished = {first.subtask: first.start + first.max_duration + 40}
    s2 = reschedule(p, started, finished, now=finished[first.subtask], time_limit=0.5)
    assert s2.makespan is not None and s2.makespan > s.makespan
    done = {a.subtask: a for a in s2.assignments}
    assert done[first.subtask].member == first.member and done[first.subtask].start == pytest.approx(first.start)


def test_cli_solve(tmp_path):
    from click.testing import CliRunner
    from deploy.solve_command import solve as cmd
    out, png = tmp_path / "s.json", tmp_path / "g.png"
    r = CliRunner().invoke(cmd, [str(FB), "--time-limit", "0.5", "--out", str(out), "--gantt", str(png)])
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    for key in ("makespan", "lower_bound", "solve_seconds", "status", "assignments"):
        assert key in doc
    assert {"subtask", "member", "start", "finish"} <= set(doc["assignments"][0])
    assert png.stat().st_size > 1000
    bad = json.loads(FB.read_text())
    bad["subtasks"][3]["duration"] = {"robot": 10}  # build2 by the robot: fine; now make a bad member
    bad["subtasks"][5]["duration"] = {"ghost": 10}
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(bad))
    r = CliRunner().invoke(cmd, [str(f)])
    assert r.exit_code != 0 and "build3" in r.output and "ghost" in r.output


@pytest.mark.slow
def test_brandimarte_mk01_reaches_best_known():
    p = read_problem(FJSP / "Mk01.fjs")
    s = solve(p, time_limit=10.0)
    assert_valid(p, s)
    assert s.makespan <= 41


@pytest.mark.parametrize("seed", range(4))
def test_exact_branch_and_bound_proves_small_instances(seed):
    from planner.engine.exact_sequence import branch_and_bound
    from planner.engine.model import compile_problem
    import time as _t
    p = problem_from_dict(small_problem(seed))
    cp = compile_problem(p)
    r = branch_and_bound(cp, _t.perf_counter() + 5.0)
    a, seqs, z, proven = r.assign, r.seqs, r.makespan, r.proven
    assert proven and a is not None
    s = solve(p, time_limit=1.5)
    assert_valid(p, s)
    assert s.makespan == pytest.approx(z)
    assert s.status == "optimal" and s.lower_bound == pytest.approx(s.makespan)


def test_sequencer_feasible_at_tercio_scale():
    """10 members x 500 subtasks (windows, stations): the sequencer's pending-window test finds a schedule."""
    from planner.engine.model import compile_problem
    from planner.engine.sequencer import sequence
    p = fetchbuild_instance(10, 500, 0)
    cp = compile_problem(p)
    rng = random.Random(0)
    load = [0.0] * cp.m
    assign = []
    for i in range(cp.n):  # balanced greedy allocation
        a = min(cp.cap[i], key=lambda k: load[k] + cp.dur[i][k])
        assign.append(a)
        load[a] += cp.dur[i][a]
    ev, seqs = sequence(cp, assign)
    assert ev is not None and ev.ok
    del rng


@pytest.mark.parametrize("seed", range(12))
def test_allocation_branch_and_bound_matches_cpsat(seed):
    """The allocation-first exact search (per-allocation one-machine and start-conflict bounds,
    iterative deepening) against CP-SAT on small random instances of the class."""
    pytest.importorskip("ortools.sat.python.cp_model")
    import time as _t
    from deploy.bench.scheduler import cpsat_solve
    from planner.engine.exact_allocation import allocation_branch_and_bound
    from planner.engine.improve import make_solution
    from planner.engine.model import compile_problem
    from planner.engine.tercio import build_schedule
    if seed < 6:
        p = problem_from_dict(small_problem(100 + seed))
    else:
        p = fetchbuild_instance(2 + seed % 2, 8 + 2 * (seed % 2), seed=seed,
                                window_factor=1.2 if seed % 2 else 3.0, link_prob=0.3)
    ref = cpsat_solve(p, 10.0, workers=1)
    cp = compile_problem(p)
    r = allocation_branch_and_bound(cp, _t.perf_counter() + 20.0)
    a, seqs, z, proven = r.assign, r.seqs, r.makespan, r.proven
    assert proven
    if ref["makespan"] is None:
        assert a is None
        return
    assert z == pytest.approx(ref["makespan"])
    sch = build_schedule(cp, make_solution(cp, a, seqs), z, 0.0, 0)
    assert not check(p, sch.assignments, sch.makespan)


def test_fetchbuild_allocation_search_proves_825():
    """CP-SAT proves 825 for the fetch/build problem of the papers; the allocation search proves it
    too (start conflicts at the two stations are what lift the bound from 805)."""
    import time as _t
    from planner.engine.exact_allocation import allocation_branch_and_bound
    from planner.engine.model import compile_problem
    cp = compile_problem(read_problem(FB))
    r = allocation_branch_and_bound(cp, _t.perf_counter() + 60.0, incumbent=835.0)
    a, seqs, z, proven = r.assign, r.seqs, r.makespan, r.proven
    assert proven and z == pytest.approx(825.0)


def test_fetchbuild_solved_optimal_825():
    """tercio.solve proves the fetch/build problem of the papers optimal: makespan 825, lower bound
    825 (CP-SAT's optimum), and the schedule passes the independent checker."""
    p = read_problem(FB)
    s = solve(p, time_limit=2.0)
    assert_valid(p, s)
    assert s.status == "optimal"
    assert s.makespan == pytest.approx(825.0) and s.lower_bound == pytest.approx(825.0)


def noisy_problem(seed: int) -> dict:
    """small_problem with non-integral durations (odd seeds), some release times (seeds divisible
    by 3) and some deadlines (seeds 1 mod 4)."""
    rng = random.Random(seed)
    d = small_problem(500 + seed)
    if seed % 2:
        for t in d["subtasks"]:
            t["duration"] = {m: round(v * rng.uniform(0.6, 1.4), 3) for m, v in t["duration"].items()}
    if seed % 3 == 0:
        for t in d["subtasks"]:
            if rng.random() < 0.3:
                t["release"] = rng.randint(0, 6)
    if seed % 4 == 1:
        total = sum(min(t["duration"].values()) for t in d["subtasks"])
        d["deadlines"] = [{"subtask": t["id"], "finish_by": rng.uniform(0.4, 1.0) * total}
                          for t in d["subtasks"] if rng.random() < 0.3]
    return d


@pytest.mark.parametrize("seed", [35, 241, 267, 293, 1, 3, 5, 9, 21, 23])
def test_allocation_search_matches_joint_search_without_integral_data(seed):
    """The allocation-first search against the joint exact search (branch_and_bound over
    allocation and orders together) with non-integral durations, release times and deadlines; the
    seeds include instances where a bound once cut off the optimum (an offload bound taken as a
    threshold, start-conflict candidates missing the one-machine bound) and an infeasible one."""
    import time as _t
    from planner.engine.exact_allocation import allocation_branch_and_bound
    from planner.engine.exact_sequence import branch_and_bound
    from planner.engine.improve import make_solution
    from planner.engine.model import compile_problem
    from planner.engine.tercio import build_schedule
    p = problem_from_dict(noisy_problem(seed))
    cp = compile_problem(p)
    r0 = branch_and_bound(cp, _t.perf_counter() + 20.0, integral=False)
    a0, z0, pr0 = r0.assign, r0.makespan, r0.proven
    r = allocation_branch_and_bound(cp, _t.perf_counter() + 20.0, integral=False)
    a, seqs, z, proven = r.assign, r.seqs, r.makespan, r.proven
    assert pr0 and proven
    assert (z is None) == (z0 is None)
    if z is not None:
        assert z == pytest.approx(z0, abs=1e-6)
        sch = build_schedule(cp, make_solution(cp, a, seqs), z, 0.0, 0)
        assert not check(p, sch.assignments, sch.makespan)


def _tabu_moves_are_checked(p, seed):
    import time as _t
    from planner.engine.graph import evaluate
    from planner.engine.critical_tabu import (INSERT, JOINT, REORDER, SWAP, _mg_moves, apply_mg_move, critical_tabu,
                                              network_times)
    from planner.engine.improve import make_solution
    from planner.engine.model import compile_problem
    from planner.engine.sequencer import sequence
    from planner.engine.tercio import build_schedule, greedy_allocations
    cp = compile_problem(p)
    rng = random.Random(seed)
    for assign in greedy_allocations(cp, rng, 20):
        ev, seqs = sequence(cp, assign)
        if ev is not None:
            break
    sol = make_solution(cp, assign, seqs)
    T = network_times(cp, assign, seqs)
    assert T.cmax == pytest.approx(sol.obj)
    moves = _mg_moves(cp, assign, seqs, T, rng)[:400]
    assert moves
    kinds = set()
    names = {INSERT: "member", REORDER: "resource", JOINT: "joint", SWAP: "swap"}
    for est, _tb, kind, v, k, pos, x in moves:
        a2, s2 = apply_mg_move(cp, seqs, assign, kind, v, k, pos, x)
        kinds.add(names[kind])
        assert s2[k][pos] == v
        if kind == SWAP:
            assert (a2[v], a2[x]) == (assign[x], assign[v])
        elif kind != REORDER:
            assert a2[v] == k
        assert kind != JOINT or s2[cp.res[v]][x] == v
        assert sorted(y for s in s2[:cp.m] for y in s) == list(range(cp.n))
        T2 = network_times(cp, a2, s2)
        ev2 = evaluate(cp, a2, s2)
        assert (T2 is None) == (not ev2.ok)
        if T2 is not None:
            assert T2.cmax == pytest.approx(ev2.makespan)
    best = critical_tabu(cp, sol, _t.perf_counter() + 1.0, rng=rng, max_iters=300)
    assert best.obj < sol.obj
    sch = build_schedule(cp, best, 0.0, 0.0, 0)
    assert not check(p, sch.assignments, sch.makespan)
    return kinds


@pytest.mark.parametrize("name,seed", [("Mk01", 0), ("Mk04", 1), ("Mk06", 2)])
def test_disjunctive_tabu_moves_are_checked(name, seed):
    """The flexible job-shop case of the tabu search (M&G insertion neighbourhood with reassignment
    of critical subtasks, times on the DAG): every move keeps the orders acyclic, its DAG times
    agree with graph.evaluate, and the result improves the start and passes the checker."""
    from planner.engine.model import compile_problem
    p = read_problem(FJSP / f"{name}.fjs")
    cp = compile_problem(p)
    assert not (cp.resources or cp.has_windows or cp.has_deadlines)  # the pure disjunctive case
    assert "member" in _tabu_moves_are_checked(p, seed) <= {"member", "swap"}


@pytest.mark.parametrize("seed", [0, 1])
def test_station_tabu_moves_are_checked(seed):
    """With stations and windows the same search also moves critical fetches within their station's
    order, and to another member and station position at once (joint moves); times on the full
    temporal network agree with graph.evaluate, and the result improves
    the start and passes the checker (windows and station orders included)."""
    p = fetchbuild_instance(5, 50, seed)
    assert {"member", "resource", "joint"} <= _tabu_moves_are_checked(p, seed)


def test_the_portfolio_takes_a_better_schedule_from_another_process(monkeypatch):
    """With two workers, a better schedule found by the forked worker wins over this process's own
    result (here made to return its start unchanged), is re-checked, and no process is left."""
    import multiprocessing as mp
    import os
    import time as _t
    from planner.engine import portfolio
    from planner.engine.critical_tabu import critical_tabu
    from planner.engine.improve import make_solution
    from planner.engine.model import compile_problem
    from planner.engine.sequencer import sequence
    from planner.engine.tercio import build_schedule, greedy_allocations
    if "fork" not in mp.get_all_start_methods():
        pytest.skip("no fork on this platform: one worker only")
    p = fetchbuild_instance(5, 50, 1)
    cp = compile_problem(p)
    assign = next(a for a in greedy_allocations(cp, random.Random(0), 20) if sequence(cp, a)[0] is not None)
    start = make_solution(cp, assign, sequence(cp, assign)[1])
    here = os.getpid()
    monkeypatch.setattr(portfolio, "critical_tabu",
                        lambda cp, sol, deadline, lower_bound, rng, **kw: sol if os.getpid() == here
                        else critical_tabu(cp, sol, deadline, lower_bound=lower_bound, rng=rng, **kw))
    best = portfolio.portfolio_tabu(cp, start, _t.perf_counter() + 0.4, 0.0, random.Random(0), workers=2)
    assert best.obj < start.obj
    sch = build_schedule(cp, best, 0.0, 0.0, 0)
    assert not check(p, sch.assignments, sch.makespan)
    assert mp.active_children() == []


def test_solve_with_two_workers_returns_a_checked_schedule_and_leaves_no_process():
    import multiprocessing as mp
    p = fetchbuild_instance(5, 50, 2)
    s = solve(p, time_limit=0.5, workers=2)
    assert s.status in ("feasible", "optimal") and not check(p, s.assignments, s.makespan)
    assert s.makespan >= s.lower_bound
    assert mp.active_children() == []


# --- the max-workload objective (003 eq. 12), the allocation models, the method -----------------------------
def _max_workload(p):
    import msgspec
    return msgspec.structs.replace(p, objective="max_workload")


def test_tercio_workload_sequences_25_allocations_in_eq12_order_and_keeps_the_least_makespan():
    """003 IV.E as run: the allocation MILP under eq. 12 gives the allocations best first and Tercio sequences
    25 of them, past the optimal workload too; the least makespan is kept. On the papers' problem it is no longer
    than the strict objective's (which stops at the optimal workload), not below the makespan optimum (825 s), and
    its workload is no less than eq. 12's optimum (775 s); its method says it ran 25 and is not called optimal."""
    import msgspec
    strict = solve(_max_workload(read_problem(FB)), time_limit=60.0, search_iterations=2000)
    p = msgspec.structs.replace(read_problem(FB), objective="tercio_workload")
    s = solve(p, time_limit=60.0, search_iterations=2000)
    assert s.makespan is not None and not check(p, s.assignments, s.makespan)
    assert s.objective_name == "tercio_workload" and s.status == "feasible" and s.iterations == 25
    assert "25 schedulable allocation(s)" in s.method and "least makespan kept" in s.method
    assert 825.0 - 1e-6 <= s.makespan <= strict.makespan + 1e-6
    assert s.max_workload >= 775.0 - 1e-6


def test_fetchbuild_max_workload_proven_and_matches_cpsat():
    """003 eq. 12 on the papers' problem: the engine proves the least largest workload (775 s) and the
    schedule passes the checker; CP-SAT, minimising the largest workload under the same constraints,
    finds the same optimum."""
    p = _max_workload(read_problem(FB))
    s = solve(p, time_limit=5.0)
    assert s.makespan is not None and not check(p, s.assignments, s.makespan)
    assert s.objective_name == "max_workload" and s.status == "optimal"
    assert s.max_workload == pytest.approx(775.0) == pytest.approx(s.lower_bound) == pytest.approx(s.objective)
    assert max(s.workloads.values()) == pytest.approx(s.max_workload)
    assert "003 eq. 12" in s.method
    cp_model = pytest.importorskip("ortools.sat.python.cp_model")
    m = cp_model.CpModel()
    H = 4000
    S, E, X = {}, {}, {}
    per_member = {a: [] for a in p.members}
    per_res = {}
    for t in p.subtasks:
        S[t.id], E[t.id] = m.NewIntVar(0, H, ""), m.NewIntVar(0, H, "")
        lits = []
        for a, d in t.durations.items():
            X[t.id, a] = x = m.NewBoolVar("")
            per_member[a].append(m.NewOptionalIntervalVar(S[t.id], round(d.expected), E[t.id], x, ""))
            lits.append(x)
        m.AddExactlyOne(lits)
        if t.resource:
            per_res.setdefault(t.resource, []).append(m.NewIntervalVar(S[t.id], m.NewIntVar(0, H, ""), E[t.id], ""))
    for ivs in list(per_member.values()) + list(per_res.values()):
        m.AddNoOverlap(ivs)
    for e in p.precedence:
        m.Add(S[e.after] >= E[e.before] + round(e.min_lag))
    for w in p.windows:
        m.Add(E[w.to_finish] - S[w.from_start] <= int(w.max))
    W = m.NewIntVar(0, H, "W")
    for a in p.members:
        m.Add(W >= sum(round(t.durations[a].expected) * X[t.id, a] for t in p.subtasks if a in t.durations))
    m.Minimize(W)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = 60.0
    solver.parameters.num_workers = 2
    assert solver.Solve(m) == cp_model.OPTIMAL
    assert solver.ObjectiveValue() == pytest.approx(s.max_workload)


@pytest.mark.parametrize("seed", [1, 5, 9, 13])
def test_max_workload_matches_brute_force(seed):
    """On small instances (deadlines included) the engine's max-workload optimum equals the least
    largest workload over every allocation that has a schedule (found by enumeration, each allocation
    tested by the exact sequence search), and the engine says it is proven."""
    import itertools
    import time as _t
    from planner.engine.exact_sequence import branch_and_bound
    from planner.engine.model import compile_problem
    from planner.engine.workload import fixed_allocation, workload_value
    p = _max_workload(problem_from_dict(noisy_problem(seed)))
    cp = compile_problem(p)
    allocs = sorted(itertools.product(*cp.cap), key=lambda a: workload_value(cp, list(a)))
    best = None
    for a in allocs:
        if best is not None and workload_value(cp, list(a)) > best + 1e-9:
            break
        r = branch_and_bound(fixed_allocation(cp, list(a)), _t.perf_counter() + 10.0, integral=False)
        assert r.proven
        if r.assign is not None:
            best = workload_value(cp, list(a))
    s = solve(p, time_limit=5.0)
    if best is None:
        assert s.makespan is None
        return
    assert s.makespan is not None and not check(p, s.assignments, s.makespan)
    assert s.status == "optimal"
    assert s.max_workload == pytest.approx(best, abs=1e-3)  # the MILP's tie-break on total work: 1e-4 at most


def test_objective_field_read_and_checked():
    d = json.loads(FB.read_text())
    assert problem_from_dict(d).objective == "makespan"
    d["objective"] = "max_workload"
    assert problem_from_dict(d).objective == "max_workload"
    d["objective"] = "tardiness"
    with pytest.raises(ProblemError) as e:
        problem_from_dict(d)
    assert e.value.where == "objective" and "max_workload" in str(e.value)


def test_allocation_models_and_method_named():
    """001 eq. 14 as printed (min-max workload) is an allocation model of its own; the default is the
    makespan relaxation, named for what it is; the result says which method produced the schedule."""
    from planner.engine.allocation import AllocationMILP
    from planner.engine.model import compile_problem
    p = read_problem(FB)
    cp = compile_problem(p)
    eq14 = AllocationMILP(cp, model="workload", temporal=False)
    a = eq14.solve(time_limit=10.0, gap=0.0)
    loads = [sum(cp.dur[i][x] for i, x in enumerate(a) if x == k) for k in range(cp.m)]
    assert max(loads) == pytest.approx(775.0)  # the printed eq. 14's optimum: 775 (the temporal rows do not bind)
    relax = AllocationMILP(cp)
    relax.solve(time_limit=10.0)
    assert relax.lower_bound() > eq14.lower_bound()  # the relaxation bounds the makespan more tightly
    s = solve(p, time_limit=2.0, allocation="eq14")
    assert_valid(p, s)
    assert "eq. 14 as printed" in s.method or "exact allocation" in s.method
    s = solve(p, time_limit=2.0)
    assert s.method.startswith("exact allocation-first branch and bound")
    with pytest.raises(ValueError):
        solve(p, allocation="milp")


def test_cli_solve_max_workload(tmp_path):
    from click.testing import CliRunner
    from deploy.solve_command import solve as solve_cmd
    d = json.loads(FB.read_text())
    d["objective"] = "max_workload"
    path = tmp_path / "fb.json"
    path.write_text(json.dumps(d))
    out = tmp_path / "s.json"
    r = CliRunner().invoke(solve_cmd, [str(path), "--time-limit", "3", "--out", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    assert doc["objective_name"] == "max_workload" and doc["max_workload"] == pytest.approx(775.0)
    assert doc["method"]
    assert "max workload 775" in r.output


# --- the compiled kernels, the job shop, deterministic budgets ------------------------------------------------
def _tabu_result(name: str, iters: int):
    import time as _t
    from planner.engine.critical_tabu import critical_tabu
    from planner.engine.improve import make_solution
    from planner.engine.model import compile_problem
    from planner.engine.sequencer import sequence
    from planner.engine.tercio import greedy_allocations
    if name == "late":  # soft deadlines: the repair of a schedule that misses them
        from planner.engine.critical_tabu import repair_deadlines
        cp, assign, seqs = _late_start()
        from planner.engine.graph import evaluate
        got = repair_deadlines(cp, assign, seqs, _t.perf_counter() + 600.0, rng=random.Random(3), max_iters=iters,
                               target=evaluate(cp._without_deadlines, assign, seqs).makespan)
        return (None, None, None) if got is None else (got.obj, got.assign, got.seqs)
    p = fetchbuild_instance(5, 50, 1) if name == "fb" else read_problem(ROOT / "deploy" / "problems" / "jsp" / "ft06.jsp")
    cp = compile_problem(p)
    for assign in greedy_allocations(cp, random.Random(0), 20):
        ev, seqs = sequence(cp, assign)
        if ev is not None:
            break
    best = critical_tabu(cp, make_solution(cp, assign, seqs), _t.perf_counter() + 600.0, rng=random.Random(3),
                         max_iters=iters)
    return best.obj, best.assign, best.seqs


def _late_start(members: int = 5, subtasks: int = 50, seed: int = 0):
    """A contrast instance and the best schedule of it without its deadlines, which misses some."""
    from planner.engine.generate import contrast_instance
    from planner.engine.model import compile_problem
    from planner.engine.relax_repair import relaxed
    cp = compile_problem(contrast_instance(members, subtasks, seed))
    free = relaxed(cp)
    s = solve(free.problem, time_limit=60.0, iterations=2, search_iterations=2000)
    assign = [free.members.index(a.member) for a in sorted(s.assignments, key=lambda a: free.ids.index(a.subtask))]
    seqs = [[free.ids.index(x) for x in s.orders.get(nm, [])] for nm in free.members + free.resources]
    return cp, assign, seqs


def test_soft_deadlines_repair_a_schedule_that_misses_them():
    """The soft-deadline search (kernels.search.retarget: lateness weighed in makespan units) from the best
    schedule without deadlines, which misses some, returns a schedule that meets every deadline
    (checked), no longer than the start's makespan plus the lateness it repaired; the search with hard
    deadlines cannot even start from it."""
    import time as _t
    from planner.engine.critical_tabu import network_times, repair_deadlines
    from planner.engine.graph import evaluate
    cp, assign, seqs = _late_start()
    before = evaluate(cp, assign, seqs)
    assert not before.ok and before.why.startswith("deadline")
    assert network_times(cp, assign, seqs) is None  # infeasible for the hard-deadline search
    free = evaluate(cp._without_deadlines, assign, seqs)
    late = max(free.start[i] + free.dur[i] - cp.deadline[i] for i in range(cp.n))
    got = repair_deadlines(cp, assign, seqs, _t.perf_counter() + 600.0, rng=random.Random(1), max_iters=20000,
                           target=free.makespan)
    assert got is not None
    asg = [type("A", (), {"subtask": cp.ids[i], "member": cp.members[got.assign[i]], "start": got.ev.start[i],
                          "finish": got.ev.start[i] + got.ev.dur[i]})() for i in range(cp.n)]
    assert check(cp.problem, asg, got.ev.makespan) == []
    assert all(got.ev.start[i] + got.ev.dur[i] <= cp.deadline[i] + 1e-9 for i in range(cp.n))
    assert got.ev.makespan <= free.makespan + late


def test_tight_deadlines_get_a_schedule_where_construction_fails():
    """contrast 10 x 500, seed 1: no construction of Tercio's loop meets its deadlines and windows (it
    returned no schedule at all before relax_repair.py); with a budget of iterations the engine returns
    a checked schedule, the same one twice."""
    from planner.engine.generate import contrast_instance
    p = contrast_instance(10, 500, 1)
    a = solve(p, time_limit=120.0, iterations=1, search_iterations=6000)
    assert_valid(p, a)
    assert "relaxation and repair" in a.method
    b = solve(p, time_limit=120.0, iterations=1, search_iterations=6000)
    assert [(x.subtask, x.member, x.start) for x in a.assignments] == [(x.subtask, x.member, x.start)
                                                                         for x in b.assignments]


def test_numba_and_plain_python_take_the_same_decisions():
    """The tabu search's kernels compiled by numba and run as plain Python (NUMBA_DISABLE_JIT=1, in a
    subprocess) give the same schedule after the same iterations."""
    import os
    import subprocess
    import sys
    from planner.engine import kernels
    if not kernels.HAVE_NUMBA:
        pytest.skip("numba not in use here: only the plain path runs")
    for name, iters in (("fb", 60), ("ft06", 200), ("late", 2000)):
        here = _tabu_result(name, iters)
        assert here[0] is not None
        code = ("import json; from tests.engine.test_engine import _tabu_result; "
                f"print(json.dumps(_tabu_result({name!r}, {iters})))")
        env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
        out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                             timeout=280, check=True)
        there = json.loads(out.stdout.strip().splitlines()[-1])
        assert there[0] == pytest.approx(here[0]) and there[1] == here[1] and there[2] == here[2]


def test_job_shop_reaches_the_known_optimum():
    """ft06 (Fisher & Thompson 6x6, optimum 55) read from the classical format: the tabu search with
    the critical-block moves reaches 55 within a budget of iterations; the schedule passes the checker."""
    p = read_problem(ROOT / "deploy" / "problems" / "jsp" / "ft06.jsp")
    assert len(p.subtasks) == 36 and all(len(t.durations) == 1 for t in p.subtasks)
    s = solve(p, time_limit=60.0, search_iterations=20000)
    assert_valid(p, s)
    assert s.makespan == pytest.approx(55.0)


def test_block_moves_are_generated_and_adjacent_swaps_keep_the_orders_acyclic():
    """The critical-block moves (N5 adjacent swaps at the ends of blocks) add candidates to the
    insertion neighbourhood on a job shop; every adjacent swap of two critical subtasks keeps the
    network acyclic (Nowicki & Smutnicki's property of N5)."""
    from planner.engine.critical_tabu import _mg_moves, apply_mg_move, network_times
    from planner.engine.model import compile_problem
    from planner.engine.sequencer import sequence
    p = read_problem(ROOT / "deploy" / "problems" / "jsp" / "ft10.jsp")
    cp = compile_problem(p)
    assign = [c[0] for c in cp.cap]
    _ev, seqs = sequence(cp, assign)
    T = network_times(cp, assign, seqs)
    key = lambda mv: mv[2:]  # noqa: E731
    plain = {key(mv) for mv in _mg_moves(cp, assign, seqs, T, random.Random(0), blocks=False)}
    extra = [mv for mv in _mg_moves(cp, assign, seqs, T, random.Random(0), blocks=True) if key(mv) not in plain]
    assert extra
    swaps = 0
    for _est, _tb, kind, v, k, pos, x in extra:
        idx = seqs[k].index(v)
        if abs(idx - pos) == 1:
            swaps += 1
            a2, s2 = apply_mg_move(cp, seqs, assign, kind, v, k, pos, x)
            assert network_times(cp, a2, s2) is not None
    assert swaps


def test_two_subtasks_adjacent_on_a_member_and_a_station_are_swapped_in_both():
    """The twin move: x and y share member m1 and the station, in that order on both; y's successor z
    (on m2) makes the schedule 70 s, and y first makes it 60 s. Moving y in either order alone makes a
    cycle and no other member may do them, so only a move in both orders at once (kernels.moves.gen_moves,
    block_moves) reaches 60; the tabu search from the bad order finds it."""
    from planner.engine.critical_tabu import critical_tabu
    from planner.engine.improve import make_solution
    from planner.engine.model import Duration, Precedence, Problem, Subtask, compile_problem
    d = lambda c: Duration(c, c, c)  # noqa: E731
    p = Problem(members=["m1", "m2"], subtasks=[Subtask("x", {"m1": d(10)}, "station"),
                                                Subtask("y", {"m1": d(10)}, "station"),
                                                Subtask("z", {"m2": d(50)})],
                precedence=[Precedence("y", "z", 0.0)], windows=[], deadlines=[], name="twin")
    cp = compile_problem(p)
    x, y, z = (cp.ids.index(t) for t in "xyz")
    seqs = [[x, y], [z], [x, y]]  # m1, m2, the station
    start = make_solution(cp, [0, 0, 1], seqs)
    assert start.obj == pytest.approx(70.0)
    got = critical_tabu(cp, start, deadline=float("inf"), lower_bound=0.0, rng=random.Random(0), max_iters=20)
    assert got.obj == pytest.approx(60.0)
    assert got.seqs[0] == [y, x] and got.seqs[2] == [y, x]


def test_search_iterations_budget_is_deterministic():
    """With a budget of iterations the improvement search does the same work on any machine: two
    solves give the same schedule."""
    p = fetchbuild_instance(5, 50, 2)
    a = solve(p, time_limit=60.0, iterations=2, search_iterations=300)
    b = solve(p, time_limit=60.0, iterations=2, search_iterations=300)
    assert a.search_iterations == b.search_iterations == 300
    assert [(x.subtask, x.member, x.start) for x in a.assignments] == [(x.subtask, x.member, x.start)
                                                                         for x in b.assignments]


@pytest.mark.parametrize("seed", [0, 1])
def test_contrast_generator_instances_are_solved_and_checked(seed):
    """The second generator (long chains, shared stations, members of very different speeds, tight and
    loose deadlines): valid problems, and the engine's schedule meets every constraint."""
    from planner.engine import validate
    from planner.engine.generate import contrast_instance
    p = contrast_instance(5, 50, seed)
    validate(p)
    assert p.deadlines and p.windows and any(t.resource for t in p.subtasks)
    s = solve(p, time_limit=2.0)
    assert_valid(p, s)


def test_validate_finds_no_cycle_whatever_the_order_of_the_subtasks():
    """readers.validate's check for contradictory windows and precedence (a label-correcting pass) on the
    pilot's 28-subtask problem listed first step first, then in 20 random orders: no cycle reported (a
    last-in-first-out pass with a cap on relabels reported a "positive cycle" for some orders); a real
    contradiction is still found (test_contradictory_window_is_infeasible_and_named)."""
    import msgspec
    from deploy.team.resolve import member_params
    from planner.engine import validate
    from planner.pilot.problem import pilot_problem
    from planner.pilot.loop import PilotPlannerSettings
    d = member_params("pilot-planner", "planner", {"lab": "deploy/scenarios/pilot-lab.toml"}, {})
    s = msgspec.convert({**d, "authority": "autonomous"}, PilotPlannerSettings)
    p = pilot_problem(("human", "burra", "kooka"), s.robot_seconds, s.human_fetch_seconds, s.human_build)
    assert len(p.subtasks) == 28
    rng = random.Random(0)
    orders = [list(reversed(p.subtasks))] + [rng.sample(p.subtasks, len(p.subtasks)) for _ in range(20)]
    for subs in orders:
        validate(msgspec.structs.replace(p, subtasks=subs))


def test_a_reschedules_pinned_started_work_is_not_relaxed():
    """replan.remaining_problem pins started work with a deadline at its start plus its longest duration;
    relax_repair.py keeps such deadlines (it drops only those that leave room), so a reschedule whose
    only deadlines are pins skips the relaxation; the contrast generator's deadlines are all dropped."""
    from planner.engine import remaining_problem
    from planner.engine.generate import contrast_instance
    from planner.engine.model import compile_problem
    from planner.engine.relax_repair import relaxed
    p = fetchbuild_instance(3, 12, 0)
    s = solve(p, time_limit=5.0, iterations=2, search_iterations=500)
    first = sorted(s.assignments, key=lambda a: a.start)[:2]
    rest = remaining_problem(p, {a.subtask: (a.member, a.start) for a in first}, {}, 1.0, 1.0)
    assert len(rest.deadlines) == 2
    assert relaxed(compile_problem(rest)) is None
    r = solve(rest, time_limit=5.0, iterations=2, search_iterations=500)
    assert_valid(rest, r)
    assert "relaxation and repair" not in r.method
    c = contrast_instance(5, 50, 0)
    free = relaxed(compile_problem(c))
    assert c.deadlines and free is not None and free.problem.deadlines == []


def test_a_budget_of_work_bounds_the_exact_searches_too():
    """The fetch/build planner's reschedule after the PR2 went down at 61 s (tests/test_fetchbuild_faults.py's
    restart case, written out by the planner): in lockstep (2000 search iterations) its exact sequence search for
    the makespan with the allocation fixed ran 40 s quiet (2.35 million nodes) toward the 60 s guard, so the
    schedule depended on the machine's load. On a budget of iterations every exact search stops on a budget of
    nodes as well: the same schedule twice, long before the time limit could matter, and a search given
    max_nodes expands no more."""
    from planner.engine.exact_sequence import branch_and_bound
    from planner.engine.model import compile_problem
    from planner.engine.tercio import EXACT_NODES_PER_ITERATION
    from planner.engine.workload import fixed_allocation
    import time as _t
    p = read_problem(ROOT / "tests" / "engine" / "data" / "fetchbuild-reschedule.json")
    a = solve(p, time_limit=600.0, search_iterations=2000)
    b = solve(p, time_limit=600.0, search_iterations=2000)
    assert_valid(p, a)
    assert [(x.subtask, x.member, x.start) for x in a.assignments] == [(x.subtask, x.member, x.start)
                                                                         for x in b.assignments]
    assert "optimal for the allocation" not in a.method  # its proof needs ~47x the budget of nodes
    assert EXACT_NODES_PER_ITERATION * 2000 < 2_350_000 // 10
    cp = compile_problem(p)
    fa = fixed_allocation(cp, [cp.members.index(next(x.member for x in a.assignments if x.subtask == sid))
                               for sid in cp.ids])
    found = branch_and_bound(fa, _t.perf_counter() + 600.0, incumbent=a.makespan, max_nodes=1000)
    assert found.nodes <= 1000 and not found.proven


def test_the_bottleneck_start_takes_a_window_before_it_closes():
    """The bottleneck rule's look-ahead: after u, the station may take v (u -> v, f_v - s_u <= 25, eq. 8)
    or w (the longest tail: z, 100 s, follows it); Schrage's rule takes w, and v would then finish at 50.
    The look-ahead sees that v's window closes while w runs and takes v first: the schedule keeps the
    window, the station runs u, v, w, and the makespan is 150."""
    from planner.engine.construct import serial_schedule
    from planner.engine.model import Duration, Precedence, Problem, Subtask, Window, compile_problem
    d = lambda c: Duration(c, c, c)  # noqa: E731
    p = Problem(members=["m1", "m2"],
                subtasks=[Subtask("u", {"m1": d(10)}, "station"), Subtask("v", {"m1": d(10)}, "station"),
                          Subtask("x", {"m2": d(5)}), Subtask("w", {"m1": d(30)}, "station"),
                          Subtask("z", {"m2": d(100)})],
                precedence=[Precedence("u", "v", 0.0), Precedence("x", "w", 0.0), Precedence("w", "z", 0.0)],
                windows=[Window("u", "v", 25.0)], deadlines=[], name="window-first")
    cp = compile_problem(p)
    got = serial_schedule(cp, rule="bottleneck")
    assert got is not None and got[2].ok
    assert [cp.ids[i] for i in got[1][cp.m]] == ["u", "v", "w"]
    assert got[2].makespan == pytest.approx(150.0)


def test_the_bottleneck_start_keeps_the_station_on_its_fastest_members():
    """construct.serial_schedule(rule="bottleneck") on contrast 10 x 100 seed 2 without its deadlines (442 s of
    station work under an optimum near 474 s): every station subtask on its fastest member, each station's
    subtasks in the order they start, a schedule the checker accepts; and on a budget of iterations the
    engine, which repairs that start first, comes within 2% of CP-SAT's 474 (without the start: 491)."""
    from planner.engine.construct import serial_schedule
    from planner.engine.generate import contrast_instance
    from planner.engine.model import compile_problem
    from planner.engine.relax_repair import relaxed
    p = contrast_instance(10, 100, 2)
    free = relaxed(compile_problem(p))
    assign, seqs, ev = serial_schedule(free, rule="bottleneck")
    assert ev.ok
    for i in range(free.n):
        if free.res[i] >= 0:
            assert free.dur[i][assign[i]] == min(free.dur[i][a] for a in free.cap[i])
    for k in range(free.m, free.nmach):
        starts = [ev.start[i] for i in seqs[k]]
        assert starts == sorted(starts) and len(seqs[k]) == sum(1 for i in range(free.n) if free.res[i] == k)
    s = solve(p, time_limit=120.0, iterations=3, search_iterations=6000)
    assert_valid(p, s)
    assert s.makespan <= 1.02 * 474
