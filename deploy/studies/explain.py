"""Every parameter a study's members and planner run with: its value, what it means, where it comes from
(issue 18). ``mixteam study STUDYFILE --explain`` prints it; each study's summary.json has it as
``parameters``; the manual's parameter table (docs/reference/parameters.md) is ``manual_tables`` of the shipped
studies, written by ``python -m deploy.docs_pages`` (tests/test_explain.py keeps it in step). The tables come from each study kind's ``parameters`` hook (deploy/studies/kinds.py) over the
machinery of deploy/studies/param_tables.py. Values are those the study's sessions start with: the presets the
study names (from the team's presets file), the planner's defaults with the team file's parameters resolved as
the launcher resolves them (a lab's motions included), the lockstep work limits.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

def explain(study_path: str | Path) -> list[dict]:
    """The parameter tables of the study at ``study_path``: its kind's ``parameters`` hook."""
    from .kinds import load_study_file, study_kind

    path = Path(study_path)
    raw = load_study_file(path)
    sections = study_kind(raw["study"], path).parameters(path, raw)
    if sections is None:
        raise ValueError(f"{path}: the {raw['study']} study has no parameter table (only fetchbuild and kitting do)")
    return sections


# --- showing it ------------------------------------------------------------------------------------------
def _rounded(v: Any) -> Any:
    if isinstance(v, float):
        return float(f"{v:.4g}")
    if isinstance(v, dict):
        return {k: _rounded(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_rounded(x) for x in v]
    return v


def _short(v: Any) -> str:
    """A value on one line, floats to 4 significant digits."""
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (dict, list)):
        return json.dumps(_rounded(v), separators=(", ", ": "))
    return "-" if v is None else str(v)


def value_text(row: dict) -> str:
    if "values" not in row:
        return _short(row["value"])
    vals = row["values"]
    if len({json.dumps(v, sort_keys=True) for v in vals.values()}) == 1:
        return _short(next(iter(vals.values()))) + " (every preset)" if len(vals) > 1 else _short(next(iter(vals.values())))
    return ", ".join(f"{p} {_short(v)}" for p, v in vals.items())


LABELS = ("name", "description")  # a persona's labels: in the JSON, not in the printed tables


def _shown(s: dict) -> list[dict]:
    return [r for r in s["rows"] if not ("values" in r and r["parameter"] in LABELS)]


def print_tables(sections: list[dict], console=None) -> None:
    from rich.console import Console
    from rich.table import Table

    console = console or Console()
    for s in sections:
        t = Table(title=f"{s['section']}" + (f"\n[dim]{s['note']}[/]" if s["note"] else ""), show_lines=False,
                  title_justify="left")
        for col in ("parameter", "value", "meaning", "source", "where from"):
            t.add_column(col, overflow="fold")
        for r in _shown(s):
            t.add_row(r["parameter"], value_text(r), r["meaning"], r["source"], r["where"])
        console.print(t)


def markdown(sections: list[dict]) -> str:
    def cell(x: str) -> str:
        return x.replace("|", "\\|").replace("\n", " ")

    out = []
    for s in sections:
        out.append(f"**{s['section']}** (`{s['of']}`)" + (f": {cell(s['note'])}" if s["note"] else ""))
        out.append("")
        out.append("| parameter | value | meaning | source | where from |")
        out.append("|---|---|---|---|---|")
        for r in _shown(s):
            out.append(f"| `{r['parameter']}` | {cell(value_text(r))} | {cell(r['meaning'])} | {r['source']} | "
                       f"{cell(r['where'])} |")
        out.append("")
    return "\n".join(out)


SHIPPED_STUDIES = ("deploy/fetchbuild-study.toml", "deploy/kitting-study.toml")


def manual_tables() -> str:
    """The manual's parameter tables: the shipped studies' (paths relative to the repository)."""
    from deploy.team.paths import REPO

    parts = []
    for study in SHIPPED_STUDIES:
        sections = explain(REPO / study)
        for s in sections:  # machine paths out of the manual
            s["note"] = s["note"].replace(str(REPO) + "/", "")
        parts.append(f"#### `mixteam study {study} --explain`\n\n" + markdown(sections))
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    import sys

    from .param_tables import check

    args = sys.argv[1:] if argv is None else argv
    problems = check()
    if problems:
        print("\n".join(problems), file=sys.stderr)
        return 1
    if len(args) == 1:
        print(markdown(explain(args[0])))
        return 0
    print("usage: python -m deploy.studies.explain STUDYFILE (the manual's table: python -m deploy.docs_pages)", file=sys.stderr)
    return 2


__all__ = ["explain", "print_tables", "markdown", "manual_tables"]

if __name__ == "__main__":
    raise SystemExit(main())
