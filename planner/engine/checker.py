"""Independent feasibility checker: reads the Problem (not the solver's compiled form) and a
schedule's assignments and lists every violated constraint of eqs. 4-13 (001) / 1-11 (003)."""
from __future__ import annotations

from typing import Any, Iterable

from .model import Problem

TOL = 1e-6


def _rows(assignments: Iterable[Any]) -> list[dict]:
    out = []
    for a in assignments:
        if isinstance(a, dict):
            out.append(a)
        else:
            out.append({"subtask": a.subtask, "member": a.member, "start": a.start, "finish": a.finish})
    return out


def check(problem: Problem, assignments: Iterable[Any], makespan: float | None = None) -> list[str]:
    rows = _rows(assignments)
    errs: list[str] = []
    subs = {t.id: t for t in problem.subtasks}
    by: dict[str, dict] = {}
    for r in rows:
        if r["subtask"] not in subs:
            errs.append(f"unknown subtask {r['subtask']!r}")
        elif r["subtask"] in by:
            errs.append(f"(4) subtask {r['subtask']!r} assigned twice")
        else:
            by[r["subtask"]] = r
    for t in problem.subtasks:
        if t.id not in by:
            errs.append(f"(4) subtask {t.id!r} not assigned")
    if errs:
        return errs
    a = problem.authority
    for sid, r in by.items():
        t = subs[sid]
        m = r["member"]
        if m not in t.durations:
            errs.append(f"(6) member {m!r} cannot do {sid!r}")
            continue
        d = t.durations[m]
        dur = r["finish"] - r["start"]
        if dur < d.lb - TOL or dur > d.ub + TOL:
            errs.append(f"(5) {sid!r} lasts {dur} outside [{d.lb}, {d.ub}]")
        if r["start"] < t.release - TOL or r["start"] < -TOL:
            errs.append(f"release: {sid!r} starts at {r['start']} before {t.release}")
        if a.mode == "manual" and a.assignments.get(sid) not in (None, m):
            errs.append(f"authority: {sid!r} given to {m!r}, the participant chose {a.assignments[sid]!r}")
        if a.mode == "semi":
            if sid in a.assignments and m != a.participant:
                errs.append(f"authority: participant picked {sid!r} but it went to {m!r}")
            if sid not in a.assignments and m == a.participant:
                errs.append(f"authority: participant did not pick {sid!r} but got it")
    for k, e in enumerate(problem.precedence):
        if by[e.after]["start"] - by[e.before]["finish"] < e.min_lag - TOL:
            errs.append(f"(7) precedence[{k}] {e.before!r} -> {e.after!r} (lag {e.min_lag}) violated")
    for k, w in enumerate(problem.windows):
        if by[w.to_finish]["finish"] - by[w.from_start]["start"] > w.max + TOL:
            errs.append(f"(8) windows[{k}] finish of {w.to_finish!r} is "
                        f"{by[w.to_finish]['finish'] - by[w.from_start]['start']} after start of "
                        f"{w.from_start!r} > {w.max}")
    for k, dl in enumerate(problem.deadlines):
        if by[dl.subtask]["finish"] > dl.finish_by + TOL:
            errs.append(f"(9) deadlines[{k}] {dl.subtask!r} finishes at {by[dl.subtask]['finish']} > {dl.finish_by}")

    def overlaps(groups: dict[str, list[dict]], label: str):
        for key, rs in groups.items():
            rs = sorted(rs, key=lambda r: (r["start"], r["finish"]))
            for x, y in zip(rs, rs[1:]):
                if y["start"] < x["finish"] - TOL:
                    errs.append(f"{label} {key!r}: {x['subtask']!r} and {y['subtask']!r} overlap")

    mem: dict[str, list[dict]] = {}
    res: dict[str, list[dict]] = {}
    for sid, r in by.items():
        mem.setdefault(r["member"], []).append(r)
        if subs[sid].resource is not None:
            res.setdefault(subs[sid].resource, []).append(r)
    overlaps(mem, "(10-11) member")
    overlaps(res, "(12-13) resource")
    if problem.preferences is not None:
        pr = problem.preferences
        pref = set(pr.preferred)
        mine = [s for s, r in by.items() if r["member"] == pr.participant]
        npref = sum(1 for s in mine if s in pref)
        nnon = len(mine) - npref
        if npref < pr.k_pref_lb - TOL or (pr.k_pref_ub is not None and npref > pr.k_pref_ub + TOL):
            errs.append(f"(16) participant has {npref} preferred subtasks outside [{pr.k_pref_lb}, {pr.k_pref_ub}]")
        if nnon < pr.k_nonpref_lb - TOL or (pr.k_nonpref_ub is not None and nnon > pr.k_nonpref_ub + TOL):
            errs.append(f"(17) participant has {nnon} non-preferred subtasks outside "
                        f"[{pr.k_nonpref_lb}, {pr.k_nonpref_ub}]")
    if makespan is not None:
        real = max(r["finish"] for r in by.values())
        if abs(real - makespan) > TOL:
            errs.append(f"makespan reported {makespan} but the last finish is {real}")
    return errs
