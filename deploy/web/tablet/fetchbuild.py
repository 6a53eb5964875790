"""What the fetch/build tablet shows and sends (001 sections 3.1 and 5.1, 003 III.A and IV.F).

The allocation screen of manual and semi-autonomous authority: every subtask with each capable member's
expected time, who does it (manual: the participant picks a member for every subtask; semi: the subtasks
the participant does itself, the planner allocates the rest), and the decision time counted from the
planner's request (simulated seconds, the clock's). The dispatch of each of the participant's subtasks
(its start window; start, finished), and the SAGAT probe's questionnaire when the planner freezes the
session: 001 Table 1 whole, its objective questions (1, 5, 9, 13, 17: a task set per member, on Table 2's
task labels) and the Likert statements paired with them (2-4, 6-8, 10-12, 14-16, 18-20: each rated, on the
five-point format of section 3.1.3). While frozen the view carries nothing of the team's state (no schedule,
no dispatch, no allocation): SAGAT blanks the displays (001 section 3.1.3, after Endsley 1988)."""
from __future__ import annotations

from typing import Any

from protocols import sagat as SA
from protocols.messages import (AllocationChoice, AllocationRequest, Dispatch, SagatAnswer, SagatFreeze,
                                SagatRating, SagatResponse, Schedule)

from .kitting import FrameError

QUESTIONS = SA.TABLE_1  # 001 Table 1, the paper's words (protocols.sagat)


class FetchBuildState:
    """The participant's side of the fetch/build team, as the tablet holds it."""

    def __init__(self, member: str, world_body: bool = False):
        self.member = member
        self.world_body = world_body  # the person's avatar in the world does the work: the world says when it ends
        self.request: AllocationRequest | None = None
        self.asked_at = 0.0
        self.answered: int | None = None  # the attempt answered last
        self.dispatch: dict[str, dict] = {}  # subtask -> {earliest, latest, state, started, finished}
        self.freeze: SagatFreeze | None = None
        self.answered_freeze: float | None = None
        self.schedule: Schedule | None = None
        self.subtasks: list[str] = []

    # --- what the planner says ---------------------------------------------------------------------
    def on_request(self, req: AllocationRequest, now: float) -> None:
        self.request, self.asked_at = req, now
        self.subtasks = [str(i.subtask) for i in req.items] or self.subtasks

    def on_dispatch(self, d: Dispatch) -> None:
        entry = self.dispatch.setdefault(str(d.subtask), {"state": "dispatched", "started": None, "finished": None})
        entry.update(earliest=round(d.earliest_start, 1), latest=round(d.latest_start, 1))

    def on_freeze(self, f: SagatFreeze) -> None:
        self.freeze = f

    # --- what the page sends -------------------------------------------------------------------------
    def allocation(self, frame: dict, now: float) -> AllocationChoice:
        req = self.request
        if req is None or self.answered == req.attempt:
            raise FrameError("no allocation is asked for now")
        assignments = frame.get("assignments")
        if not isinstance(assignments, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                         for k, v in assignments.items()):
            raise FrameError("'assignments' must map subtask ids to member names")
        items = {str(i.subtask): {d.member for d in i.durations} for i in req.items}
        for sid, m in assignments.items():
            if sid not in items:
                raise FrameError(f"unknown subtask {sid!r}")
            if m not in items[sid]:
                raise FrameError(f"{m} cannot do {sid} (capable: {', '.join(sorted(items[sid]))})")
        if req.mode == "semi" and any(m != self.member for m in assignments.values()):
            raise FrameError("semi-autonomous: pick only the subtasks you do yourself; the robot allocates the rest")
        if req.mode == "manual" and set(assignments) != set(items):
            missing = sorted(set(items) - set(assignments))
            raise FrameError(f"manual allocation: every subtask needs a member; missing {', '.join(missing)}")
        prefers = frame.get("prefers")
        if prefers not in (None, "fetch", "build"):
            raise FrameError("'prefers' is fetch or build")
        if req.mode == "preference" and prefers is None:
            raise FrameError("say whether you prefer to fetch or to build")
        self.answered = req.attempt
        return AllocationChoice(member=self.member, mode=req.mode, assignments=dict(assignments), prefers=prefers,
                                decision_seconds=max(0.0, now - self.asked_at), attempt=req.attempt)

    def sagat(self, frame: dict) -> SagatAnswer:
        f = self.freeze
        if f is None or self.answered_freeze == f.at:
            raise FrameError("no SAGAT probe is open")
        raw = frame.get("responses")
        if not isinstance(raw, list):
            raise FrameError("'responses' must be a list of {question, agent, tasks}")
        out = []
        for r in raw:
            if not isinstance(r, dict) or r.get("question") not in f.questions or not isinstance(r.get("agent"), str) \
                    or not isinstance(r.get("tasks", []), list):
                raise FrameError(f"a response must be {{question: one of {list(f.questions)}, agent, tasks: [...]}}")
            out.append(SagatResponse(question=r["question"], agent=r["agent"], tasks=tuple(str(t) for t in r.get("tasks", []))))
        raw = frame.get("ratings", [])
        if not isinstance(raw, list):
            raise FrameError("'ratings' must be a list of {question, value}")
        ratings: dict[int, int] = {}
        for r in raw:
            if not isinstance(r, dict) or r.get("question") not in f.statements or type(r.get("value")) is not int \
                    or not 1 <= r["value"] <= 5 or r["question"] in ratings:
                raise FrameError(f"a rating must be {{question: one of {list(f.statements)}, value: 1-5}}, once each")
            ratings[r["question"]] = r["value"]
        missing = [q for q in f.statements if q not in ratings]  # the paper's participants rated every statement
        if missing:
            raise FrameError(f"rate every statement of Table 1: {', '.join(map(str, missing))} not rated")
        self.answered_freeze = f.at
        return SagatAnswer(member=self.member, at=f.at, responses=tuple(out),
                           ratings=tuple(SagatRating(question=q, value=v) for q, v in sorted(ratings.items())))

    def work(self, frame: dict) -> tuple[str, str]:
        """``{"type": "start"|"finish", "subtask": "fetch3"}`` -> (what, subtask), checked against dispatch."""
        sid = frame.get("subtask")
        if not isinstance(sid, str) or sid not in self.dispatch:
            raise FrameError(f"{sid!r} was not dispatched to {self.member}")
        entry = self.dispatch[sid]
        what = frame["type"]
        if what == "start" and entry["state"] != "dispatched":
            raise FrameError(f"{sid} is {entry['state']} already")
        if what == "finish" and entry["state"] != "started":
            raise FrameError(f"{sid} has not started" if entry["state"] == "dispatched" else f"{sid} is {entry['state']}")
        return what, sid

    # --- the page's state ----------------------------------------------------------------------------
    def view(self, now: float) -> dict[str, Any]:
        req = self.request
        alloc = None
        if req is not None and self.answered != req.attempt:
            alloc = {"mode": req.mode, "attempt": req.attempt, "note": req.note, "members": list(req.members),
                     "asked_at": round(self.asked_at, 1), "decision_s": round(max(0.0, now - self.asked_at), 1),
                     "items": [{"subtask": str(i.subtask), "kind": i.kind,
                                "durations": {d.member: round(d.expected, 1) for d in i.durations}} for i in req.items]}
        sagat = None
        if self.freeze is not None and self.answered_freeze != self.freeze.at:
            f = self.freeze
            asked = set(f.questions) | set(f.statements)
            sagat = {"at": f.at, "members": list(f.members),
                     "tasks": [{"id": t, "label": SA.paper_label(t)} for t in self.subtasks],
                     "questions": [{"question": q, "text": QUESTIONS.get(q, "")} for q in f.questions],
                     "statements": [{"question": q, "text": QUESTIONS.get(q, "")} for q in f.statements],
                     "sections": [{"title": title, "items": [n for n in items if n in asked]}
                                  for title, items in SA.SECTIONS if any(n in asked for n in items)],
                     "scale": list(SA.LIKERT_LABELS)}
            # SAGAT blanks the displays: nothing of the team's state while frozen
            return {"scenario": "fetchbuild", "time": round(now, 2), "member": self.member, "allocation": None,
                    "dispatch": [], "sagat": sagat, "schedule": [], "world_body": self.world_body}
        sched = [] if self.schedule is None else [
            {"subtask": str(e.subtask), "member": e.member, "start": round(e.start, 1), "finish": round(e.finish, 1)}
            for e in sorted(self.schedule.entries, key=lambda e: e.start)]
        mine = [{"subtask": sid, **e} for sid, e in self.dispatch.items()]
        return {"scenario": "fetchbuild", "time": round(now, 2), "member": self.member, "allocation": alloc,
                "dispatch": mine, "sagat": sagat, "schedule": sched, "world_body": self.world_body}
