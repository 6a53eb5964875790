"""``mixteam report RUN``: one page (report.html) with a session's outcome, its figures as a table a
reader understands, the planned and actual schedules, and (kitting) the belief traces and the board
timeline, or (fetch/build) the measures of 003 and 001; the same as report.pdf for a paper. Links the
session's 3D view (view3d.html) and MCAP file (session.mcap) where the run folder has them."""
from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backends.backend_pdf import PdfPages  # noqa: E402

from . import figures as F  # noqa: E402
from .palette import block_color  # noqa: E402
from .data import RunRecord, kitting_placements, load_run, spot_label  # noqa: E402
from .html import Raw, badge, esc, figure, fmt, page, swatch, table  # noqa: E402


def _kitting_measures(rec: RunRecord) -> list[tuple[str, object, str]]:
    """(what, value, unit) for a kitting session's figures, in the team's member names."""
    r = rec.role_names()
    h, b = r["human"], r["robot"]
    f = rec.summary.get("figures") or {}
    known = [("makespan", "Makespan (first action to the last block placed)", "s"),
             ("placed_by_human", f"Blocks placed by {h}", "blocks"),
             ("placed_by_robot", f"Blocks placed by {b}", "blocks"),
             ("assigned_to_human", f"Subtasks {b} assigned to {h} (R2)", "subtasks"),
             ("assigned_to_robot", f"Subtasks {h} assigned to {b} (H2)", "subtasks"),
             ("rejected_by_human", f"Assignments {h} rejected (H6)", "subtasks"),
             ("rejected_by_robot", f"Assignments {b} rejected (R6)", "subtasks"),
             ("misplaced", "Blocks misplaced", "blocks"),
             ("returned_by_robot", f"Misplaced blocks {b} returned (R3)", "blocks"),
             ("rejected_actions", "Actions the planner rejected as infeasible", "actions"),
             ("mean_following", f"Final estimate of {h}'s following preference E[α_f]", "0-1"),
             ("mean_error", f"Final estimate of {h}'s error-proneness E[α_e]", "0-1"),
             ("decisions", "Planner decisions (Algorithm 1)", "decisions"),
             ("infeasible_plans", "Plans the MILPs found infeasible", "plans"),
             ("decision_p95_ms", "Planner decision time, 95th percentile", "ms")]
    return _with_rest(f, known)


def _fetchbuild_measures(rec: RunRecord) -> list[tuple[str, object, str]]:
    s, f = rec.summary, rec.summary.get("figures") or {}
    known = [("assembly_time", "Assembly time: last subtask finished minus first started (003 IV.I)", "s"),
             ("rescheduling_time", "Rescheduling time: the participant's allocating plus the planner's solving "
                                   "(003 IV.I)", "s"),
             ("planned_makespan", "Makespan of the first schedule", "s"),
             ("reschedules", "Reschedules (a member outside its window, 003 IV.F)", "reschedules"),
             ("fiwa", "FIWA of the participant (003 Definition 1)", "allocations"),
             ("sa_score", "SA score of the SAGAT probe (001 eqs. 1-2; 0 is perfect)", "mistakes")]
    rows = _with_rest(f, known, skip=("idle_time_", "utilization_"))
    rows.insert(2, ("Decision-making authority (003 III.A)", s.get("authority"), ""))
    rows.insert(3, ("Preference setting (001 5.2)", s.get("preference"), ""))
    if "kits_built" in s:
        rows.append(("Kits built", s["kits_built"], "kits"))
    return rows


def _with_rest(f: dict, known, skip: tuple[str, ...] = ()) -> list[tuple[str, object, str]]:
    rows = [(label, f[k], unit) for k, label, unit in known if k in f]
    names = {k for k, _, _ in known}
    rows += [(k.replace("_", " ").capitalize(), v, "") for k, v in f.items()
             if k not in names and not k.startswith(skip)]
    return rows


def _outcome(rec: RunRecord) -> list[tuple[str, object]]:
    s = rec.summary
    clock = s.get("clock") or {}
    rows = [("Outcome", Raw(f"{badge(s.get('outcome') == 'completed', s.get('outcome', '?'), s.get('outcome', '?'))}"
                            f" {esc(s.get('reason', ''))}")),
            ("Team / scenario", f"{s.get('team', '?')} / {s.get('scenario', '?')}"),
            ("Seed", s.get("seed")),
            ("Clock", f"{clock.get('mode', '?')}, {fmt(clock.get('dt'))} s per tick"
                      + (f", x{fmt(clock.get('speed'))}" if clock.get("mode") == "fast" else "")),
            ("Simulated duration", f"{fmt(s.get('sim_duration'))} s"),
            ("Wall-clock duration", f"{fmt(s.get('wall_duration'))} s (session {fmt(s.get('run_wall_duration'))} s)"),
            ("Realtime factor", f"x{fmt(s.get('realtime_factor', s.get('real_time_factor')))} "
                                "(simulated seconds per wall second)")]
    for key, label in (("persona", "Participant's persona"), ("pattern", "Colour pattern (000 Fig. 5)"),
                       ("all_placed_correctly", "Every block placed correctly")):
        if key in s:
            rows.append((label, fmt(s[key])))
    return rows


def _members(rec: RunRecord) -> str:
    s = rec.summary
    colors = rec.colors
    procs: dict[str, list[dict]] = {}
    for p in s.get("peers", []):
        procs.setdefault(p["name"], []).append(p)
    rows = []
    for name, kind in rec.members:
        ps = procs.get(name, [])
        row = [swatch(colors[name], name) if name in colors else name, kind,
               ", ".join(fmt(p.get("exit_code")) for p in ps) or "—", max(len(ps) - 1, 0)]
        if rec.scenario == "kitting":
            row += [(s.get("placed_by") or {}).get(name, "—"), (s.get("assigned_by") or {}).get(name, "—")]
        elif rec.scenario == "fetchbuild":
            row += [fmt((s.get("idle_time") or {}).get(name)), fmt(_pct((s.get("utilization") or {}).get(name))),
                    fmt((s.get("fiwa_by_member") or {}).get(name))]
        lag = s.get("lag") if isinstance(s.get("lag"), dict) else None
        if lag is not None:  # the launcher's figure from the recording (deploy/record/lag.py)
            row.append(fmt((lag.get(name) or {}).get("lag_p95_s")))
        rows.append(row)
    head = ["member", "kind", "exit code", "restarts"]
    head += {"kitting": ["blocks placed", "assignments made"],
             "fetchbuild": ["idle time (s)", "utilization (%)", "FIWA"]}.get(rec.scenario, [])
    if isinstance(s.get("lag"), dict):
        head.append("lag p95 (s)")
    return table(head, rows, num=range(2, len(head)))


def _pct(v):
    return None if v is None else round(100 * v, 1)


def _incidents(rec: RunRecord) -> str:
    if not rec.incidents:
        return "<p>None: no rejection, fault, dropped message or failed skill was recorded.</p>"
    rows = []
    for t, sender, kind, b in rec.incidents:
        what = b.get("reason") or b.get("fault") or b.get("detail") or ""
        if kind == "rejection":
            what = f"{b.get('of_kind', '')} #{b.get('of_seq', '')} of {b.get('of_sender', '')}: {b.get('reason', '')}"
        elif kind == "fault":
            what = f"{b.get('fault')} for {b.get('member')} {b.get('detail', '')}".strip()
        rows.append((f"{t:.1f}", kind.replace("_", " "), sender, what))
    return table(["time (s)", "what", "from", "detail"], rows, num=[0])


def _bars_table(fig: F.Figure) -> str:
    if not fig.unlabelled:
        return ""
    rows = [(b["what"], b["lane"], b["text"], f"{b['start']:.1f}", f"{b['finish']:.1f}") for b in fig.unlabelled]
    return (f"<details><summary>{len(rows)} bars without a label</summary>"
            + table(["schedule", "member", "subtask", "start (s)", "finish (s)"], rows, num=[3, 4]) + "</details>")


def _placements(rec: RunRecord) -> str:
    rows = [(f"{p['time']:.1f}", p["label"], swatch(block_color(p["color"]), p["color"] or "—"),
             "placed correctly" if p["state"] == "placed_correct" else "misplaced", p["by"] or "—")
            for p in kitting_placements(rec)]
    return ("<details><summary>every placement</summary>"
            + table(["time (s)", "spot", "block", "result", "placed by"], rows, cls="placements", num=[0])
            + "</details>")


def _pdf_cover(pdf, title: str, rows: list[tuple[str, object, str]]) -> None:
    fig, ax = plt.subplots(figsize=(8.27, 11.69))
    ax.axis("off")
    ax.set_title(title, loc="left", fontsize=13)
    cells = [[str(a), fmt(b), str(c)] for a, b, c in rows] or [["", "", ""]]
    t = ax.table(cellText=cells, colLabels=["measure", "value", "unit"], loc="upper left", colWidths=[0.7, 0.15, 0.15])
    t.auto_set_font_size(False)
    t.set_fontsize(8)
    t.scale(1, 1.4)
    pdf.savefig(fig)
    plt.close(fig)


def _view_links(rundir: Path) -> str:
    """Links to the session's 3D view (view3d.html) and its MCAP file (session.mcap) where the run folder has
    them ("" when it has neither: a session without physics), and how to open each."""
    items = []
    if (rundir / "view3d.html").exists():
        items.append("<li><a href='view3d.html'>3D view</a> of the lab, replayable in the browser.</li>")
    if (rundir / "session.mcap").exists():
        items.append("<li><a href='session.mcap'>session.mcap</a>: the recording for Foxglove (the lab in 3D, "
                     "the log, the schedule, board and belief); open in Foxglove (File &gt; Open local file).</li>")
    if not items:
        return ""
    return ("<section id='view'><h2>3D view and MCAP</h2><ul>" + "".join(items) + "</ul><p>The live or replayed "
            f"3D view: <code>mixteam replay {esc(rundir)} --view3d</code>.</p></section>")


def make_run_report(rundir: str | Path, *, pdf: bool = True) -> list[Path]:
    """Write the run report of ``rundir``; ``pdf=False`` leaves out report.pdf (a study's many sessions)."""
    rec = load_run(rundir)
    rundir = rec.rundir
    if rec.scenario == "unknown":
        raise ValueError(f"{rundir / 'session.sqlite'} has neither a task board (kitting) nor dispatched subtasks "
                         "(fetch/build): nothing to report")
    s = rec.summary
    measures = _kitting_measures(rec) if rec.scenario == "kitting" else _fetchbuild_measures(rec)
    title = f"{s.get('team', rundir.name)}: {s.get('scenario', rec.scenario)} session"
    with (PdfPages(rundir / "report.pdf") if pdf else nullcontext()) as sink:
        if sink is not None:
            _pdf_cover(sink, title, [(a, b, "") for a, b in _outcome(rec) if not isinstance(b, Raw)] + measures)
        if rec.scenario == "kitting":
            figs = [F.kitting_gantt(rec, rundir / "gantt.png", sink), F.board_timeline(rec, rundir / "board.png", sink)]
            if rec.beliefs:
                figs.append(F.belief_traces(rec, rundir / "belief.png", sink))
        else:
            figs = [F.fetchbuild_gantt(rec, rundir / "gantt.png", sink),
                    F.fetchbuild_measures(rec, rundir / "measures.png", sink)]
    view = _view_links(rundir)
    body = ["<nav><a href='#outcome'>outcome</a><a href='#measures'>measures</a><a href='#figures'>figures</a>"
            "<a href='#incidents'>incidents</a>" + ("<a href='#view'>3D view</a>" if view else "")
            + ("<a href='report.pdf'>PDF</a>" if pdf else "") + "</nav>",
            "<section id='outcome'><h2>Outcome</h2>",
            table(["", ""], _outcome(rec), cls="outcome"), "</section><section id='team'><h2>Members</h2>",
            _members(rec), "</section>",
            "<section id='measures'><h2>Measures</h2>",
            table(["measure", "value", "unit"], [(a, fmt(b), c) for a, b, c in measures], cls="measures", num=[1]),
            "</section><section id='figures'><h2>Figures</h2>"]
    for fig in figs:
        body.append(figure(fig.path.name, fig.title, fig.caption))
        body.append(_bars_table(fig))
        if fig.path.name == "board.png":
            body.append(_placements(rec))
    body += ["</section><section id='incidents'><h2>Rejections, faults and drops</h2>", _incidents(rec), "</section>",
             view]
    lede = esc(f"Recorded in {rundir}: {len(rec.members)} peers, {fmt(s.get('sim_duration'))} simulated seconds.")
    out = rundir / "report.html"
    out.write_text(page(title, lede, "".join(body)) if pdf else
                   page(title, lede, "".join(body), footer="mixteam report. Figures are PNG files beside this page."))
    return [f.path for f in figs] + [out] + ([rundir / "report.pdf"] if pdf else [])


__all__ = ["make_run_report", "spot_label"]
