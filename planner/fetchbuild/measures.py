"""Objective measures of the fetch/build team (003 IV.I and V.F), from the executed record.

A record is a list of rows ``{"subtask", "member", "start", "finish"}`` (dicts, or objects with those
attributes such as the engine's ``Assignment``), in simulated seconds.

- assembly time: the last finish minus the first start (003 IV.I);
- rescheduling time (003 IV.I): the time to allocate before the work starts, in simulated seconds: from
  when the allocation began (the participant is asked, or the robot plans alone) to when the first
  schedule is in force. It holds the participant's decision time (manual / semi-autonomous, and a
  preference question), refused attempts included. Departure from 003: the robot's own allocating and
  scheduling takes no simulated time (the lockstep clock waits for the engine, so a record does not depend
  on the machine); its wall-clock seconds are reported apart (``planner_seconds``), as is replanning during
  execution (``replanning``), which 003's measure does not hold. The experimenter's typing is not modelled;
- idle time of a member: the periods within the assembly during which it was not working (003 IV.I);
- utilization of a member: its busy share of the assembly time (001 section 3.3.1);
- FIWA (Definition 1 of 003): the number of instances in which an agent is allocated either a subtask
  that depends on no other subtask, or both subtasks of a pair linked by precedence.
Pure functions: no I/O, no clock.
"""
from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence


def _rows(record: Iterable[Any]) -> list[dict]:
    out = []
    for r in record:
        if isinstance(r, Mapping):
            out.append({"subtask": r["subtask"], "member": r["member"], "start": r["start"], "finish": r.get("finish")})
        else:
            out.append({"subtask": r.subtask, "member": r.member, "start": r.start, "finish": getattr(r, "finish", None)})
    return out


def _done(record: Iterable[Any]) -> list[dict]:
    return [r for r in _rows(record) if r["start"] is not None and r["finish"] is not None]


def assembly_time(record: Iterable[Any]) -> float:
    """The time the last subtask was finished minus the time the first one was started (0 if none)."""
    rows = _done(record)
    if not rows:
        return 0.0
    return float(max(r["finish"] for r in rows) - min(r["start"] for r in rows))


def span(record: Iterable[Any]) -> tuple[float, float]:
    rows = _done(record)
    if not rows:
        return 0.0, 0.0
    return float(min(r["start"] for r in rows)), float(max(r["finish"] for r in rows))


def busy_time(record: Iterable[Any], member: str, window: tuple[float, float] | None = None) -> float:
    """Seconds ``member`` was working (the union of its subtasks' intervals) within ``window``."""
    rows = _done(record)
    lo, hi = window if window is not None else span(rows)
    iv = sorted((max(lo, r["start"]), min(hi, r["finish"])) for r in rows if r["member"] == member)
    total, cur_s, cur_f = 0.0, None, None
    for s, f in iv:
        if f <= s:
            continue
        if cur_f is None or s > cur_f:
            if cur_f is not None:
                total += cur_f - cur_s
            cur_s, cur_f = s, f
        else:
            cur_f = max(cur_f, f)
    if cur_f is not None:
        total += cur_f - cur_s
    return float(total)


def idle_time(record: Iterable[Any], members: Sequence[str]) -> dict[str, float]:
    """Per member: the assembly time minus the time it was working."""
    rows = _done(record)
    lo, hi = span(rows)
    return {m: round(float((hi - lo) - busy_time(rows, m, (lo, hi))), 9) for m in members}


def utilization(record: Iterable[Any], members: Sequence[str]) -> dict[str, float]:
    """Per member: the share of the assembly time it was working (0 when nothing was done)."""
    rows = _done(record)
    lo, hi = span(rows)
    if hi <= lo:
        return {m: 0.0 for m in members}
    return {m: round(busy_time(rows, m, (lo, hi)) / (hi - lo), 9) for m in members}


def rescheduling_time(began: float, scheduled: float) -> float:
    """003 IV.I in simulated seconds: from ``began`` (the allocation phase's start) to ``scheduled`` (the
    first schedule in force); 0 if the schedule came first."""
    return max(0.0, float(scheduled) - float(began))


def replanning(reschedules: Sequence[Mapping[str, Any]], planner_seconds: Iterable[float] = ()) -> dict[str, Any]:
    """Replanning during execution, apart from 003's rescheduling time: how many reschedules, how many
    unstarted subtasks they gave another member, and the engine's wall-clock seconds for them
    (``planner_seconds``: machine-dependent, never a figure of a lockstep record)."""
    return {"count": len(reschedules), "subtasks_moved": sum(len(r.get("moved", ())) for r in reschedules),
            "planner_seconds": float(sum(planner_seconds))}


def _pairs(precedence: Iterable[Any]) -> list[tuple[str, str]]:
    out = []
    for e in precedence:
        if isinstance(e, Mapping):
            out.append((e["before"], e["after"]))
        elif isinstance(e, tuple):
            out.append((e[0], e[1]))
        else:
            out.append((e.before, e.after))
    return out


def fiwa(allocation: Mapping[str, str] | Iterable[Any], precedence: Iterable[Any],
         members: Sequence[str] | None = None) -> dict[str, int]:
    """FIWA per agent (Definition 1 of 003).

    ``allocation`` maps subtask -> member (or is a record whose rows carry subtask and member);
    ``precedence`` lists the pairs (before, after) of the problem (Precedence structs, dicts or
    tuples). An agent scores one for every subtask allocated to it that has no predecessor, and one
    for every precedence pair whose two subtasks are both allocated to it."""
    alloc = dict(allocation) if isinstance(allocation, Mapping) else {r["subtask"]: r["member"]
                                                                     for r in _rows(allocation)}
    pairs = [(u, v) for u, v in _pairs(precedence) if u in alloc and v in alloc]
    has_pred = {v for _, v in pairs}
    names = list(members) if members is not None else sorted(set(alloc.values()))
    out = {m: 0 for m in names}
    for t, m in alloc.items():
        if t not in has_pred:
            out[m] = out.get(m, 0) + 1
    for u, v in pairs:
        if alloc[u] == alloc[v]:
            out[alloc[u]] = out.get(alloc[u], 0) + 1
    return out


def station_overlaps(record: Iterable[Any], resource_of: Mapping[str, str | None], tol: float = 1e-6) -> list[str]:
    """Pairs of subtasks at one station (resource) whose executions overlap in time."""
    rows = _done(record)
    by: dict[str, list[dict]] = {}
    for r in rows:
        res = resource_of.get(r["subtask"])
        if res is not None:
            by.setdefault(res, []).append(r)
    out = []
    for res, rs in by.items():
        rs.sort(key=lambda r: (r["start"], r["finish"]))
        for i, a in enumerate(rs):
            for b in rs[i + 1:]:
                if b["start"] < a["finish"] - tol:
                    out.append(f"{res}: {a['subtask']} ({a['member']}) and {b['subtask']} ({b['member']})")
    return out


def window_violations(record: Iterable[Any], windows: Iterable[Any], tol: float = 1e-6) -> list[str]:
    """Windows (from_start, to_finish, max) that the record breaks: a build finished more than ``max``
    after its fetch's start (eq. 9 of 003)."""
    rows = {r["subtask"]: r for r in _done(record)}
    out = []
    for w in windows:
        a, b, d = (w["from_start"], w["to_finish"], w["max"]) if isinstance(w, Mapping) else (w.from_start, w.to_finish, w.max)
        if a in rows and b in rows and rows[b]["finish"] - rows[a]["start"] > d + tol:
            out.append(f"{b} finished {rows[b]['finish'] - rows[a]['start']:g} s after {a} started (> {d:g})")
    return out


__all__ = ["assembly_time", "rescheduling_time", "replanning", "idle_time", "utilization", "busy_time", "fiwa", "span",
           "station_overlaps", "window_violations"]
