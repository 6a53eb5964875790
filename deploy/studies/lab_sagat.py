"""A session's SAGAT probe from its run folder: the participant's answers to 001 Table 1 and the SA score of
eqs. 1-2. When the planner scored the probe (a session that ran to its end has ``sagat`` in summary.json) its
truth is taken; a session the experimenter concluded after the probe (001 6.2.1: "the experiment concluded
following administration of the questionnaire") has none, so the truth of questions 1, 5, 9 and 13 is taken
from the recording as the planner takes it (``protocols.sagat.truth`` over the members' acknowledged starts and
finishes and the schedule in force at the freeze). Question 17 needs the planner's schedule of the rest without
the robot: without the planner's truth it is reported "not scored", never guessed."""
from __future__ import annotations

import json
import sqlite3
from pathlib import Path

from protocols import sagat as SA

NOT_SCORED = "not scored: the session ended before the planner scored the probe (question 17 needs its schedule)"


def _messages(db: Path, kinds: tuple[str, ...]) -> list[tuple[float, str, dict]]:
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        marks = ",".join("?" * len(kinds))
        return [(t, k, json.loads(b)) for t, k, b in
                con.execute(f"SELECT time, kind, body FROM messages WHERE kind IN ({marks}) ORDER BY time, id", kinds)]
    finally:
        con.close()


def _labelled(d: dict) -> dict[str, list[str]]:
    return {a: sorted(SA.paper_label(t) for t in ts) for a, ts in d.items()}


def probe(run: str | Path) -> dict | None:
    """{at, members, responses, ratings, truth, scored_by} with task sets in Table 2's labels, or None when the
    session had no SAGAT answer. ``truth`` holds the questions that can be scored."""
    run = Path(run)
    db = run / "session.sqlite"
    if not db.exists():
        return None
    rows = _messages(db, ("sagat_freeze", "sagat_answer", "ack_start", "ack_finish", "schedule"))
    freezes = [b for _, k, b in rows if k == "sagat_freeze"]
    answers = [b for _, k, b in rows if k == "sagat_answer"]
    if not freezes or not answers:
        return None
    f, a = freezes[-1], answers[-1]
    responses: dict[int, dict[str, set[str]]] = {}
    for r in a.get("responses", []):
        responses.setdefault(int(r["question"]), {}).setdefault(r["agent"], set()).update(r.get("tasks", []))
    out = {"at": f["at"], "members": list(f.get("members", [])),
           "responses": {q: _labelled(v) for q, v in responses.items()},
           "ratings": {int(r["question"]): int(r["value"]) for r in a.get("ratings", [])}}
    summary = run / "summary.json"
    planner = json.loads(summary.read_text()).get("sagat", {}) if summary.exists() else {}
    if "truth" in planner and "score" in planner:
        out["truth"] = {int(q): {m: list(ts) for m, ts in v.items()} for q, v in planner["truth"].items()}
        out["scored_by"] = "planner"
        return out
    at = float(f["at"])
    started: dict[str, dict] = {}
    planned: dict[str, str] = {}
    for t, k, b in rows:
        if t > at and k != "ack_finish":
            continue
        if k == "schedule":
            planned = {e["subtask"]: e["member"] for e in b.get("entries", [])}
        elif k == "ack_start":
            started.setdefault(b["subtask"], {"subtask": b["subtask"], "member": b["member"], "start": t,
                                              "finish": None})
        elif k == "ack_finish" and b.get("ok", True) and b["subtask"] in started and t <= at:
            started[b["subtask"]]["finish"] = t
    truth = SA.truth(list(started.values()), planned, at, out["members"], None)
    out["truth"] = {q: _labelled(v) for q, v in truth.items()}
    out["scored_by"] = "recording"
    return out


def scores(p: dict) -> list[dict]:
    """Eq. 1 for every member and scored question: {question, agent, response, correct, score}."""
    rows = []
    for q in SA.QUESTIONS:
        for agent in p["members"]:
            resp = sorted(p["responses"].get(q, {}).get(agent, []))
            if q not in p["truth"]:
                rows.append({"question": q, "agent": agent, "response": resp, "correct": None, "score": None,
                             "note": NOT_SCORED})
                continue
            correct = sorted(p["truth"][q].get(agent, []))
            rows.append({"question": q, "agent": agent, "response": resp, "correct": correct,
                         "score": SA.agent_score(resp, correct), "note": ""})
    return rows


__all__ = ["probe", "scores", "NOT_SCORED"]
