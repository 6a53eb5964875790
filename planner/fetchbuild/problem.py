"""The team's problem before it is solved (the problem class of 001 eqs. 3-13, 003 eqs. 1-12): the
transforms the planner applies to the problem file's subtasks.

- ``prefetched``: kits the scenario says are fetched before the session lose their fetch subtask, and
  every precedence, window (003 eq. 9) and deadline that names it;
- ``with_robot_seconds``: the PR2's fetch times as the world's motions give them (the launcher computes
  them from the lab), bounded [s, ceil(s)] because the clock ticks in whole seconds;
- ``with_handoff``: every subtask planned longer by the dispatch latency (and a world body's lag);
- ``starting_problem``: nothing released before dispatch can first reach a member.
Pure functions of their arguments; ``load_problem`` reads the file it is given.
"""
from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import msgspec

from planner.engine import Duration, Problem, read_problem


def fetch_ids(kits: Iterable[str | int]) -> set[str]:
    """Kit numbers or subtask ids as fetch subtask ids: ``4`` and ``"fetch4"`` -> ``"fetch4"``."""
    return {str(k) if str(k).startswith("fetch") else f"fetch{k}" for k in kits}


def prefetched(p: Problem, fetched: set[str]) -> Problem:
    """``p`` without the fetches in ``fetched`` (ValueError for one the problem does not have)."""
    if not fetched:
        return p
    unknown = fetched - {t.id for t in p.subtasks}
    if unknown:
        raise ValueError(f"prefetched: unknown subtasks {sorted(unknown)}")
    return msgspec.structs.replace(
        p, subtasks=[t for t in p.subtasks if t.id not in fetched],
        precedence=[e for e in p.precedence if e.before not in fetched and e.after not in fetched],
        windows=[w for w in p.windows if w.from_start not in fetched and w.to_finish not in fetched],
        deadlines=[d for d in p.deadlines if d.subtask not in fetched])


def with_robot_seconds(p: Problem, robot: str, seconds: dict[str, float]) -> Problem:
    """The robot's duration of each subtask in ``seconds`` (subtask id -> s) as [s, ceil(s)], expected
    ceil(s): the clock ticks in whole seconds, so the robot's done report comes at the next one."""
    subs = []
    for t in p.subtasks:
        if robot in t.durations and t.id in seconds:
            s = float(seconds[t.id])
            up = float(math.ceil(s - 1e-9))
            t = msgspec.structs.replace(t, durations={**t.durations, robot: Duration(s, up, up)})
        subs.append(t)
    return msgspec.structs.replace(p, subtasks=subs)


def with_handoff(p: Problem, handoff: float, slack: float = 0.0) -> Problem:
    """Every subtask planned ``handoff`` seconds longer (expected and upper bound: the time from a member's
    finish to the next start it enables, through the planner's dispatch) and ``slack`` more upper bound
    (a world body's start and end lag a tick each)."""
    if handoff <= 0 and slack <= 0:
        return p
    return msgspec.structs.replace(p, subtasks=[msgspec.structs.replace(t, durations={
        m: Duration(d.lb, d.ub + handoff + slack, d.expected + handoff) for m, d in t.durations.items()})
        for t in p.subtasks])


def starting_problem(base: Problem, release: float, handoff: float, slack: float) -> Problem:
    """``base`` with the handoff and slack of ``with_handoff`` and every subtask released at ``release``
    at the earliest (when dispatch can first reach a member)."""
    p = with_handoff(base, handoff, slack)
    return msgspec.structs.replace(p, subtasks=[msgspec.structs.replace(t, release=max(t.release, release))
                                                for t in p.subtasks])


def load_problem(path: str | Path, robot: str, fetched: set[str] = frozenset(),
                 robot_seconds: dict[str, float] | None = None) -> Problem:
    """The team's base problem: the file at ``path`` without the ``fetched`` kits' fetches, with the
    robot's times from ``robot_seconds`` where given."""
    if not str(path):
        raise ValueError("the fetch/build planner needs params.problem: the team's problem file "
                         "(deploy/problems/fetchbuild.json)")
    if not Path(path).is_file():
        raise FileNotFoundError(f"the fetch/build planner's problem file {str(path)!r} does not exist")
    p = prefetched(read_problem(path), set(fetched))
    return with_robot_seconds(p, robot, robot_seconds) if robot_seconds else p


__all__ = ["fetch_ids", "prefetched", "with_robot_seconds", "with_handoff", "starting_problem", "load_problem"]
