"""``mixteam export STUDYDIR --format csv|parquet``: a lab study's data as tidy tables (one row per observation,
one column per variable) that pandas and R read as they are, in STUDYDIR/export/:

    participants   one row per participant: the condition order, where they are in the procedure
    sessions       one row per task session: its condition, outcome and the session's figures
    items          one row per questionnaire answer: raw value and score (reverse-scored items reversed)
    scales         one row per participant, step and scale: the mean of its scored items
    sagat          one row per SAGAT question and team member: response, correct set, eq. 1's score
    sa_scores      one row per SAGAT question (eq. 2: the team's score), "fig3" (1, 5, 9, 13: 001 Fig. 3) and
                   "total" (all five; empty when one is not scored)
    sagat_ratings  one row per Likert statement of 001 Table 1 rated during the freeze
    summary.html   the descriptives per condition (deploy/studies/lab_summary.py)

Every table has ``participant`` and ``simulated`` (a dry run's simulated participants, enrolled as S001...,
kept apart from people, P001..., in every table). What a simulated participant has no model for is empty with a
``note`` "not simulated", never invented. Notes are not exported: they are free text."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from protocols.sagat import LIKERT_STATEMENTS, TABLE_1

from . import lab_sagat
from .lab import LabStudy
from .lab_summary import write_summary
from .procedure import QuestionnaireStep, Session
from .questionnaires import scored

NOT_RATED = "not simulated: no ratings of Table 1's statements came with the answer"
TABLES = ("participants", "sessions", "items", "scales", "sagat", "sa_scores", "sagat_ratings")


def tables(study: LabStudy) -> dict[str, pd.DataFrame]:
    db, proc = study.db, study.proc
    people = {p["id"]: p for p in db.participants()}
    out: dict[str, list[dict]] = {t: [] for t in TABLES}
    for pid, p in people.items():
        plan = study.plan(pid)
        sim = bool(p["simulated"])
        who = {"participant": pid, "simulated": sim}
        out["participants"].append(who | {
            "enrolled_index": p["enrolled_index"], "design": proc.design.kind, "factor": proc.design.factor,
            "condition_order": " ".join(p["conditions"]), "status": p["status"], "step_index": p["step"],
            "steps": len(plan), "step": plan[p["step"]].key if p["step"] < len(plan) else ""})
        by_key = {s.key: s for s in plan}
        answers = db.answers(pid)
        for s in plan:
            if not isinstance(s.step, QuestionnaireStep):
                continue
            q = proc.questionnaires[s.step.questionnaire]
            given = {a["item"]: a for a in answers if a["step"] == s.key}
            per_scale: dict[str, list[float]] = {}
            for it in q.items:
                a = given.get(it.id)
                value = a["value"] if a else None
                score = scored(q, it.id, value)
                if it.scale:
                    per_scale.setdefault(it.scale, [])
                    if score is not None:
                        per_scale[it.scale].append(score)
                if a is None:
                    continue  # not answered (yet): no row; the scales say how many items they had
                out["items"].append(who | {
                    "step": s.key, "condition": s.condition, "questionnaire": q.id, "item": it.id, "kind": it.kind,
                    "scale": it.scale, "reverse": it.reverse, "placeholder": it.placeholder or q.placeholder,
                    "value": value, "score": score, "answered": a["answered"], "note": a.get("note") or ""})
            for scale, xs in per_scale.items():
                n = sum(1 for it in q.items if it.scale == scale)
                out["scales"].append(who | {"step": s.key, "condition": s.condition, "questionnaire": q.id,
                                            "scale": scale, "score": sum(xs) / len(xs) if xs else None,
                                            "items_answered": len(xs), "items": n})
        for r in db.sessions(pid):
            planned = by_key.get(r["step"])
            figures = (r["summary"] or {}).get("figures", {})
            out["sessions"].append(who | {
                "session": r["id"], "step": r["step"], "condition": r["condition"], "status": r["status"],
                "outcome": r["outcome"], "started": r["started"], "ended": r["ended"],
                "sagat": bool(planned and isinstance(planned.step, Session) and planned.step.sagat)}
                | {f"figure_{k}": v for k, v in sorted(figures.items())})
            probe = lab_sagat.probe(r["folder"]) if Path(r["folder"]).is_dir() else None
            if probe is None:
                continue
            at = who | {"session": r["id"], "condition": r["condition"], "scored_by": probe["scored_by"]}
            rows = lab_sagat.scores(probe)
            for row in rows:
                out["sagat"].append(at | {"question": row["question"], "agent": row["agent"],
                                          "response": " | ".join(row["response"]),
                                          "correct": None if row["correct"] is None else " | ".join(row["correct"]),
                                          "score": row["score"], "note": row["note"]})
            team: dict[int, int | None] = {}
            for q in sorted({row["question"] for row in rows}):
                qs = [row["score"] for row in rows if row["question"] == q]
                team[q] = None if any(x is None for x in qs) else sum(qs)  # eq. 2: the sum of eq. 1 over the members
                out["sa_scores"].append(at | {"question": str(q), "score": team[q]})
            # fig3: questions 1, 5, 9 and 13 (001 Fig. 3); total: all five, only when all five are scored
            for name, qs in (("fig3", (1, 5, 9, 13)), ("total", tuple(team))):
                vals = [team.get(q) for q in qs]
                out["sa_scores"].append(at | {"question": name, "score": None if None in vals else sum(vals)})
            # an answer without ratings (a simulated participant has no model for the statements): empty, marked
            ratings = probe["ratings"] or {q: None for q in LIKERT_STATEMENTS}
            for statement, value in sorted(ratings.items()):
                out["sagat_ratings"].append(at | {"statement": statement, "text": TABLE_1.get(statement, ""),
                                                  "value": value, "note": "" if value is not None else NOT_RATED})
    return {t: pd.DataFrame(rows, columns=None if rows else ["participant", "simulated"]) for t, rows in out.items()}


def export(folder: str | Path, fmt: str = "csv") -> list[Path]:
    if fmt not in ("csv", "parquet"):
        raise ValueError(f"--format is csv or parquet, not {fmt!r}")
    study = LabStudy(folder)
    target = study.folder / "export"
    target.mkdir(exist_ok=True)
    written = []
    data = tables(study)
    for name, df in data.items():
        path = target / f"{name}.{fmt}"
        if fmt == "csv":
            df.to_csv(path, index=False)
        else:
            try:
                df.to_parquet(path, index=False)
            except ImportError as e:
                raise ValueError(f"parquet needs pyarrow: pip install 'mixteam[lab]' ({e})") from None
        written.append(path)
    written.append(write_summary(data, target, study.proc.study.title or study.proc.study.name))
    return written


__all__ = ["tables", "export", "TABLES"]
