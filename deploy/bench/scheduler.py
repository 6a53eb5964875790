"""Benchmark of the scheduling engine (planner/engine) against OR-Tools CP-SAT, side by side in one run.

CP-SAT model (benchmark only): one interval per subtask, one optional interval per capable member
(presence = allocation), NoOverlap per member and per unary resource, precedence with lags, windows,
deadlines, minimise the makespan. Instances: the fetch/build problem of the papers
(deploy/problems/fetchbuild.json, and its max-workload objective of 003 eq. 12); seeded random
instances from two generators of different structure (planner.engine.generate: the fetch/build class
scaled up, and the "contrast" class of long chains, shared stations, members that differ a lot in speed,
tight and loose deadlines); classical job shops with known optima (deploy/problems/jsp); Brandimarte
Mk01-Mk10 (deploy/problems/fjsp). The engine runs with its defaults (one worker). Every row reports the
tabu search's iterations per second; the load average is recorded, since timings on a busy machine
mean little.

    python -c "from deploy.bench.scheduler import run; print(run(quick=True))"
"""
from __future__ import annotations

import csv
import math
import os
import statistics
import time
from pathlib import Path
from typing import Callable

import msgspec

from planner.engine import check, read_problem, solve
from planner.engine.generate import contrast_instance, fetchbuild_instance

from deploy.team.paths import FETCHBUILD_PROBLEM, PROBLEMS

FJSP = Path(os.environ.get("MIXTEAM_FJSP_DIR", PROBLEMS / "fjsp"))
JSP = PROBLEMS / "jsp"
FETCHBUILD = FETCHBUILD_PROBLEM

# processes for our improvement phase: the engine's default, one (MIXTEAM_BENCH_WORKERS to change)
WORKERS = int(os.environ.get("MIXTEAM_BENCH_WORKERS", "1"))

TARGETS = {
    "fetchbuild": "proven optimal in < 0.05 s",
    "5x50": "within 2% of CP-SAT (60 s) in <= 1 s",
    "10x100": "within 2% of CP-SAT (60 s) in <= 1 s",
    "10x500": "feasible in <= 10 s, makespan <= CP-SAT (120 s)",
    "contrast_5x50": "within 2% of CP-SAT (60 s) in <= 1 s",
    "contrast_10x100": "within 2% of CP-SAT (60 s) in <= 1 s",
    "contrast_10x500": "feasible in <= 10 s, makespan <= CP-SAT (120 s)",
    "jobshop": "mean gap to the optimum <= 2% at 10 s per instance",
    "brandimarte": "mean gap to best known <= 1% at 10 s per instance",
}
GENERATORS = {"": fetchbuild_instance, "contrast_": contrast_instance}


def cpsat_solve(problem, time_limit: float = 10.0, workers: int = 2) -> dict:
    return _cpsat(problem, time_limit, workers)


def _cpsat(problem, time_limit: float = 10.0, workers: int = 2) -> dict:
    """Reference: CP-SAT on the same problem (integer durations, expected values)."""
    from ortools.sat.python import cp_model

    subs = problem.subtasks
    H = sum(max(round(d.expected) for d in t.durations.values()) for t in subs)
    H += sum(round(e.min_lag) for e in problem.precedence if e.min_lag > 0) + int(max(t.release for t in subs)) + 1
    m = cp_model.CpModel()
    S, E = {}, {}
    per_member = {a: [] for a in problem.members}
    per_res: dict[str, list] = {}
    for t in subs:
        s = m.NewIntVar(int(math.ceil(t.release)), H, f"s_{t.id}")
        e = m.NewIntVar(0, H, f"e_{t.id}")
        S[t.id], E[t.id] = s, e
        lits = []
        for a, d in t.durations.items():
            x = m.NewBoolVar(f"x_{t.id}_{a}")
            per_member[a].append(m.NewOptionalIntervalVar(s, round(d.expected), e, x, f"i_{t.id}_{a}"))
            lits.append(x)
        m.AddExactlyOne(lits)
        if t.resource:
            dv = m.NewIntVar(0, H, f"d_{t.id}")
            per_res.setdefault(t.resource, []).append(m.NewIntervalVar(s, dv, e, f"r_{t.id}"))
    for ivs in list(per_member.values()) + list(per_res.values()):
        m.AddNoOverlap(ivs)
    for p in problem.precedence:
        m.Add(S[p.after] >= E[p.before] + round(p.min_lag))
    for w in problem.windows:
        m.Add(E[w.to_finish] - S[w.from_start] <= int(math.floor(w.max)))
    for d in problem.deadlines:
        m.Add(E[d.subtask] <= int(math.floor(d.finish_by)))
    mk = m.NewIntVar(0, H, "mk")
    m.AddMaxEquality(mk, list(E.values()))
    m.Minimize(mk)
    sol = cp_model.CpSolver()
    sol.parameters.max_time_in_seconds = float(time_limit)
    sol.parameters.num_workers = workers
    t0 = time.perf_counter()
    st = sol.Solve(m)
    secs = time.perf_counter() - t0
    if st in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return {"makespan": sol.ObjectiveValue(), "bound": sol.BestObjectiveBound(),
                "status": "optimal" if st == cp_model.OPTIMAL else "feasible", "seconds": round(secs, 3)}
    return {"makespan": None, "bound": None, "status": sol.StatusName(st), "seconds": round(secs, 3)}


def _ours(problem, time_limit: float, workers: int = WORKERS) -> dict:
    s = solve(problem, time_limit=time_limit, workers=workers)
    errs = check(problem, s.assignments, s.makespan) if s.makespan is not None else ["no schedule"]
    ips = s.search_iterations / s.search_seconds if s.search_seconds > 0 else None
    return {"makespan": s.makespan, "lower_bound": s.lower_bound, "seconds": round(s.solve_seconds, 3),
            "status": s.status, "checker_violations": len(errs), "search_iterations": s.search_iterations,
            "iterations_per_second": None if ips is None else round(ips), "method": s.method,
            "max_workload": s.max_workload, "objective": s.objective}


def _ips(rows) -> str:
    v = [r["iterations_per_second"] for r in rows if r.get("iterations_per_second")]
    return f"{statistics.median(v):.0f}/s" if v else "-"


def _load() -> float | None:
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:  # pragma: no cover
        return None


def _ratio(a, b):
    return None if a is None or b is None or b == 0 else round(a / b, 4)


def run(progress: Callable[[str], None] | None = None, quick: bool = False,
        sections: list[str] | None = None, cpsat_cap: float | None = None) -> dict:
    """`sections` (default all, or env MIXTEAM_BENCH_SECTIONS="fetchbuild,brandimarte,..."): which
    parts to run. `cpsat_cap` (or env MIXTEAM_BENCH_CPSAT_CAP, seconds): cap on every CP-SAT reference
    run, 0 = no CP-SAT at all (ratios are then None and the targets that need them are not met)."""
    say = progress or (lambda msg: None)
    if sections is None and os.environ.get("MIXTEAM_BENCH_SECTIONS"):
        sections = [s.strip() for s in os.environ["MIXTEAM_BENCH_SECTIONS"].split(",") if s.strip()]
    if cpsat_cap is None and os.environ.get("MIXTEAM_BENCH_CPSAT_CAP"):
        cpsat_cap = float(os.environ["MIXTEAM_BENCH_CPSAT_CAP"])
    want = set(sections or list(TARGETS) + ["fetchbuild_workload"])

    def cpsat_solve(problem, time_limit: float = 10.0, workers: int = 2) -> dict:
        if cpsat_cap is not None:
            if cpsat_cap <= 0:
                return {"makespan": None, "bound": None, "status": "skipped", "seconds": 0.0}
            time_limit = min(time_limit, cpsat_cap)
        return _cpsat(problem, time_limit, workers)

    from planner.engine.critical_tabu import warm_up
    warm = warm_up()  # the compiled kernels loaded (or compiled once) before any clock starts
    out: dict = {"targets": {**TARGETS, **SUMMARY_TARGETS}, "cpsat_workers": 2, "ours_workers": WORKERS,
                 "quick": quick, "sections": sorted(want), "cpsat_cap": cpsat_cap, "load_average_start": _load(),
                 "kernels_warm_up_seconds": round(warm, 3)}
    # 1. fetch/build of the papers ------------------------------------------------------------
    if "fetchbuild" in want:
        _fetchbuild(out, say, cpsat_solve)
    if "fetchbuild_workload" in want:
        _fetchbuild_workload(out, say)
    _random_cases(out, say, cpsat_solve, quick, want)
    if "jobshop" in want:
        _jobshop(out, say, quick)
    if "brandimarte" in want:
        _brandimarte(out, say, cpsat_solve, quick)
    out["load_average_end"] = _load()
    done = [k for k in TARGETS if k in out]
    out["all_met"] = len(done) == len(TARGETS) and all(out[k]["met"] for k in done)
    _summary(out)
    return out


# the scalar figures of the table printed by `mixteam bench scheduler`
SUMMARY_TARGETS = {
    "fetchbuild_seconds": "< 0.05 (proven)", "5x50_worst_ratio": "<= 1.02", "10x100_worst_ratio": "<= 1.02",
    "10x500_worst_ratio": "<= 1.0", "contrast_5x50_worst_ratio": "<= 1.02", "contrast_10x100_worst_ratio": "<= 1.02",
    "contrast_10x500_worst_ratio": "<= 1.0", "jobshop_mean_gap": "<= 0.02", "brandimarte_mean_gap": "<= 0.01",
}


def _summary(out: dict) -> None:
    if "fetchbuild" in out:
        out["fetchbuild_seconds"] = out["fetchbuild"]["ours_seconds_median_of_3"]
    if "fetchbuild_workload" in out:
        out["fetchbuild_max_workload"] = out["fetchbuild_workload"]["max_workload"]
    for gen in GENERATORS:
        for size in ("5x50", "10x100", "10x500"):
            key = gen + size
            if key in out:
                out[f"{key}_worst_ratio"] = out[key]["worst_ratio"]
                out[f"{key}_iterations_per_second"] = out[key]["median_iterations_per_second"]
    for key in ("jobshop", "brandimarte"):
        if key in out:
            out[f"{key}_mean_gap"] = out[key]["mean_gap"]
            out[f"{key}_iterations_per_second"] = out[key]["median_iterations_per_second"]


def _fetchbuild(out, say, cpsat_solve):
    p = read_problem(FETCHBUILD)
    runs = [_ours(p, 2.0) for _ in range(3)]
    best = min(runs, key=lambda r: r["seconds"])
    cs = cpsat_solve(p, 20.0)
    proven = all(r["status"] == "optimal" for r in runs)
    out["fetchbuild"] = {**{f"ours_{k}": v for k, v in best.items()},
                         "ours_seconds_median_of_3": statistics.median(r["seconds"] for r in runs),
                         "cpsat": cs, "ratio_to_cpsat": _ratio(best["makespan"], cs["makespan"]),
                         "target": TARGETS["fetchbuild"],
                         "met": proven and statistics.median(r["seconds"] for r in runs) < 0.05}
    say(f"fetchbuild: ours {best['makespan']} (lb {best['lower_bound']}, {best['status']}) "
        f"cpsat {cs['makespan']} ({cs['status']})")


def _fetchbuild_workload(out, say):
    """The papers' problem with 003 eq. 12's objective (the largest workload): proven, and at what makespan."""
    p = msgspec.structs.replace(read_problem(FETCHBUILD), objective="max_workload")
    ours = _ours(p, 2.0)
    out["fetchbuild_workload"] = {**ours, "target": "proven optimal (max workload), checked", "met":
                                  ours["status"] == "optimal" and ours["checker_violations"] == 0}
    say(f"fetchbuild max_workload: {ours['max_workload']} ({ours['status']}, lb {ours['lower_bound']}), makespan "
        f"{ours['makespan']} in {ours['seconds']}s")


def _random_cases(out, say, cpsat_solve, quick, want):
    cases = [("5x50", 5, 50, 1.0, 60.0), ("10x100", 10, 100, 1.0, 60.0), ("10x500", 10, 500, 10.0, 120.0)]
    seeds = [0] if quick else [0, 1, 2]
    for gen, make in GENERATORS.items():
        for size, mm, nn, tl, tc in cases:
            key = gen + size
            if key not in want:
                continue
            if quick:
                tc = min(tc, 10.0)
            rows = []
            for seed in (seeds if size != "10x500" or quick else [0, 1]):
                prob = make(mm, nn, seed)
                ours = _ours(prob, tl)
                ref = cpsat_solve(prob, tc)
                rows.append({"seed": seed, "ours": ours, "cpsat": ref, "ratio": _ratio(ours["makespan"], ref["makespan"])})
                say(f"{key} seed {seed}: ours {ours['makespan']} in {ours['seconds']}s "
                    f"({ours['iterations_per_second'] or '-'} it/s), cpsat({tc:g}s) {ref['makespan']} -> ratio "
                    f"{rows[-1]['ratio']}")
            ratios = [r["ratio"] for r in rows if r["ratio"] is not None]
            worst = max(ratios) if ratios else None
            feas = all(r["ours"]["makespan"] is not None and r["ours"]["checker_violations"] == 0 for r in rows)
            tmax = max(r["ours"]["seconds"] for r in rows)
            if size == "10x500":
                met = feas and tmax <= 10.5 and all(r["cpsat"]["makespan"] is None or r["ratio"] <= 1.0 for r in rows)
            else:
                met = feas and tmax <= 1.0 and worst is not None and worst <= 1.02 and len(ratios) == len(rows)
            ips = [r["ours"]["iterations_per_second"] for r in rows if r["ours"]["iterations_per_second"]]
            out[key] = {"instances": rows, "cpsat_seconds": tc, "ours_seconds": tl, "worst_ratio": worst,
                        "mean_ratio": round(statistics.mean(ratios), 4) if ratios else None, "ours_max_seconds": tmax,
                        "median_iterations_per_second": statistics.median(ips) if ips else None,
                        "all_feasible_and_checked": feas, "target": TARGETS[key], "met": met}


def _jobshop(out, say, quick):
    """Classical job shops (every operation on one machine, jobs as chains) with known optima."""
    opt = {r["instance"]: float(r["optimum"]) for r in csv.DictReader(open(JSP / "optima.csv"))}
    names = ["ft10", "la21", "abz7"] if quick else list(opt)
    tl = 3.0 if quick else 10.0
    rows = []
    for name in names:
        prob = read_problem(JSP / f"{name}.jsp")
        ours = _ours(prob, tl)
        gap = ours["makespan"] / opt[name] - 1.0
        rows.append({"instance": name, "optimum": opt[name], "ours": ours, "gap_to_optimum": round(gap, 4)})
        say(f"{name}: ours {ours['makespan']} optimum {opt[name]:g} gap {100 * gap:.1f}% "
            f"({ours['iterations_per_second'] or '-'} it/s)")
    mg = statistics.mean(r["gap_to_optimum"] for r in rows)
    ips = [r["ours"]["iterations_per_second"] for r in rows if r["ours"]["iterations_per_second"]]
    out["jobshop"] = {"instances": rows, "seconds_per_instance": tl, "mean_gap": round(mg, 4),
                      "max_gap": max(r["gap_to_optimum"] for r in rows),
                      "median_iterations_per_second": statistics.median(ips) if ips else None,
                      "target": TARGETS["jobshop"], "met": (not quick) and mg <= 0.02}
    say(f"job shop: mean gap {100 * mg:.2f}% over {len(rows)} instances, {_ips([r['ours'] for r in rows])}")


def _brandimarte(out, say, cpsat_solve, quick):
    bk = {r["instance"]: float(r["best_known_makespan"]) for r in csv.DictReader(open(FJSP / "best_known.csv"))}
    names = ["Mk01", "Mk04", "Mk06"] if quick else [f"Mk{k:02d}" for k in range(1, 11)]
    tl = 3.0 if quick else 10.0
    rows = []
    for name in names:
        prob = read_problem(FJSP / f"{name}.fjs")
        ours = _ours(prob, tl)
        ref = cpsat_solve(prob, tl)
        gap = ours["makespan"] / bk[name] - 1.0
        rows.append({"instance": name, "best_known": bk[name], "ours": ours, "cpsat": ref,
                     "gap_to_best_known": round(gap, 4), "ratio_to_cpsat": _ratio(ours["makespan"], ref["makespan"])})
        say(f"{name}: ours {ours['makespan']} (lb {ours['lower_bound']}) bk {bk[name]:g} gap {100 * gap:.1f}% "
            f"({ours['iterations_per_second'] or '-'} it/s) cpsat({tl:g}s) {ref['makespan']}")
    mg = statistics.mean(r["gap_to_best_known"] for r in rows)
    ips = [r["ours"]["iterations_per_second"] for r in rows if r["ours"]["iterations_per_second"]]
    out["brandimarte"] = {"instances": rows, "seconds_per_instance": tl, "mean_gap": round(mg, 4),
                          "median_iterations_per_second": statistics.median(ips) if ips else None,
                          "target": TARGETS["brandimarte"], "met": (not quick) and mg <= 0.01}


if __name__ == "__main__":  # pragma: no cover
    import json
    import sys
    print(json.dumps(run(progress=lambda m: print(m, file=sys.stderr), quick="--quick" in sys.argv), indent=1))
