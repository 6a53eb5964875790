"""Readers: the documented JSON problem file, and Brandimarte flexible job-shop (.fjs) files.

JSON problem file (all times in one unit, e.g. seconds)::

    {
      "name": "fetchbuild",                      # optional
      "note": "...",                             # optional, free text
      "members": ["subject", "robot", "assistant"],
      "subtasks": [
        {"id": "fetch1", "resource": "station1", "kind": "fetch",
         "duration": {"subject": [60, 80], "robot": 90, "assistant": [70, 90, 80]}},
        ...
      ],
      "precedence": [{"before": "fetch1", "after": "build1", "min_lag": 0}],
      "windows":    [{"from_start": "fetch1", "to_finish": "build1", "max": 600}],
      "deadlines":  [{"subtask": "build8", "finish_by": 3600}],
      "authority":  {"mode": "semi", "participant": "subject", "assignments": {"build1": "subject"}},
      "preferences": {"participant": "subject", "preferred": ["build1", ...], "k_nonpref_ub": 1},
      "objective":  "makespan"                   # optional: "makespan" (default) | "max_workload" | "tercio_workload"
    }

`duration` maps every capable member to a number (fixed duration), `[lb, ub]` (expected = ub),
`[lb, ub, expected]` or `{"lb":..,"ub":..,"expected":..}`; members absent cannot do the subtask.
`resource` (optional) is a unary resource: at most one subtask on it at a time (eqs. 12-13).
A window bounds the finish of `to_finish` to at most `max` after the start of `from_start` (eq. 8).
`objective`: "makespan" (001; the default), or "max_workload": minimise the largest amount of work
(expected durations) given to any one member, subject to all the constraints (003 eq. 12); the
schedule then has the least makespan the engine finds at that workload; or "tercio_workload": Tercio as 003
IV.E ran it, 25 allocations in eq. 12's order (past the optimal workload too), the least makespan kept.
"""
from __future__ import annotations

from collections import deque

import json
import math
from pathlib import Path
from typing import Any

from .model import (Authority, Deadline, Duration, Precedence, Preferences, Problem, ProblemError,
                    Subtask, Window)

OBJECTIVES = ("makespan", "max_workload", "tercio_workload")


def _num(x: Any, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise ProblemError(f"expected a finite number, got {x!r}", where)
    return float(x)


def _duration(x: Any, where: str) -> Duration:
    if isinstance(x, dict):
        lb = _num(x.get("lb"), where)
        ub = _num(x.get("ub", lb), where)
        ex = _num(x.get("expected", ub), where)
    elif isinstance(x, (list, tuple)):
        if len(x) not in (2, 3):
            raise ProblemError(f"duration must be a number, [lb, ub] or [lb, ub, expected], got {x!r}", where)
        lb, ub = _num(x[0], where), _num(x[1], where)
        ex = _num(x[2], where) if len(x) == 3 else ub
    else:
        lb = ub = ex = _num(x, where)
    if lb < 0 or not (lb <= ex <= ub):
        raise ProblemError(f"need 0 <= lb <= expected <= ub, got lb={lb} expected={ex} ub={ub}", where)
    return Duration(lb, ub, ex)


def problem_from_dict(d: dict) -> Problem:
    if not isinstance(d, dict):
        raise ProblemError("the problem file must hold a JSON object", "problem")
    members = d.get("members")
    if not isinstance(members, list) or not members or not all(isinstance(a, str) for a in members):
        raise ProblemError("'members' must be a non-empty list of names", "members")
    if len(set(members)) != len(members):
        raise ProblemError("duplicate member names", "members")
    mset = set(members)
    raw = d.get("subtasks")
    if not isinstance(raw, list) or not raw:
        raise ProblemError("'subtasks' must be a non-empty list", "subtasks")
    subtasks: list[Subtask] = []
    seen: set[str] = set()
    for k, t in enumerate(raw):
        if not isinstance(t, dict) or not isinstance(t.get("id"), (str, int)):
            raise ProblemError("each subtask needs an 'id'", f"subtasks[{k}]")
        sid = str(t["id"])
        where = f"subtask {sid!r}"
        if sid in seen:
            raise ProblemError("duplicate subtask id", where)
        seen.add(sid)
        dur = t.get("duration", t.get("durations"))
        if not isinstance(dur, dict) or not dur:
            raise ProblemError("'duration' must map at least one capable member to a duration", where)
        durs = {}
        for a, x in dur.items():
            if a not in mset:
                raise ProblemError(f"unknown member {a!r} in duration", where)
            durs[a] = _duration(x, f"{where} duration for {a!r}")
        res = t.get("resource")
        if res is not None and not isinstance(res, str):
            raise ProblemError("'resource' must be a string", where)
        rel = _num(t.get("release", 0.0), where)
        subtasks.append(Subtask(sid, durs, res, t.get("kind"), rel))

    def ref(x: Any, where: str) -> str:
        if x is None or str(x) not in seen:
            raise ProblemError(f"unknown subtask {x!r}", where)
        return str(x)

    prec = []
    for k, e in enumerate(d.get("precedence", []) or []):
        where = f"precedence[{k}]"
        if not isinstance(e, dict):
            raise ProblemError("must be an object {before, after, min_lag}", where)
        b, a = ref(e.get("before"), where), ref(e.get("after"), where)
        if a == b:
            raise ProblemError(f"subtask {a!r} cannot precede itself", where)
        prec.append(Precedence(b, a, _num(e.get("min_lag", 0.0), where)))
    wins = []
    for k, e in enumerate(d.get("windows", []) or []):
        where = f"windows[{k}]"
        if not isinstance(e, dict):
            raise ProblemError("must be an object {from_start, to_finish, max}", where)
        wins.append(Window(ref(e.get("from_start"), where), ref(e.get("to_finish"), where),
                           _num(e.get("max"), where)))
    dls = []
    for k, e in enumerate(d.get("deadlines", []) or []):
        where = f"deadlines[{k}]"
        if not isinstance(e, dict):
            raise ProblemError("must be an object {subtask, finish_by}", where)
        dls.append(Deadline(ref(e.get("subtask"), where), _num(e.get("finish_by"), where)))
    auth = Authority()
    if d.get("authority") is not None:
        try:
            auth = msgspec.convert(d["authority"], Authority)
        except msgspec.ValidationError as exc:
            raise ProblemError(str(exc), "authority") from None
    prefs = None
    if d.get("preferences") is not None:
        try:
            prefs = msgspec.convert(d["preferences"], Preferences)
        except msgspec.ValidationError as exc:
            raise ProblemError(str(exc), "preferences") from None
    obj = d.get("objective", "makespan")
    if obj not in OBJECTIVES:
        raise ProblemError(f"unsupported objective {obj!r} (supported: {', '.join(map(repr, OBJECTIVES))})",
                           "objective")
    p = Problem(members=list(members), subtasks=subtasks, precedence=prec, windows=wins, deadlines=dls,
                objective=obj, authority=auth, preferences=prefs, name=str(d.get("name", "problem")),
                note=str(d.get("note", "")))
    validate(p)
    return p


import msgspec  # noqa: E402  (used above inside functions)


def validate(p: Problem) -> None:
    """Structural checks and a static feasibility test (precedence cycles; the temporal network
    with each subtask at its shortest capable duration; preference bounds). Raises ProblemError
    naming the subtask or constraint at fault."""
    ids = {t.id: t for t in p.subtasks}
    mset = set(p.members)
    a = p.authority
    if a.mode in ("manual", "semi"):
        if a.mode == "semi" and a.participant not in mset:
            raise ProblemError(f"semi-autonomous mode needs a known participant, got {a.participant!r}",
                               "authority")
        for t, m in a.assignments.items():
            if t not in ids:
                raise ProblemError(f"unknown subtask {t!r}", "authority.assignments")
            if m not in mset:
                raise ProblemError(f"unknown member {m!r}", f"authority.assignments[{t!r}]")
            if m not in ids[t].durations:
                raise ProblemError(f"member {m!r} cannot do this subtask", f"subtask {t!r}")
            if a.mode == "semi" and m != a.participant:
                raise ProblemError("in semi-autonomous mode the participant assigns only themself",
                                   f"authority.assignments[{t!r}]")
        if a.mode == "manual":
            missing = [t.id for t in p.subtasks if t.id not in a.assignments]
            if missing:
                raise ProblemError("manual mode needs an assignment for every subtask",
                                   f"subtask {missing[0]!r}")
        if a.mode == "semi":
            for t in p.subtasks:
                if t.id not in a.assignments and set(t.durations) <= {a.participant}:
                    raise ProblemError("only the participant can do it, but the participant did not pick it",
                                       f"subtask {t.id!r}")
    if p.preferences is not None:
        pr = p.preferences
        if pr.participant not in mset:
            raise ProblemError(f"unknown participant {pr.participant!r}", "preferences")
        for t in pr.preferred:
            if t not in ids:
                raise ProblemError(f"unknown subtask {t!r}", "preferences.preferred")
        for lo, hi, nm in ((pr.k_pref_lb, pr.k_pref_ub, "k_pref"), (pr.k_nonpref_lb, pr.k_nonpref_ub, "k_nonpref")):
            if hi is not None and lo > hi:
                raise ProblemError(f"{nm}_lb > {nm}_ub", "preferences")
    # precedence cycle (Kahn)
    succ: dict[str, list[str]] = {t: [] for t in ids}
    indeg = {t: 0 for t in ids}
    for e in p.precedence:
        succ[e.before].append(e.after)
        indeg[e.after] += 1
    stack = [t for t, k in indeg.items() if k == 0]
    done = 0
    while stack:
        u = stack.pop()
        done += 1
        for v in succ[u]:
            indeg[v] -= 1
            if indeg[v] == 0:
                stack.append(v)
    if done < len(ids):
        cyc = sorted(t for t, k in indeg.items() if k > 0)
        raise ProblemError(f"precedence constraints form a cycle through {cyc}", f"subtask {cyc[0]!r}")
    # static temporal network at shortest durations: earliest starts by label correcting
    from .model import compile_problem
    cp = compile_problem(p)
    for i in range(cp.n):
        if not cp.cap[i]:
            raise ProblemError("no member may do this subtask under the decision authority given",
                               f"subtask {cp.ids[i]!r}")
    d = cp.mind
    s = list(cp.release)
    why: list[str | None] = [None] * cp.n
    out: list[list[tuple[int, float, str]]] = [[] for _ in range(cp.n)]
    for k, (u, v, c) in enumerate(cp.prec):
        out[u].append((v, d[u] + c, f"precedence[{k}]"))
    for k, (i, j, D) in enumerate(cp.win):
        out[j].append((i, d[j] - D, f"windows[{k}]"))
    for k, (i, j, D) in enumerate(cp.win):
        if i == j and d[i] > D:
            raise ProblemError(f"subtask {cp.ids[i]!r} takes at least {d[i]} > {D}", f"windows[{k}]")
    # first in, first out (Bellman-Ford by queue): without a positive cycle no subtask is queued more than
    # n times, whatever the order of the subtasks (a last-in-first-out pass may relabel far more often)
    queue = deque(range(cp.n))
    count = [1] * cp.n
    inq = [True] * cp.n
    while queue:
        u = queue.popleft()
        inq[u] = False
        for v, w, nm in out[u]:
            if s[u] + w > s[v] + 1e-9:
                s[v] = s[u] + w
                why[v] = nm
                if s[v] > cp.horizon * 4:
                    raise ProblemError("the windows and precedence constraints contradict each other "
                                       f"(a positive cycle through subtask {cp.ids[v]!r})", why[v] or nm)
                if not inq[v]:
                    count[v] += 1
                    if count[v] > cp.n + 1:
                        raise ProblemError("the windows and precedence constraints contradict each other "
                                           f"(a positive cycle through subtask {cp.ids[v]!r})", why[v] or nm)
                    inq[v] = True
                    queue.append(v)
    for i in range(cp.n):
        if s[i] + d[i] > cp.deadline[i] + 1e-9:
            chain = f" (pushed by {why[i]})" if why[i] else ""
            k = next(k for k, dl in enumerate(p.deadlines) if dl.subtask == cp.ids[i]
                     and dl.finish_by == cp.deadline[i])
            raise ProblemError(f"subtask {cp.ids[i]!r} cannot finish before {s[i] + d[i]:g} "
                               f"> finish_by {cp.deadline[i]:g}{chain}", f"deadlines[{k}]")


def read_problem(path: str | Path) -> Problem:
    """Read a JSON problem file, a Brandimarte .fjs file or a classical job-shop .jsp file (by extension)."""
    path = Path(path)
    if path.suffix.lower() == ".fjs":
        return read_fjs(path)
    if path.suffix.lower() == ".jsp":
        return read_jsp(path)
    try:
        d = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ProblemError(f"not valid JSON: {exc}", str(path)) from None
    return problem_from_dict(d)


def parse_fjs(text: str, name: str = "fjs") -> Problem:
    """Brandimarte .fjs: first line `jobs machines [avg]`; then one line per job: the number of
    operations, and for each operation the number of alternative machines k followed by k pairs
    `machine(1-based) time`. Machines become members m1..mM; job j's operations become a
    precedence chain j{j}o{o}."""
    toks = text.split()
    try:
        vals = [float(x) for x in toks]
    except ValueError:
        raise ProblemError("non-numeric token", name) from None
    if len(vals) < 2:
        raise ProblemError("header `jobs machines` missing", name)
    nj, nm = int(vals[0]), int(vals[1])
    lines = [ln.split() for ln in text.strip().splitlines()[1:] if ln.strip()]
    if len(lines) < nj:
        raise ProblemError(f"header says {nj} jobs, found {len(lines)} job lines", name)
    members = [f"m{k}" for k in range(1, nm + 1)]
    subtasks, prec = [], []
    for j in range(nj):
        row = [int(float(x)) for x in lines[j]]
        pos = 0
        nops = row[pos]; pos += 1
        prev = None
        for o in range(nops):
            k = row[pos]; pos += 1
            durs = {}
            for _ in range(k):
                mach, t = row[pos], row[pos + 1]; pos += 2
                if not 1 <= mach <= nm:
                    raise ProblemError(f"machine {mach} out of range 1..{nm}", f"{name} job {j + 1} op {o + 1}")
                durs[members[mach - 1]] = Duration(float(t), float(t), float(t))
            sid = f"j{j + 1}o{o + 1}"
            subtasks.append(Subtask(sid, durs))
            if prev is not None:
                prec.append(Precedence(prev, sid, 0.0))
            prev = sid
    return Problem(members=members, subtasks=subtasks, precedence=prec, name=name)


def parse_jsp(text: str, name: str = "jsp") -> Problem:
    """A classical job shop in the OR-Library / JSPLIB format: lines starting with '#' are comments; the
    first line `jobs machines`; then one line per job of `machine(0-based) time` pairs in the job's
    order. Machines become members m1..mM (each operation can be done by its machine only), job j's
    operations a precedence chain j{j}o{o}."""
    lines = [ln.split() for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    try:
        rows = [[int(x) for x in ln] for ln in lines]
    except ValueError:
        raise ProblemError("non-integer token", name) from None
    if not rows or len(rows[0]) < 2:
        raise ProblemError("header `jobs machines` missing", name)
    nj, nm = rows[0][0], rows[0][1]
    if len(rows) - 1 < nj:
        raise ProblemError(f"header says {nj} jobs, found {len(rows) - 1} job lines", name)
    members = [f"m{k}" for k in range(1, nm + 1)]
    subtasks, prec = [], []
    for j, row in enumerate(rows[1:nj + 1]):
        if len(row) % 2:
            raise ProblemError("a job line must hold machine-time pairs", f"{name} job {j + 1}")
        prev = None
        for o in range(len(row) // 2):
            mach, t = row[2 * o], row[2 * o + 1]
            if not 0 <= mach < nm:
                raise ProblemError(f"machine {mach} out of range 0..{nm - 1}", f"{name} job {j + 1} op {o + 1}")
            sid = f"j{j + 1}o{o + 1}"
            subtasks.append(Subtask(sid, {members[mach]: Duration(float(t), float(t), float(t))}))
            if prev is not None:
                prec.append(Precedence(prev, sid, 0.0))
            prev = sid
    return Problem(members=members, subtasks=subtasks, precedence=prec, name=name)


def read_jsp(path: str | Path) -> Problem:
    path = Path(path)
    return parse_jsp(path.read_text(), name=path.stem)


def read_fjs(path: str | Path) -> Problem:
    path = Path(path)
    return parse_fjs(path.read_text(), name=path.stem)
