"""The SAGAT probe of 001 section 3.1.3: the truth of the objective questions of Table 1 at the
freeze time, taken from the recorded state, and the SA score of eqs. 1-2.

Questions (each answered as a set of tasks per team member):
  1  What is each team member currently doing?
  5  Which task did each team member last complete prior to the current task?
  9  Which tasks has each team member completed? (the order is asked for, but eq. 1 scores sets)
  13 Which tasks will each team member complete in the future?
  17 Who would complete the remaining tasks if the robot co-leader were no longer available?

SA score for agent a (eq. 1) = |S_response^a \\ S_correct^a| + |S_correct^a \\ S_response^a|;
for the team (eq. 2) the sum over agents. Zero is perfect. Pure functions.
"""
from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

QUESTIONS = (1, 5, 9, 13, 17)

# Kit numbers of deploy/problems/fetchbuild.json and the letters of 001's Table 2 (C1 before C2).
KIT_LETTERS = {1: "A", 2: "B", 3: "C1", 4: "C2", 5: "D", 6: "E", 7: "F", 8: "G"}

Answers = Mapping[str, Iterable[str]]  # agent -> tasks


def paper_label(subtask: str) -> str:
    """``fetch2`` -> ``Fetch B`` (the response form of Table 2); other names unchanged."""
    for kind in ("fetch", "build"):
        if subtask.startswith(kind) and subtask[len(kind):].isdigit():
            n = int(subtask[len(kind):])
            if n in KIT_LETTERS:
                return f"{kind.capitalize()} {KIT_LETTERS[n]}"
    return subtask


def agent_score(response: Iterable[str], correct: Iterable[str]) -> int:
    """Eq. 1: false positives plus false negatives."""
    r, c = set(response), set(correct)
    return len(r - c) + len(c - r)


def team_score(response: Answers, correct: Answers, agents: Sequence[str] | None = None) -> int:
    """Eq. 2: the sum of eq. 1 over the agents (those of either side unless ``agents`` is given)."""
    names = list(agents) if agents is not None else sorted(set(response) | set(correct))
    return sum(agent_score(response.get(a, ()), correct.get(a, ())) for a in names)


def sa_score(responses: Mapping[int, Answers], truth: Mapping[int, Answers],
             agents: Sequence[str] | None = None) -> tuple[int, dict[int, int]]:
    """The SA score summed over the questions asked, and the score of each question. A question with
    no response counts every correct task as missed."""
    per = {q: team_score(responses.get(q, {}), truth[q], agents) for q in truth}
    return sum(per.values()), per


def _rows(record: Iterable[Any]) -> list[dict]:
    out = []
    for r in record:
        if isinstance(r, Mapping):
            out.append(dict(r))
        else:
            out.append({"subtask": r.subtask, "member": r.member, "start": r.start, "finish": getattr(r, "finish", None)})
    return out


def truth(record: Iterable[Any], planned: Mapping[str, str], at: float, agents: Sequence[str],
          without_robot: Mapping[str, str] | None = None) -> dict[int, dict[str, set[str]]]:
    """The correct answers at the freeze time ``at``.

    ``record``: executed rows (``finish`` None or later than ``at`` while running; rows starting after
    ``at`` are ignored); ``planned``: subtask -> member of the schedule in force at ``at``;
    ``without_robot``: subtask -> member of the remaining subtasks in a schedule of the team without the
    robot (question 17; left out when None)."""
    rows = [r for r in _rows(record) if r["start"] is not None and r["start"] <= at]
    done = [r for r in rows if r.get("finish") is not None and r["finish"] <= at]
    running = [r for r in rows if r.get("finish") is None or r["finish"] > at]
    started = {r["subtask"] for r in rows}
    t: dict[int, dict[str, set[str]]] = {q: {a: set() for a in agents} for q in QUESTIONS}
    for r in running:
        t[1].setdefault(r["member"], set()).add(r["subtask"])
    for a in agents:
        mine = sorted((r for r in done if r["member"] == a), key=lambda r: (r["finish"], r["start"]))
        if mine:
            t[5][a].add(mine[-1]["subtask"])
        t[9][a] = {r["subtask"] for r in mine}
    for s, m in planned.items():
        if s not in started:
            t[13].setdefault(m, set()).add(s)
    if without_robot is None:
        del t[17]
    else:
        for s, m in without_robot.items():
            if s not in started:
                t[17].setdefault(m, set()).add(s)
    return t


__all__ = ["QUESTIONS", "KIT_LETTERS", "paper_label", "agent_score", "team_score", "sa_score", "truth"]
