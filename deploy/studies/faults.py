"""The fault study (#17): many sessions of the kitting, fetch/build and pilot teams, each with a kill -9 of a member
drawn at random (a robot; the planner or the world, which are started again) at a simulated time drawn at random,
in lockstep so that each session is reproducible from its seed. ``mixteam audit`` is run on every session.

It reports the sessions completed, the subtasks lost and duplicated (the audit's; target 0 and 0), every audit
check that failed, and the wall time from the member's liveliness DELETE (the recorder's ``member_down``) to the
next schedule on the wire (median and p95; target <= 1 s).

    mixteam study deploy/faults-study.toml [--participants N (sessions)] [--seed S] [--out DIR] [--jobs J]
"""
from __future__ import annotations

import json
import random
import sqlite3
import tomllib
from pathlib import Path
from typing import Any

from deploy.team.paths import data_path
from .base import StudyKind

FIELDS = ("study", "description", "sessions", "seed", "out", "clock", "teams")
TEAM_FIELDS = ("name", "file", "victims", "restart", "window")
LATENCY_TARGET_S = 0.5  # issue 29: the wall time from a failure to the new schedule, p95


def load_faults_study(path: Path) -> dict[str, Any]:
    try:
        raw = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ValueError(f"cannot read the study file {path}: {e}") from None
    unknown = sorted(set(raw) - set(FIELDS))
    if unknown:
        raise ValueError(f"{path}: unknown keys {unknown}; a fault study file has {', '.join(FIELDS)}")
    teams = raw.get("teams") or []
    if not teams:
        raise ValueError(f"{path}: give at least one [[teams]] entry ({', '.join(TEAM_FIELDS)})")
    for t in teams:
        bad = sorted(set(t) - set(TEAM_FIELDS))
        if bad or not t.get("victims") or len(t.get("window", ())) != 2:
            raise ValueError(f"{path}: team {t.get('name', '?')!r}: needs name, file, victims (a list) and window "
                             f"[from, to] in simulated s{f'; unknown {bad}' if bad else ''}")
        if t["window"][0] >= t["window"][1] or t["window"][0] <= 0:
            raise ValueError(f"{path}: team {t['name']!r}: window must be 0 < from < to, got {t['window']}")
    return {"sessions": int(raw.get("sessions", 54)), "seed": int(raw.get("seed", 1)),
            "out": raw.get("out", "runs/faults-study"), "clock": raw.get("clock", "lockstep"), "teams": teams}


def design(study: dict, n: int, seed: int) -> list[dict]:
    """Session i: its team (in turn), the member killed and when (drawn from the seed), its own seed."""
    rng = random.Random(seed)
    plan = []
    for i in range(n):
        team = study["teams"][i % len(study["teams"])]
        victim = rng.choice(list(team["victims"]))
        at = round(rng.uniform(*team["window"]), 1)
        plan.append({"name": f"{team['name']}-{i + 1:03d}-{victim}-at{at:g}", "team": team["name"],
                     "file": team["file"], "victim": victim, "at": at, "seed": seed * 1000 + i,
                     "restart": [m for m in team.get("restart", ()) if m == victim]})
    return plan


def down_to_schedule(folder: Path, member: str) -> tuple[str, float | None, float | None]:
    """The killed member's part (``worker``: it speaks on its action key; ``planner``; ``other``: the recorder, a
    world), the wall seconds from its ``member_down`` to the next schedule recorded after it (a worker's: the
    replanning), and to its ``member_up`` (a restarted member's return)."""
    try:
        con = sqlite3.connect(f"file:{folder / 'session.sqlite'}?mode=ro", uri=True)
        worker = con.execute("SELECT 1 FROM messages WHERE sender = ? AND key LIKE ? LIMIT 1",
                             (member, f"%/action/{member}")).fetchone() is not None
        planner = con.execute("SELECT 1 FROM messages WHERE sender = ? AND kind = 'schedule' LIMIT 1",
                              (member,)).fetchone() is not None
        down = con.execute("SELECT id, wall FROM messages WHERE kind = 'member_down' AND sender = ? ORDER BY id LIMIT 1",
                           (member,)).fetchone()
        nxt = con.execute("SELECT wall FROM messages WHERE kind = 'schedule' AND id > ? ORDER BY id LIMIT 1",
                          (down[0],)).fetchone() if down else None
        up = con.execute("SELECT wall FROM messages WHERE kind = 'member_up' AND sender = ? AND id > ? ORDER BY id "
                         "LIMIT 1", (member, down[0])).fetchone() if down else None
        con.close()
    except sqlite3.Error:
        return "other", None, None
    part = "worker" if worker else "planner" if planner else "other"
    to_schedule = max(0.0, nxt[0] - down[1]) if down and nxt and part == "worker" else None
    return part, to_schedule, (max(0.0, up[0] - down[1]) if down and up else None)


def _pct(xs: list[float], q: float) -> float | None:
    if not xs:
        return None
    s = sorted(xs)
    return round(s[min(len(s) - 1, int(q * len(s)))], 3)


def analyse(rows: list[dict]) -> dict:
    by_team: dict[str, dict] = {}
    for r in rows:
        t = by_team.setdefault(r["team"], {"sessions": 0, "completed": 0, "lost": 0, "duplicated": 0, "gaps": 0,
                                           "audit_ok": 0})
        t["gaps"] += r.get("gaps", 0)
        t["sessions"] += 1
        t["completed"] += r["outcome"] == "completed"
        t["lost"] += len(r["lost"])
        t["duplicated"] += len(r["duplicated"])
        t["audit_ok"] += bool(r["audit_ok"])
    lat = [r["down_to_schedule_s"] for r in rows if r["down_to_schedule_s"] is not None]
    back = [r["down_to_up_s"] for r in rows if r.get("down_to_up_s") is not None]
    return {"sessions": len(rows), "completed": sum(r["outcome"] == "completed" for r in rows),
            "lost": sum(len(r["lost"]) for r in rows), "duplicated": sum(len(r["duplicated"]) for r in rows),
            "audit_passed": sum(bool(r["audit_ok"]) for r in rows),
            "down_to_schedule_s": {"median": _pct(lat, 0.5), "p95": _pct(lat, 0.95), "max": _pct(lat, 1.0),
                                   "n": len(lat), "target": f"<= {LATENCY_TARGET_S:g}",
                                   "of": "the kills of members that do work (the planner replans without them)"},
            "restarted_down_to_up_s": {"median": _pct(back, 0.5), "p95": _pct(back, 0.95), "max": _pct(back, 1.0),
                                       "n": len(back)},
            "record_gaps": sum(r.get("gaps", 0) for r in rows),
            "targets": {"lost": "0", "duplicated": "0"}, "by_team": by_team,
            "by_victim": {v: sum(1 for r in rows if r["victim"] == v) for v in sorted({r["victim"] for r in rows})}}


def run_faults_study(path: Path, *, participants: int | None = None, seed: int | None = None, out: Path | None = None,
                     jobs: int | None = None, console=None, cluster: str | None = None) -> dict:
    from rich.console import Console

    from deploy.record.audit import audit
    from .sessions import SessionSpec, default_jobs, run_sessions, session_dir

    study = load_faults_study(path)
    n = participants if participants is not None else study["sessions"]
    if n < 1:
        raise ValueError(f"the fault study needs at least one session, got {n}")
    seed = seed if seed is not None else study["seed"]
    root = Path(out if out is not None else study["out"])
    root.mkdir(parents=True, exist_ok=True)
    console = console or Console(stderr=True)
    plan = design(study, n, seed)
    specs = [SessionSpec(name=s["name"], team_file=str(data_path(s["file"])), seed=s["seed"], clock_mode=study["clock"],
                         faults=({"at": s["at"], "member": s["victim"], "fault": "kill"},), restart=tuple(s["restart"]))
             for s in plan]
    console.print(f"fault study: {n} sessions over {', '.join(t['name'] for t in study['teams'])}, "
                  f"{jobs or default_jobs()} at once -> {root}")
    summaries = run_sessions(specs, root, jobs or default_jobs(), console=console, label="sessions", cluster=cluster)
    rows = []
    for s, spec in zip(plan, specs):
        sm = summaries.get(s["name"], {})
        folder = session_dir(root, spec)
        try:
            rep = audit(folder)
            ok, lost, dup, gaps = rep.ok, rep.lost, rep.duplicated, len(rep.gaps)
            failed = [f"{c.name}: {c.detail}" for c in rep.checks if c.ok is False]
        except ValueError as e:
            ok, lost, dup, gaps, failed = False, [], [], 0, [str(e)]
        part, to_schedule, to_up = down_to_schedule(folder, s["victim"])
        rows.append({"name": s["name"], "team": s["team"], "victim": s["victim"], "at": s["at"],
                     "restarted": bool(s["restart"]), "outcome": sm.get("outcome"), "reason": sm.get("reason", ""),
                     "audit_ok": ok, "lost": lost, "duplicated": dup, "gaps": gaps, "audit_failed": failed,
                     "part": part, "down_to_schedule_s": to_schedule, "down_to_up_s": to_up,
                     "realtime_factor": sm.get("realtime_factor")})
    summary = {"study": "faults", "study_file": str(path), "seed": seed, "clock": study["clock"],
               "sessions": rows, "analysis": analyse(rows),
               "method": "kill -9 (SIGKILL) of the drawn member at the drawn simulated time; a planner or world comes "
                         "back with restart = on-failure and rebuilds its state from the recording; mixteam audit on "
                         "every session; latency = recorder wall time from member_down to the next schedule"}
    (root / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    _print(console, summary)
    return summary


def _print(console, summary: dict) -> None:
    from rich.table import Table

    a = summary["analysis"]
    t = Table(title="fault study: a kill -9 of one member per session")
    for c in ("team", "sessions", "completed", "lost", "duplicated", "record gaps", "audit passed"):
        t.add_column(c)
    for name, b in a["by_team"].items():
        t.add_row(name, str(b["sessions"]), str(b["completed"]), str(b["lost"]), str(b["duplicated"]), str(b["gaps"]),
                  str(b["audit_ok"]))
    t.add_row("all", str(a["sessions"]), str(a["completed"]), f"{a['lost']} (target 0)",
              f"{a['duplicated']} (target 0)", f"{a['record_gaps']} (target 0)", str(a["audit_passed"]))
    console.print(t)
    d = a["down_to_schedule_s"]
    console.print(f"liveliness DELETE -> new schedule (wall): median {d['median']} s, p95 {d['p95']} s, "
                  f"max {d['max']} s over {d['n']} kills of members that do work (target {d['target']} s)")
    b = a["restarted_down_to_up_s"]
    console.print(f"a restarted member back (DELETE -> its token again, wall): median {b['median']} s, "
                  f"p95 {b['p95']} s over {b['n']}")
    for r in summary["sessions"]:
        if r["outcome"] != "completed" or not r["audit_ok"]:
            console.print(f"[red]{r['name']}[/]: {r['outcome']} {r['reason'][:200]} {'; '.join(r['audit_failed'])[:300]}")


class FaultsKind(StudyKind):
    """The fault study (#17): a kill -9 of a member per session, every session audited; its own summary and table."""
    name = "faults"
    reported = False
    runner = staticmethod(run_faults_study)
