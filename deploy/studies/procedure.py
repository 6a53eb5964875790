"""A lab study's procedure as data: ordered steps (information and consent, a questionnaire, instructions or a
video, a timed memorisation, a task session with its team and condition, the SAGAT probe inside a session) and
the design that orders the conditions for each participant. Read from a study file (deploy/lab-study-*.toml),
checked on load; ``plan`` lays one participant's steps out in order.

Designs: ``permutations`` (000 IV.B: the six orders of patterns B, C, D, participants balanced across them),
``latin-square`` (a balanced Latin square, Williams' design: each condition once in each position and after
each other condition equally often; for three conditions its six rows are the six orders), ``between`` (004
IV.B, 001 6.2.1: one condition each, balanced across conditions). Participants are assigned in enrolment order,
block by block: within each block of as many participants as there are orders, the orders are shuffled with the
study's seed, so that a study stopped at any block's end is balanced."""
from __future__ import annotations

import itertools
import random
import tomllib
from pathlib import Path
from typing import Literal, Union

import msgspec

from deploy.team.paths import data_path

from .questionnaires import Questionnaire, QuestionnaireError, load_questionnaires, parse_questionnaires

FACTORS = ("pattern", "authority", "preference")  # what a condition sets in the team (teamfile.with_choices)


class ProcedureError(ValueError):
    """A study file that does not fit; the message says where and why."""


class _Step(msgspec.Struct, frozen=True, forbid_unknown_fields=True, tag_field="kind"):
    id: str
    title: str = ""


class Consent(_Step, tag="consent"):
    """Information and consent: the participant reads ``text`` and agrees (or does not: the procedure stops)."""
    text: str = ""
    agree: str = "I have read the information above and I agree to take part."
    placeholder: bool = False  # the text is not the study's approved one yet


class Info(_Step, tag="info"):
    text: str = ""
    placeholder: bool = False


class QuestionnaireStep(_Step, tag="questionnaire"):
    questionnaire: str = ""


class Instructions(_Step, tag="instructions"):
    """Instructions or a video (``video``: a file of STUDYDIR/media/ or a URL; 000 IV.D Step 3)."""
    text: str = ""
    video: str = ""
    placeholder: bool = False


class Memorise(_Step, tag="memorise"):
    """A sheet shown for ``seconds`` and then taken away (000 IV.B: a pattern memorised within 45 s).
    ``sheet`` may name the condition: "Pattern {condition}1"."""
    sheet: str = ""
    text: str = ""
    seconds: float = 45.0


class Sagat(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The SAGAT probe inside a session (001 3.1.3, 6.2.1: at about 200 s; Table 1 asked whole)."""
    at: float = 200.0  # simulated seconds into execution
    ends: bool = True  # 001 6.2.1: "the experiment concluded following administration of the questionnaire"


class Session(_Step, tag="session"):
    """A task session: the study's team file with the participant's member on the tablet page."""
    team: str = ""  # a team file (from the repository root, or absolute)
    participant: str = "subject"  # the team's member the person plays (its peer becomes a tablet)
    body: Literal["world", "nominal"] = "nominal"
    condition: str = ""  # a fixed condition (e.g. pattern "A" for 000's Task 0); "" = the design's
    sagat: Sagat | None = None
    clock: Literal["realtime", "fast"] = "realtime"
    speed: float = 1.0
    max_time: float | None = None
    secure: bool = True  # the team's router secured, the page logs in with the launcher's token


Simple = Union[Consent, Info, QuestionnaireStep, Instructions, Memorise, Session]


class Conditions(_Step, tag="conditions"):
    """Its steps once for each condition, in the participant's order."""
    steps: tuple[Simple, ...] = ()


Step = Union[Consent, Info, QuestionnaireStep, Instructions, Memorise, Session, Conditions]


class Design(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    kind: Literal["permutations", "latin-square", "between"]
    factor: Literal["pattern", "authority", "preference"]
    conditions: tuple[str, ...]


class StudyInfo(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str
    title: str = ""
    paper: str = ""
    seed: int = 1
    questionnaires: str = "deploy/questionnaires.toml"  # the questionnaires' file (the study may add its own)
    login_minutes: float = 15.0  # how long a login code shown by the console stays valid
    token_hours: float = 4.0  # how long a participant's page stays logged in


class LabStudy(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    study: StudyInfo
    design: Design
    steps: tuple[Step, ...]
    questionnaire: tuple[dict, ...] = ()  # the study's own questionnaires, as in deploy/questionnaires.toml


class Procedure(msgspec.Struct, frozen=True):
    """A study file, loaded and checked, with its questionnaires."""
    path: str
    study: StudyInfo
    design: Design
    steps: tuple[Step, ...]
    questionnaires: dict[str, Questionnaire]


class Planned(msgspec.Struct, frozen=True):
    """One step of one participant's procedure: its place, a key unique in the procedure, the condition."""
    index: int
    key: str
    step: Simple
    condition: str = ""


# --- the design ---------------------------------------------------------------------------------------------

def latin_square(conditions: tuple[str, ...]) -> list[tuple[str, ...]]:
    """Williams' balanced Latin square: rows 0, 1, n-1, 2, n-2, ... shifted; for an odd n the mirrored rows too."""
    n = len(conditions)
    first = [0]
    lo, hi = 1, n - 1
    while len(first) < n:
        first.append(lo)
        lo += 1
        if len(first) < n:
            first.append(hi)
            hi -= 1
    rows = [tuple(conditions[(c + r) % n] for c in first) for r in range(n)]
    if n % 2:
        rows += [tuple(reversed(r)) for r in rows]
    return rows


def orders(design: Design) -> list[tuple[str, ...]]:
    """Every order a participant may get."""
    c = design.conditions
    if design.kind == "permutations":
        return list(itertools.permutations(c))
    if design.kind == "latin-square":
        return latin_square(c)
    return [(x,) for x in c]


def order_for(design: Design, seed: int, index: int) -> tuple[str, ...]:
    """The condition order of the participant enrolled ``index``-th (0 first): block-randomised, balanced."""
    if index < 0:
        raise ProcedureError("an enrolment index is 0 or more")
    rows = orders(design)
    block, at = divmod(index, len(rows))
    shuffled = list(range(len(rows)))
    random.Random(f"{seed}:{block}").shuffle(shuffled)
    return rows[shuffled[at]]


# --- loading ------------------------------------------------------------------------------------------------

def _check(proc: Procedure) -> None:
    d = proc.design
    if not d.conditions or len(set(d.conditions)) != len(d.conditions):
        raise ProcedureError(f"{proc.path}: [design] conditions must be distinct and not empty")
    if d.kind == "permutations" and len(d.conditions) > 5:
        raise ProcedureError(f"{proc.path}: {len(d.conditions)} conditions have too many permutations; "
                             "use kind = \"latin-square\"")
    if not proc.steps:
        raise ProcedureError(f"{proc.path}: no [[steps]]")
    blocks = [s for s in proc.steps if isinstance(s, Conditions)]
    if len(blocks) != 1:
        raise ProcedureError(f"{proc.path}: exactly one step of kind \"conditions\" (the steps done once per "
                             f"condition); found {len(blocks)}")
    ids: list[str] = []
    for s in _walk(proc.steps):
        if not s.id or not s.id.replace("-", "").replace("_", "").isalnum():
            raise ProcedureError(f"{proc.path}: step id {s.id!r}: letters, digits, - and _ only")
        ids.append(s.id)
        if isinstance(s, QuestionnaireStep) and s.questionnaire not in proc.questionnaires:
            raise ProcedureError(f"{proc.path}: step {s.id!r} asks questionnaire {s.questionnaire!r}, which is "
                                 f"in none of the study's questionnaires ({', '.join(sorted(proc.questionnaires))})")
        if isinstance(s, Session):
            if not s.team or not data_path(s.team).is_file():
                raise ProcedureError(f"{proc.path}: step {s.id!r}: no team file {s.team!r}")
            if s.speed <= 0 or (s.max_time is not None and s.max_time <= 0):
                raise ProcedureError(f"{proc.path}: step {s.id!r}: speed and max_time are positive")
            if s.sagat is not None and s.sagat.at <= 0:
                raise ProcedureError(f"{proc.path}: step {s.id!r}: the SAGAT probe is some seconds into execution")
        if isinstance(s, Memorise) and not 0 < s.seconds <= 600:
            raise ProcedureError(f"{proc.path}: step {s.id!r}: seconds between 0 and 600")
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise ProcedureError(f"{proc.path}: step ids {', '.join(dup)} appear more than once")


def _walk(steps):
    for s in steps:
        yield s
        if isinstance(s, Conditions):
            yield from s.steps


def load_procedure(path: str | Path) -> Procedure:
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ProcedureError(f"{path}: {e}") from None
    try:
        f = msgspec.convert(raw, LabStudy)
    except msgspec.ValidationError as e:
        raise ProcedureError(f"{path}: {e}") from None
    try:
        qs = load_questionnaires(data_path(f.study.questionnaires)) if f.study.questionnaires else {}
        own = parse_questionnaires(list(f.questionnaire), str(path))
    except QuestionnaireError as e:
        raise ProcedureError(str(e)) from None
    clash = sorted(set(qs) & set(own))
    if clash:
        raise ProcedureError(f"{path}: questionnaires {', '.join(clash)} are defined in the study and in "
                             f"{f.study.questionnaires}")
    proc = Procedure(path=str(path), study=f.study, design=f.design, steps=f.steps, questionnaires={**qs, **own})
    _check(proc)
    return proc


def plan(proc: Procedure, order: tuple[str, ...]) -> list[Planned]:
    """One participant's steps in order, the conditions block laid out once per condition of ``order``."""
    out: list[Planned] = []
    for s in proc.steps:
        if isinstance(s, Conditions):
            for n, c in enumerate(order, 1):
                for inner in s.steps:
                    cond = inner.condition if isinstance(inner, Session) and inner.condition else c
                    out.append(Planned(len(out), f"{s.id}{n}-{inner.id}", inner, cond))
        else:
            cond = s.condition if isinstance(s, Session) else ""
            out.append(Planned(len(out), s.id, s, cond))
    return out


def sheet_text(step: Memorise, condition: str) -> str:
    return step.sheet.replace("{condition}", condition)


__all__ = ["Procedure", "ProcedureError", "Planned", "Design", "Consent", "Info", "QuestionnaireStep",
           "Instructions", "Memorise", "Session", "Sagat", "Conditions", "FACTORS", "load_procedure", "plan",
           "orders", "order_for", "latin_square", "sheet_text"]
