"""The SAGAT probe of 001 section 3.1.3: the truth of the objective questions of Table 1 at the
freeze time, taken from the recorded state, and the SA score of eqs. 1-2.

Questions (each answered as a set of tasks per team member):
  1  What is each team member currently doing?
  5  Which task did each team member last complete prior to the current task?
  9  Which tasks has each team member completed? (the order is asked for, but eq. 1 scores sets)
  13 Which tasks will each team member complete in the future?
  17 Who would complete the remaining tasks if the robot co-leader were no longer available?

The Likert statements paired with them (2-4, 6-8, 10-12, 14-16, 18-20; ``TABLE_1``, rated on
``LIKERT_LABELS``) are asked too but not scored: eqs. 1-2 are over the objective questions only.

SA score for agent a (eq. 1) = |S_response^a \\ S_correct^a| + |S_correct^a \\ S_response^a|;
for the team (eq. 2) the sum over agents. Zero is perfect. Pure functions.
"""
from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

QUESTIONS = (1, 5, 9, 13, 17)
LIKERT_STATEMENTS = (2, 3, 4, 6, 7, 8, 10, 11, 12, 14, 15, 16, 18, 19, 20)

# 001 Table 1 as the paper gives it (shared/papers/001, the text extraction of Table 1). The extraction is clean
# here but for the italics of the instructions of questions 1, 5 and 13, which it gives as <i>...</i> markup:
# taken out. "human or robot co-leader" is the paper's: its co-leader was a human or the robot by condition.
TABLE_1 = {
    1: "What is each team member currently doing? (Circle nothing if the team member is idle.)",
    2: "I am aware of what the robot co-leader is doing.",
    3: "I am aware of what the human assistant is doing.",
    4: "I am aware of what I am doing.",
    5: "Which task did each team member last complete prior to the current task? (Circle nothing if the team "
       "member has not yet completed a task.)",
    6: "I am aware of which task the robot co-leader just did.",
    7: "I am aware of which task the human assistant just did.",
    8: "I am aware of what I just did.",
    9: "Please list tasks each team member has completed. List the tasks in the order in which they were "
       "completed by writing 1 for the first task, 2 for the second task, and so forth.",
    10: "I am aware of which tasks the human or robot co-leader has completed.",
    11: "I am aware of which tasks the human assistant has completed.",
    12: "I am aware of which tasks I have completed.",
    13: "Which tasks will each team member complete in the future? (Circle one task in each row to show which "
        "team member will complete which task in the future.)",
    14: "I am aware of which tasks the human or robot co-leader will do in the future.",
    15: "I am aware of which tasks the human assistant will do in the future.",
    16: "I am aware of which tasks I will do in the future.",
    17: "Given the work that has already been completed, who do you think will complete the remaining tasks if "
        "the human or robot co-leader was no longer available?",
    18: "I am aware of the team’s schedule.",
    19: "If I had to produce a new schedule for the team, I would know enough.",
    20: "If I had to produce a new schedule for the team, I would do a good job.",
}
# Table 1's headings, each an objective question and the statements paired with it.
SECTIONS = (("Current actions", (1, 2, 3, 4)), ("Preceding action", (5, 6, 7, 8)), ("Past schedule", (9, 10, 11, 12)),
            ("Future schedule", (13, 14, 15, 16)), ("Dynamic rescheduling", (17, 18, 19, 20)))
# The five-point Likert format of 001 section 3.1.3 and Table 1's caption, rated 1..5 in this order.
LIKERT_LABELS = ("strongly disagree", "weakly disagree", "neutral", "weakly agree", "strongly agree")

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


__all__ = ["QUESTIONS", "LIKERT_STATEMENTS", "TABLE_1", "SECTIONS", "LIKERT_LABELS", "KIT_LETTERS", "paper_label", "agent_score", "team_score", "sa_score", "truth"]
