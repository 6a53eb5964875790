"""Questionnaires as data: items with their response format, the papers' five-point labels, reverse-scored
items, required or not, and the scale each item counts to. Loaded from TOML (deploy/questionnaires.toml holds
the papers'), checked on load; a bad file gets an error that names the questionnaire and the item.

Texts are the papers' where a paper prints them (001 Tables 3-4, 004 section IV.B); a published instrument the
papers only name (000's Muir trust questionnaire, UEQ-S, NASA-TLX) is entered as a placeholder, marked
``placeholder = true``, and the page says so to the participant and the export to the analyst."""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Literal

import msgspec

# 001 section 3.1.3 and Table 1's caption: the Likert response format of 001's questionnaires
LABELS_001 = ("strongly disagree", "weakly disagree", "neutral", "weakly agree", "strongly agree")
# 004 section IV.B: "a five-point Likert scale from 1 (strongly disagree) to 5 (strongly agree)"
LABELS_004 = ("1 (strongly disagree)", "2", "3", "4", "5 (strongly agree)")
LABEL_SETS = {"001": LABELS_001, "004": LABELS_004}
PLACEHOLDER_MARK = "[placeholder]"  # prefixed where a participant sees a placeholder text

ItemKind = Literal["likert", "text", "choice", "number"]


class QuestionnaireError(ValueError):
    """A questionnaire file or an answer that does not fit; the message says which and why."""


class Item(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    id: str
    text: str
    kind: ItemKind = "likert"
    reverse: bool = False  # scored 6 - value (001 Table 3 marks these "reverse scale")
    required: bool = True
    scale: str = ""  # the scale (subscale) the item's score counts to; "" for none
    options: tuple[str, ...] = ()  # choice items
    minimum: float | None = None  # number items
    maximum: float | None = None
    placeholder: bool = False  # a text we could not cite: shown marked, flagged in the export
    source: str = ""  # where the text is from, e.g. "001 Table 3, 4"


class Questionnaire(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    id: str
    title: str
    items: tuple[Item, ...]
    labels: str | tuple[str, ...] = "001"  # a label set's name (LABEL_SETS) or the labels, lowest first
    instructions: str = ""
    source: str = ""
    placeholder: bool = False  # the whole instrument is a placeholder (its items are not the published ones)

    @property
    def scale_labels(self) -> tuple[str, ...]:
        return LABEL_SETS[self.labels] if isinstance(self.labels, str) else self.labels

    def item(self, item_id: str) -> Item:
        for it in self.items:
            if it.id == item_id:
                return it
        raise QuestionnaireError(f"questionnaire {self.id!r} has no item {item_id!r}")


def check(q: Questionnaire) -> Questionnaire:
    where = f"questionnaire {q.id!r}"
    if not q.items:
        raise QuestionnaireError(f"{where} has no items")
    if isinstance(q.labels, str) and q.labels not in LABEL_SETS:
        raise QuestionnaireError(f"{where}: unknown label set {q.labels!r}; use one of {', '.join(LABEL_SETS)} "
                                 "or list the labels")
    if len(q.scale_labels) < 2:
        raise QuestionnaireError(f"{where}: a Likert scale needs at least two labels")
    ids = [it.id for it in q.items]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise QuestionnaireError(f"{where}: item ids {', '.join(dup)} appear more than once")
    for it in q.items:
        if not it.id or not it.text.strip():
            raise QuestionnaireError(f"{where}: every item needs an id and a text (item {it.id!r})")
        if it.kind == "choice" and len(it.options) < 2:
            raise QuestionnaireError(f"{where}, item {it.id!r}: a choice item needs at least two options")
        if it.kind != "choice" and it.options:
            raise QuestionnaireError(f"{where}, item {it.id!r}: options are for choice items only")
        if it.reverse and it.kind != "likert":
            raise QuestionnaireError(f"{where}, item {it.id!r}: only Likert items are reverse-scored")
        if it.scale and it.kind != "likert":
            raise QuestionnaireError(f"{where}, item {it.id!r}: only Likert items count to a scale")
    return q


def load_questionnaires(path: str | Path) -> dict[str, Questionnaire]:
    """id -> questionnaire, from a TOML file of ``[[questionnaire]]`` tables."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise QuestionnaireError(f"{path}: {e}") from None
    return parse_questionnaires(raw.get("questionnaire", []), str(path))


def parse_questionnaires(raw: list, where: str) -> dict[str, Questionnaire]:
    out: dict[str, Questionnaire] = {}
    for i, entry in enumerate(raw):
        try:
            q = check(msgspec.convert(entry, Questionnaire))
        except msgspec.ValidationError as e:
            name = entry.get("id", f"#{i + 1}") if isinstance(entry, dict) else f"#{i + 1}"
            raise QuestionnaireError(f"{where}: questionnaire {name!r}: {e}") from None
        if q.id in out:
            raise QuestionnaireError(f"{where}: questionnaire {q.id!r} is defined twice")
        out[q.id] = q
    return out


def shown_text(text: str, placeholder: bool) -> str:
    """What a participant sees: a placeholder says it is one."""
    return f"{PLACEHOLDER_MARK} {text}" if placeholder else text


def check_answer(q: Questionnaire, item_id: str, value) -> str | None:
    """The answer as stored (text), or None for "no answer"; QuestionnaireError when it does not fit."""
    it = q.item(item_id)
    if value is None or value == "":
        return None
    if it.kind == "likert":
        n = len(q.scale_labels)
        if type(value) is not int or not 1 <= value <= n:
            raise QuestionnaireError(f"{q.id}/{it.id}: a rating is a whole number 1-{n}, got {value!r}")
        return str(value)
    if it.kind == "choice":
        if value not in it.options:
            raise QuestionnaireError(f"{q.id}/{it.id}: {value!r} is not one of {', '.join(it.options)}")
        return value
    if it.kind == "number":
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise QuestionnaireError(f"{q.id}/{it.id}: a number, got {value!r}") from None
        if (it.minimum is not None and x < it.minimum) or (it.maximum is not None and x > it.maximum):
            raise QuestionnaireError(f"{q.id}/{it.id}: {x:g} is outside {it.minimum:g}-{it.maximum:g}")
        return f"{x:g}"
    if not isinstance(value, str):
        raise QuestionnaireError(f"{q.id}/{it.id}: a text answer, got {value!r}")
    if len(value) > 4000:
        raise QuestionnaireError(f"{q.id}/{it.id}: at most 4000 characters")
    return value


def missing(q: Questionnaire, answers: dict[str, str | None]) -> list[str]:
    """The required items without an answer."""
    return [it.id for it in q.items if it.required and answers.get(it.id) in (None, "")]


def scored(q: Questionnaire, item_id: str, value: str | None) -> float | None:
    """An item's score: a Likert rating, reversed for a reverse-scored item (n + 1 - value); None otherwise."""
    it = q.item(item_id)
    if it.kind != "likert" or value in (None, ""):
        return None
    v = int(value)
    return float(len(q.scale_labels) + 1 - v) if it.reverse else float(v)


__all__ = ["Item", "Questionnaire", "QuestionnaireError", "LABELS_001", "LABELS_004", "LABEL_SETS",
           "PLACEHOLDER_MARK", "load_questionnaires", "parse_questionnaires", "check_answer", "missing", "scored",
           "shown_text"]
