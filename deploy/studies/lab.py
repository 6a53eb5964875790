"""A lab study in its folder: the study file (copied in when the folder is made, so that the procedure cannot
change under its participants), its database, and each participant's place in the procedure. What the
participant's page and the experimenter's console do goes through here, checked: an answer only to the step
the participant is on, a step left only when its required answers are in."""
from __future__ import annotations

import shutil
import time
from pathlib import Path

from .labdb import LabError, StudyDB
from .procedure import (Consent, Info, Instructions, Memorise, Planned, Procedure, QuestionnaireStep, Session,
                        load_procedure, order_for, plan, sheet_text)
from .questionnaires import LABELS_001, QuestionnaireError, check_answer, missing, shown_text

STUDY_FILE = "study.toml"
CONSENT_ITEM = "agree"
NOT_SIMULATED = "not simulated: the persona has no model for this answer"


class LabStudy:
    def __init__(self, folder: str | Path, study_file: str | Path | None = None):
        self.folder = Path(folder)
        target = self.folder / STUDY_FILE
        if study_file is not None:
            if target.exists() and target.read_text() != Path(study_file).read_text():
                raise LabError(f"{self.folder} already holds a different study file; give a new folder, or leave "
                               "out --study to go on with the one it holds")
            self.folder.mkdir(parents=True, exist_ok=True)
            if not target.exists():
                shutil.copyfile(study_file, target)
        if not target.exists():
            raise LabError(f"{self.folder} is not a lab study folder (no {STUDY_FILE}); make one with "
                           "`mixteam console DIR --study deploy/lab-study-001.toml`")
        self.proc: Procedure = load_procedure(target)
        self.db = StudyDB(self.folder)
        self.sessions_dir = self.folder / "sessions"

    # --- participants -------------------------------------------------------------------------------------
    def enrol(self, simulated: bool = False) -> str:
        d, seed = self.proc.design, self.proc.study.seed
        return self.db.enrol(lambda i: order_for(d, seed, i), simulated)

    def next_order(self) -> tuple[str, ...]:
        """The condition order the next participant enrolled will get."""
        return order_for(self.proc.design, self.proc.study.seed, self.db.next_index())

    def plan(self, pid: str) -> list[Planned]:
        return plan(self.proc, tuple(self.db.participant(pid)["conditions"]))

    def current(self, pid: str) -> Planned | None:
        p = self.db.participant(pid)
        steps = self.plan(pid)
        return steps[p["step"]] if p["status"] == "active" and p["step"] < len(steps) else None

    def _at(self, pid: str, key: str) -> Planned:
        now = self.current(pid)
        if now is None:
            raise LabError(f"{pid} has no step open (the procedure is over)")
        if now.key != key:
            raise LabError(f"{pid} is on step {now.key!r}, not {key!r} (the page is out of date: reload it)")
        return now

    # --- the page's view ----------------------------------------------------------------------------------
    def view(self, pid: str) -> dict:
        """What the participant's page shows now (JSON)."""
        p = self.db.participant(pid)
        steps = self.plan(pid)
        now = self.current(pid)
        base = {"participant": pid, "index": p["step"], "steps": len(steps), "status": p["status"]}
        if now is None:
            return base | {"kind": "done", "title": "Thank you",
                           "text": "The study is over for you. Thank you for taking part."
                           if p["status"] != "declined" else "You did not consent: the study ends here. Thank you."}
        s = now.step
        begun = {r["step"]: r for r in self.db.steps(pid)}
        if now.key not in begun:  # written once: a page polls this view
            self.db.step_started(pid, now.key)
            begun = {r["step"]: r for r in self.db.steps(pid)}
        answers = {a["item"]: a["value"] for a in self.db.answers(pid, now.key)}
        out = base | {"kind": type(s).__struct_config__.tag, "key": now.key, "title": s.title,
                      "condition": now.condition}
        if isinstance(s, (Consent, Info, Instructions)):
            out["text"] = shown_text(s.text, s.placeholder)
            out["placeholder"] = s.placeholder
        if isinstance(s, Consent):
            out["agree"] = s.agree
            out["answers"] = answers
        if isinstance(s, Instructions):
            out["video"] = s.video
        if isinstance(s, Memorise):
            started = begun[now.key]["started"]
            out |= {"sheet": sheet_text(s, now.condition), "text": s.text, "seconds": s.seconds,
                    "left": max(0.0, s.seconds - (time.time() - started))}
        if isinstance(s, QuestionnaireStep):
            q = self.proc.questionnaires[s.questionnaire]
            out |= {"questionnaire": q.id, "title": s.title or q.title,
                    "instructions": shown_text(q.instructions, q.placeholder) if q.instructions else
                    ("[placeholder] these are not the published items" if q.placeholder else ""),
                    "labels": list(q.scale_labels), "answers": answers,
                    "items": [{"id": it.id, "text": shown_text(it.text, it.placeholder or q.placeholder),
                               "kind": it.kind, "required": it.required, "options": list(it.options),
                               "placeholder": it.placeholder or q.placeholder} for it in q.items]}
        if isinstance(s, Session):
            sessions = [r for r in self.db.sessions(pid) if r["step"] == now.key]
            last = sessions[-1] if sessions else None
            out |= {"session": {"status": last["status"] if last else "not started",
                                "id": last["id"] if last else None},
                    "sagat": s.sagat is not None, "likert_labels": list(LABELS_001)}
        return out

    # --- what the page sends ------------------------------------------------------------------------------
    def answer(self, pid: str, key: str, item: str, value) -> str | None:
        """Store one answer at once (committed before this returns); returns it as stored."""
        now = self._at(pid, key)
        s = now.step
        if isinstance(s, Consent):
            if item != CONSENT_ITEM or value not in ("yes", "no"):
                raise LabError("consent is answered 'yes' or 'no'")
            self.db.answer(pid, key, "consent", CONSENT_ITEM, value)
            return value
        if not isinstance(s, QuestionnaireStep):
            raise LabError(f"step {key!r} asks no questions")
        q = self.proc.questionnaires[s.questionnaire]
        try:
            stored = check_answer(q, item, value)
        except QuestionnaireError as e:
            raise LabError(str(e)) from None
        self.db.answer(pid, key, q.id, item, stored)
        return stored

    def skip_simulated(self, pid: str, key: str) -> None:
        """A dry run's step without a model of the answers (a simulated participant's questionnaire, consent,
        reading, memorising): every item left empty and marked NOT_SIMULATED, and on to the next step."""
        if not self.db.participant(pid)["simulated"]:
            raise LabError(f"{pid} is a person: only a simulated participant's steps are skipped")
        now = self._at(pid, key)
        s = now.step
        if isinstance(s, Session):
            raise LabError("a session is run, not skipped")
        if isinstance(s, Consent):
            self.db.answer(pid, key, "consent", CONSENT_ITEM, None, NOT_SIMULATED)
        if isinstance(s, QuestionnaireStep):
            q = self.proc.questionnaires[s.questionnaire]
            for it in q.items:
                self.db.answer(pid, key, q.id, it.id, None, NOT_SIMULATED)
        self.db.step_finished(pid, key, "not simulated")
        nxt = now.index + 1
        self.db.set_step(pid, nxt, "done" if nxt >= len(self.plan(pid)) else "active")

    def advance(self, pid: str, key: str) -> dict:
        """Leave step ``key`` for the next one, if its answers are in; returns the new view."""
        now = self._at(pid, key)
        s = now.step
        answers = {a["item"]: a["value"] for a in self.db.answers(pid, key)}
        status = "active"
        if isinstance(s, Consent):
            given = answers.get(CONSENT_ITEM)
            if given is None:
                raise LabError("tick whether you agree to take part")
            status = "active" if given == "yes" else "declined"
        elif isinstance(s, QuestionnaireStep):
            gaps = missing(self.proc.questionnaires[s.questionnaire], answers)
            if gaps:
                raise LabError(f"please answer every question marked required: {', '.join(gaps)} not answered")
        elif isinstance(s, Memorise):
            started = next(r["started"] for r in self.db.steps(pid) if r["step"] == key)
            if time.time() - started < s.seconds - 0.5:
                raise LabError("the sheet's time is not over yet")
        elif isinstance(s, Session):
            done = [r for r in self.db.sessions(pid) if r["step"] == key and r["status"] == "ended"]
            if not done:
                raise LabError("the session has not ended yet")
        self.db.step_finished(pid, key, status if status != "active" else "done")
        steps = self.plan(pid)
        nxt = now.index + 1
        self.db.set_step(pid, nxt, status if status == "declined" else ("done" if nxt >= len(steps) else "active"))
        return self.view(pid)


__all__ = ["LabStudy", "LabError", "STUDY_FILE", "CONSENT_ITEM"]
