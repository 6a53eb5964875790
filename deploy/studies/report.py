"""``mixteam report STUDYDIR`` (and the end of every study): one page (report.html in the study folder)
with the findings table, every figure with its caption and the paper figure it corresponds to, the
design (participants, groups, orders, seeds), the parameters of the personas and the planner, and a
link to each session's own report (drawn here when missing, without its PDF), 3D view and MCAP file
(where the session's folder has them)."""
from __future__ import annotations

import json
from pathlib import Path

from deploy.reports.html import Raw, badge, esc, figure, fmt, page, table
from .base import StudyKind
from .kinds import kind_of

def _load(folder: Path) -> tuple[dict, dict]:
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"{folder / 'summary.json'} not found: the study has not been analysed yet "
                                "(run `mixteam study` on it again to resume)") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{folder / 'summary.json'} is not JSON: {e}") from None
    design = json.loads((folder / "study.json").read_text()) if (folder / "study.json").exists() else {}
    return summary, design


def _origin(f: dict) -> Raw | str:
    """Whether a finding emerged from the sessions or was set by an input (a persona or planner parameter)."""
    if "emerged" in f:
        if f["emerged"]:
            return "emerged"
        return "set by an input" + (f": {f['set_by']}" if f.get("set_by") else "")
    origin = f.get("origin") or f.get("source")
    if origin:
        label = {"input": "set by an input", "emerged": "emerged",
                 "structural": "structural (follows from the model)"}.get(origin, str(origin))
        why = " ".join(x for x in (f.get("mechanism"), f"Does not hold when: {f['turns_when']}" if f.get("turns_when")
                                   else "") if x)
        return Raw(f"<span title='{esc(why)}'>{esc(label)}</span>") if why else label
    return Raw("—")


def _findings(summary: dict, kind: StudyKind) -> str:
    rows = summary.get("findings")
    if rows is None and summary.get("points"):
        return _points(summary)
    if rows is None and (own := kind.findings_html(summary)) is not None:
        return own
    if not rows:
        return "<p>This study's summary lists no findings.</p>"
    return table(["finding", "figure or test", "value here", "holds", "emerged or set by an input"],
                 [(f.get("finding", ""), f.get("figure") or f.get("test") or _figure_of(f.get("finding", "")),
                   f.get("value", ""), badge(f.get("holds")), _origin(f)) for f in rows], cls="findings")


def _figure_of(text: str) -> str:
    head = text.split(":", 1)[0]
    return f"000 {head}" if head.startswith(("Fig.", "V.")) else "—"


def _points(summary: dict) -> str:
    """A sweep: one row per point, its parameter values and how many of the paper's findings hold there."""
    rows = []
    for r in summary.get("points") or []:
        values = {k: v for k, v in r.items() if k in ("persona", "params")}
        held = [f for f in r.get("findings", [])]
        rows.append((r.get("point"), _value(values), r.get("sessions"), r.get("completed"),
                     f"{sum(bool(f.get('holds')) for f in held)} of {len(held)}",
                     "; ".join(f["finding"] for f in held if f.get("holds")) or "—"))
    return table(["point", "parameters", "sessions", "completed", "findings that hold", "which"], rows,
                 cls="points", num=[0, 2, 3])


def _figures(folder: Path, summary: dict, kind: StudyKind) -> str:
    files = [f for f in summary.get("figure_files", []) if (folder / f).exists()]
    main = [f for f in files if "/traces/" not in f]
    traces = [f for f in files if "/traces/" in f]
    out = []
    for f in main:
        title, paper, caption = kind.captions.get(Path(f).name, (Path(f).stem.replace("_", " "), "", ""))
        out.append(figure(f, f"{title} ({paper})" if paper else title, caption))
    if traces:
        out.append(f"<details><summary>belief traces of every participant ({len(traces)})</summary><div class='grid'>"
                   + "".join(figure(f, Path(f).stem, "") for f in traces) + "</div></details>")
    return "".join(out) or "<p>No figures were drawn.</p>"


def _parameters(summary: dict, design: dict) -> str:
    """The study's parameter table when its summary has one; else the planner's parameters of the team file."""
    params = summary.get("parameters")
    if params:
        return _param_table(params)
    team = (design.get("study") or {}).get("team") or summary.get("team")
    planner = _planner_params(team) if team else {}
    if not planner:
        return "<p>—</p>"
    return ("<p>This study's summary has no parameter table; the planner's parameters from the team file:</p>"
            + table(["peer", "parameter", "value"], [(peer, k, fmt(v)) for peer, ps in planner.items()
                                                    for k, v in ps.items()]))


def _param_sections(params: list[dict]) -> str:
    """``[{section, of, note, rows: [{parameter, value | values: {who: value}, meaning, source, where}]}]``."""
    out = []
    for sec in params:
        rows = sec.get("rows") or []
        whos = list(dict.fromkeys(w for r in rows if isinstance(r.get("values"), dict) for w in r["values"]))
        head = ["parameter"] + (whos or ["value"]) + ["meaning", "source", "where"]
        body = []
        for r in rows:
            vals = [_value((r.get("values") or {}).get(w)) for w in whos] if whos else [_value(r.get("value"))]
            if whos and "value" in r:
                vals = [_value(r["value"])] * len(whos)
            body.append([r.get("parameter", "")] + vals + [r.get("meaning", ""), r.get("source", ""),
                                                          r.get("where", "")])
        note = " ".join(x for x in (sec.get("note"), f"({sec['of']})" if sec.get("of") else "") if x)
        out.append(f"<h3>{esc(sec.get('section', ''))}</h3>" + (f"<p class='lede'>{esc(note)}</p>" if note else "")
                   + table(head, body, cls="parameters"))
    return "".join(out)


def _param_table(params) -> str:
    if isinstance(params, list) and params and all(isinstance(p, dict) and "rows" in p for p in params):
        return _param_sections(params)
    if isinstance(params, dict):
        rows = []
        for who, ps in params.items():
            if isinstance(ps, dict):
                rows += [(who, k, _value(v)) for k, v in ps.items()]
            else:
                rows.append((who, "", _value(ps)))
        return table(["who", "parameter", "value"], rows, cls="parameters")
    if isinstance(params, list) and params and isinstance(params[0], dict):
        keys = list(dict.fromkeys(k for p in params for k in p))
        return table(keys, [[_value(p.get(k)) for k in keys] for p in params], cls="parameters")
    return f"<p>{esc(params)}</p>"


def _value(v) -> str:
    if isinstance(v, dict):
        return ", ".join(f"{k} {_value(x)}" for k, x in v.items())
    if isinstance(v, (list, tuple)):
        return ", ".join(_value(x) for x in v)
    return fmt(v)


def _planner_params(team: str) -> dict:
    from deploy.team.teamfile import TeamFileError, load_team

    try:
        t = load_team(Path(team))
    except (TeamFileError, OSError, ValueError):
        return {}
    return {p.name: dict(p.params) for p in t.peers if "planner" in p.kind and p.params}


def _sessions(folder: Path, summary: dict, draw: bool) -> str:
    from deploy.record.views import write_views
    from deploy.reports.run import make_run_report

    rows = []
    for d in sorted(p for p in (folder / "sessions").glob("*") if (p / "session.sqlite").exists()):
        rep = d / "report.html"
        if draw and not rep.exists():
            try:
                write_views(d, missing_only=True)  # its 3D view and MCAP file, which its report links
                make_run_report(d, pdf=False)
            except (ValueError, OSError) as e:
                rows.append((d.name, "", f"no report: {e}"))
                continue
        s = json.loads((d / "summary.json").read_text()) if (d / "summary.json").exists() else {}
        link = Raw(f"<a href='{esc(rep.relative_to(folder))}'>{esc(d.name)}</a>") if rep.exists() else d.name
        f = s.get("figures") or {}
        key = "makespan" if "makespan" in f else "assembly_time"
        rows.append((link, s.get("outcome", "?"), fmt(f.get(key)), fmt(s.get("realtime_factor")),
                     _view_links(folder, d)))
    return table(["session", "outcome", "makespan / assembly time (s)", "realtime factor", "3D view, MCAP"], rows,
                 cls="sessions", num=[2, 3])


def _view_links(folder: Path, session: Path) -> Raw | str:
    """A session's 3D view and MCAP file (Foxglove: File > Open local file), where its folder has them."""
    links = [f"<a href='{esc((session / name).relative_to(folder))}'>{label}</a>"
             for name, label in (("view3d.html", "3D view"), ("session.mcap", "MCAP")) if (session / name).exists()]
    return Raw(", ".join(links)) if links else "—"


def make_study_report(folder: str | Path, *, session_reports: bool = True) -> list[Path]:
    """Write ``folder/report.html``; ``session_reports``: draw each session's report that is missing (with its
    3D view and MCAP file when the session ran in physics)."""
    folder = Path(folder)
    summary, design = _load(folder)
    kind = kind_of(summary)
    kind.redraw(summary, folder / "figures")  # so that an older study gets today's figures
    n = summary.get("sessions")
    n = len(n) if isinstance(n, list) else n
    lede = esc(f"{kind.name} study in {folder}: {summary.get('participants', '?')} simulated participants, {n} sessions"
               + (f", {summary['completed']} completed" if "completed" in summary else "")
               + (f"; wall time {fmt(summary['wall_seconds'])} s" if "wall_seconds" in summary else "") + ".")
    body = ["<nav><a href='#findings'>findings</a><a href='#figures'>figures</a><a href='#design'>design</a>"
            "<a href='#parameters'>parameters</a><a href='#sessions'>sessions</a></nav>",
            "<section id='findings'><h2>Findings</h2>", _findings(summary, kind), "</section>",
            "<section id='figures'><h2>Figures</h2>", _figures(folder, summary, kind), "</section>",
            "<section id='design'><h2>Design</h2>", kind.design_html(summary, design), "</section>",
            "<section id='parameters'><h2>Parameters</h2>", _parameters(summary, design), "</section>",
            "<section id='sessions'><h2>Sessions</h2>", _sessions(folder, summary, session_reports), "</section>"]
    title = kind.title or f"{kind.name} study"
    out = folder / "report.html"
    out.write_text(page(title, lede, "".join(body), footer="mixteam study report. Figures are the PNG files of "
                                                             "figures/; each session's report is in its folder."))
    return [out]


def folder_kind(folder: str | Path) -> str:
    """``run`` or ``study``; a clear error for a folder that is neither."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder} is not a folder: give a run folder (`mixteam run`) or a study folder "
                                "(`mixteam study`)")
    if (folder / "session.sqlite").exists():
        return "run"
    if (folder / "study.json").exists() or (folder / "sessions").is_dir() and (folder / "summary.json").exists():
        return "study"
    raise FileNotFoundError(f"{folder} is neither a run folder (no session.sqlite) nor a study folder (no study.json): "
                            "give a folder made by `mixteam run` or `mixteam study`")


def make_report(folder: str | Path) -> list[Path]:
    """``mixteam report DIR``: the report of a run folder (deploy/reports/run.py; with its 3D view and MCAP file
    written first when the recording has view frames, so the report links them) or of a study folder."""
    if folder_kind(folder) == "run":
        from deploy.record.views import write_views
        from deploy.reports.run import make_run_report

        views = write_views(folder)  # before the report, which links them
        return make_run_report(folder) + views
    return make_study_report(folder)
