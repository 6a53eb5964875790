"""``mixteam audit RUN``: does a recording show that nothing was lost or done twice (issue 17)?

It reads ``RUN/session.sqlite`` (only the recording: the checks must hold whatever the members believed) and
checks, for the scenario of the run (kitting, fetch/build or the pilot team of 004):

- ``completed once``: every subtask completed exactly once. Dispatch teams (fetch/build, pilot): the subtasks are
  those of the first schedule; a completion is the world's ``skill_done`` of that subtask when the world reported
  any (the world is the authority on what physically happened: ``kit_fetched`` / ``kit_built``, else ``skill_done``),
  else the member's ``ack_finish`` with ok. Kitting:
  every spot of the pattern holds a block of its color at the end, no block was put on an occupied spot, and every
  misplaced block was taken away again (000 Fig. 6: misplaced -> initial).
- ``acted once``: no action was acted on twice: the world answers each skill request with one end at most, a
  member starts a subtask only under a dispatch it has not yet started (dispatch teams), and no two copies of one
  message (same sender, key and sequence number) were taken.
- ``board = world``: at the end the planner's view agrees with the world's: kitting, the last ``task_board`` says
  placed_correct exactly where the world has the right block; dispatch teams, the subtasks the members reported
  done are those the world finished (n/a without a world).
- ``failure -> schedule``: every failure (a ``member_down`` before the session's end, a failed ``ack_finish``, a
  ``skill_failed``; a member's own failures while it is down are part of its going down) is followed by a new
  ``schedule`` on the wire; the wall time from each failure to that
  schedule is reported.
- ``record complete``: each member's publication numbers run without a hole (deploy.record.gaps): nothing a
  member published is missing from the recording, whoever died (a restarted recorder takes what it missed
  from the members' caches); each gap is reported with its sender, numbers, times and keys.

``audit(path)`` returns an ``AuditReport``; the command prints its table and exits 1 on a violation.
"""
from __future__ import annotations

import json
import math
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path

from rich.console import Console
from rich.table import Table

from deploy.record.gaps import record_gaps

CHECKS = ("completed once", "acted once", "board = world", "failure -> schedule", "record complete")


@dataclass
class Check:
    name: str
    ok: bool | None  # None: not applicable to this recording
    detail: str = ""


@dataclass
class AuditReport:
    run: str
    scenario: str
    checks: list[Check] = field(default_factory=list)
    lost: list[str] = field(default_factory=list)
    duplicated: list[str] = field(default_factory=list)
    failure_to_schedule_s: list[float] = field(default_factory=list)  # wall seconds, one per failure
    gaps: list[str] = field(default_factory=list)  # messages missing from the record (deploy.record.gaps)

    @property
    def ok(self) -> bool:
        return all(c.ok is not False for c in self.checks)

    def as_dict(self) -> dict:
        return {"run": self.run, "scenario": self.scenario, "ok": self.ok, "lost": self.lost,
                "duplicated": self.duplicated, "failure_to_schedule_s": self.failure_to_schedule_s,
                "gaps": self.gaps,
                "checks": [{"check": c.name, "ok": c.ok, "detail": c.detail} for c in self.checks]}


@dataclass(frozen=True)
class Row:
    id: int
    time: float
    wall: float
    key: str
    sender: str
    seq: int
    kind: str
    body: dict


class AuditError(ValueError):
    """A run folder without a readable recording."""


def _rows(db: Path) -> list[Row]:
    if not db.exists():
        raise AuditError(f"{db}: no recording here (give the run folder of `mixteam run`, or its session.sqlite)")
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        rows = con.execute("SELECT id, time, wall, key, sender, seq, kind, body FROM messages WHERE kind NOT IN "
                           "('tick', 'tick_ack', 'world_state', 'view_model', 'view_frames') ORDER BY id").fetchall()
        con.close()
    except sqlite3.Error as e:
        raise AuditError(f"{db}: not a mixteam recording: {e}") from None
    out = []
    for r in rows:
        try:
            body = json.loads(r[7]) if r[7] else {}
        except json.JSONDecodeError:
            body = {}
        out.append(Row(r[0], r[1], r[2], r[3], r[4], r[5], r[6], body if isinstance(body, dict) else {}))
    return out


def _scenario(rows: list[Row], run: Path) -> str:
    summary = run / "summary.json"
    if summary.exists():
        try:
            sc = json.loads(summary.read_text()).get("scenario", "")
            if sc:
                return "kitting" if sc.startswith("kitting") else sc
        except (OSError, json.JSONDecodeError):
            pass
    return "kitting" if any(r.kind == "task_board" for r in rows) else "dispatch"


# ---- the shared checks --------------------------------------------------------------------------------------
def _acted_once_common(rows: list[Row]) -> list[str]:
    bad = []
    seen: dict[tuple, int] = {}
    for r in rows:
        if r.seq >= 0 and r.sender and r.kind not in ("member_up", "member_down", "dropped"):
            k = (r.sender, r.key, r.seq)
            if k in seen:
                bad.append(f"{r.kind} #{r.seq} from {r.sender} recorded twice (rows {seen[k]}, {r.id})")
            seen[k] = r.id
    ends: dict[tuple, int] = {}
    for r in rows:
        if r.kind in ("skill_done", "skill_failed") and r.body.get("request") is not None:
            k = (r.body.get("member"), r.body["request"])
            ends[k] = ends.get(k, 0) + 1
            if ends[k] == 2:
                bad.append(f"skill request {k[1]} of {k[0]} ended twice")
    return bad


def _had_work(rows: list[Row], down: Row, member: str) -> bool:
    """Whether the schedule in force when ``member`` went down gave it work not yet done (a member the planner had
    already taken out of the plan, such as the pilot's Kooka after its task failed, needs no new schedule)."""
    last = next((r for r in reversed(rows[:rows.index(down)]) if r.kind == "schedule"), None)
    if last is None:
        return True
    done = {str(r.body.get("subtask")) for r in rows[:rows.index(down)]
            if (r.kind == "ack_finish" and r.body.get("ok", True)) or r.kind == "skill_done"}
    return any(e.get("member") == member and str(e.get("subtask")) not in done for e in last.body.get("entries", []))


def _failures_then_schedule(rows: list[Row]) -> tuple[Check, list[float]]:
    end = next((r for r in rows if r.kind == "session_end"), None)
    end_id = end.id if end is not None else rows[-1].id + 1 if rows else 0
    end_time = end.time if end is not None else math.inf
    failures = []
    down: set[str] = set()  # members gone and not back: the world's word that their skill failed is that failure
    # Whose going is a failure the schedule must answer: a member that does work (it speaks on its action key).
    # A planner's answer is its return (it says its schedule again, planner.dispatch.recovery); the recorder's,
    # a world's or a clock's going fails no work by itself (a skill the world took with it fails on its own row).
    workers = {r.sender for r in rows if r.key.endswith(f"/action/{r.sender}")}
    planners = {r.sender for r in rows if r.kind == "schedule"} - workers
    for r in rows:
        if r.id >= end_id:
            break
        member = r.key.rsplit("/", 1)[-1]
        if r.kind == "member_up":
            down.discard(member)
        elif r.kind == "member_down":
            if r.time >= end_time:
                continue  # the team stopping at the end (the recorder's liveliness notes can overtake the end's row)
            down.add(member)
            if member in planners:
                failures.append((r, f"the planner {member} went down"))
            elif member in workers and _had_work(rows, r, member):
                failures.append((r, f"{member} went down"))
        elif r.body.get("member") in down:
            continue  # (the schedule after the member went down may be recorded before the world's skill_failed)
        elif r.kind == "ack_finish" and r.body.get("ok") is False:
            failures.append((r, f"{r.body.get('member')} failed {r.body.get('subtask')}"))
        elif r.kind == "skill_failed":
            failures.append((r, f"{r.body.get('member')}'s {r.body.get('skill')} failed"))
    schedules = [r for r in rows if r.kind == "schedule"]
    missing, lat = [], []
    for f, what in failures:
        nxt = next((s for s in schedules if s.id > f.id), None)
        if nxt is None:
            missing.append(f"{what} at {f.time:g} s")
        else:
            lat.append(max(0.0, nxt.wall - f.wall))
    if not failures:
        return Check(CHECKS[3], None, "no failures"), lat
    if missing:
        return Check(CHECKS[3], False, "no new schedule after: " + "; ".join(missing[:5])), lat
    return Check(CHECKS[3], True, f"{len(failures)} failures, each followed by a schedule "
                                  f"(max {max(lat):.3f} s wall)"), lat


# ---- dispatch teams (fetch/build, pilot) ----------------------------------------------------------------------
def _audit_dispatch(rows: list[Row], rep: AuditReport) -> None:
    first = next((r for r in rows if r.kind == "schedule"), None)
    subtasks = sorted({str(e["subtask"]) for e in first.body.get("entries", [])}) if first else []
    # the world's word: a kit (fetch/build) or bin (pilot) brought to its place or built; else a skill's end
    world_done: dict[str, int] = {}
    facts = [r for r in rows if r.kind in ("kit_fetched", "kit_built")]
    for r in facts or [r for r in rows if r.kind == "skill_done" and r.body.get("subtask") is not None]:
        s = (f"{'fetch' if r.kind == 'kit_fetched' else 'build'}{r.body.get('kit')}" if facts
             else str(r.body["subtask"]))
        world_done[s] = world_done.get(s, 0) + 1
    acked: dict[str, int] = {}
    for r in rows:
        if r.kind == "ack_finish" and r.body.get("ok", True):
            s = str(r.body.get("subtask"))
            acked[s] = acked.get(s, 0) + 1
    has_world = bool(world_done)
    done = world_done if has_world else acked
    rep.lost = [s for s in subtasks if done.get(s, 0) == 0]
    rep.duplicated = [s for s in subtasks if done.get(s, 0) > 1]
    by = "the world's events" if has_world else "the members' ack_finish"
    if not subtasks:
        rep.checks.append(Check(CHECKS[0], False, "no schedule in the recording"))
    elif rep.lost or rep.duplicated:
        rep.checks.append(Check(CHECKS[0], False, f"by {by}: lost {rep.lost or '-'}, done twice {rep.duplicated or '-'}"))
    else:
        rep.checks.append(Check(CHECKS[0], True, f"{len(subtasks)} subtasks, each done once ({by})"))

    bad = _acted_once_common(rows)
    open_dispatch: set[tuple[str, str]] = set()
    # by their stamps, not by arrival: a restarted recorder writes what its publishers' caches give it after what
    # came live meanwhile (a dispatch at 268 s recorded after its ack_start at 269 s); a dispatch goes before a
    # start stamped with the same time
    for r in sorted(rows, key=lambda r: (r.time, r.kind != "dispatch")):
        if r.kind == "dispatch":
            open_dispatch.add((str(r.body.get("member")), str(r.body.get("subtask"))))
        elif r.kind == "ack_start":
            k = (str(r.body.get("member")), str(r.body.get("subtask")))
            if k in open_dispatch:
                open_dispatch.discard(k)
            else:
                bad.append(f"{k[0]} started {k[1]} at {r.time:g} s with no dispatch open for it")
    rep.checks.append(Check(CHECKS[1], not bad, "; ".join(bad[:5]) if bad else "every start under its own dispatch"))

    if not has_world:
        rep.checks.append(Check(CHECKS[2], None, "no world in this run"))
    else:
        # what the planner went by: the members' reports, less what the world says never happened
        differ = sorted(s for s in subtasks if (acked.get(s, 0) > 0) != (world_done.get(s, 0) > 0))
        ended = any(r.kind == "session_end" for r in rows)
        detail = f"reported done but not by the world, or the reverse: {differ}" if differ else "agree"
        # a member that died cannot report what its body finished: the planner then goes by the world
        # (or that reported its task failed while its body finished it): the world's word stands
        dead = {r.key.rsplit("/", 1)[-1] for r in rows if r.kind == "member_down"}
        dead |= {str(r.body.get("member")) for r in rows if r.kind == "ack_finish" and r.body.get("ok") is False}
        excused = [s for s in differ if acked.get(s, 0) == 0 and _done_by(rows, s) in dead]
        real = [s for s in differ if s not in excused]
        rep.checks.append(Check(CHECKS[2], not real and ended,
                                ("no session end" if not ended else detail if real else
                                 "agree" + (f" (done by the world for members that died or failed: {excused})"
                                            if excused else ""))))
    c, lat = _failures_then_schedule(rows)
    rep.checks.append(c)
    rep.failure_to_schedule_s = lat


def _done_by(rows: list[Row], subtask: str) -> str:
    for r in rows:
        if r.kind in ("kit_fetched", "kit_built") and \
                f"{'fetch' if r.kind == 'kit_fetched' else 'build'}{r.body.get('kit')}" == subtask:
            return str(r.body.get("member"))
        if r.kind == "skill_done" and str(r.body.get("subtask")) == subtask:
            return str(r.body.get("member"))
    return ""


# ---- kitting -------------------------------------------------------------------------------------------------------
def _audit_kitting(rows: list[Row], rep: AuditReport, last_spots: list | None = None) -> None:
    boards = [r for r in rows if r.kind == "task_board"]
    if not boards:
        rep.checks.append(Check(CHECKS[0], False, "no task_board in the recording"))
        return
    last = boards[-1].body
    pattern = list(last.get("pattern", []))
    states = list(last.get("states", []))
    placements = [r for r in rows if r.kind in ("block_placed", "block_picked", "block_on_conveyor")]
    has_world = any(r.kind == "block_placed" for r in placements)
    if has_world:
        spot: dict[int, str | None] = {i: None for i in range(len(pattern))}
        stacked, unfixed = [], set()
        for r in placements:
            b = r.body
            if r.kind == "block_placed":
                i = int(b["spot"]) - 1  # the world numbers spots from 1, the board's lists from 0
                if spot.get(i) is not None:
                    stacked.append(f"spot {i} got {b.get('block')} on {spot[i]} at {r.time:g} s")
                spot[i] = b.get("color")
                if i < len(pattern) and b.get("color") != pattern[i]:
                    unfixed.add(i)
            else:
                src = str(b.get("source", "")) if r.kind == "block_picked" else f"spot:{b.get('spot')}"
                if src.startswith("spot:"):
                    i = int(src.split(":", 1)[1]) - 1
                    spot[i] = None
                    unfixed.discard(i)
        if last_spots:  # the world's own last reading of the spots (it counts blocks a restarted world rebuilt too)
            spot = dict(enumerate(last_spots))
        wrong = [i for i in range(len(pattern)) if spot.get(i) != pattern[i]]
        rep.lost = [f"spot{i + 1}" for i in wrong]
        rep.duplicated = stacked
        ok = not wrong and not stacked and not unfixed
        detail = ("every spot holds its color; misplacements fixed" if ok else
                  f"wrong or empty at the end: spots {[i + 1 for i in wrong] or '-'}; stacked: {stacked[:3] or '-'}; "
                  f"misplaced, never taken away: spots {[i + 1 for i in sorted(unfixed)] or '-'}")
        rep.checks.append(Check(CHECKS[0], ok, detail))
        bad = _acted_once_common(rows)
        rep.checks.append(Check(CHECKS[1], not bad, "; ".join(bad[:5]) if bad else "each request ended once"))
        board_correct = {i for i, s in enumerate(states) if s == "placed_correct"}
        world_correct = {i for i in range(len(pattern)) if spot.get(i) == pattern[i]}
        differ = sorted(board_correct ^ world_correct)
        rep.checks.append(Check(CHECKS[2], not differ, f"board and world differ at spots {[i + 1 for i in differ]}" if differ else "agree"))
    else:  # no world: the board is all there is
        wrong = [i for i, s in enumerate(states) if s != "placed_correct"]
        rep.lost = [f"spot{i + 1}" for i in wrong]
        rep.checks.append(Check(CHECKS[0], not wrong, f"not placed correctly at the end: spots {[i + 1 for i in wrong]}" if wrong else
                                f"{len(states)} spots placed correctly (board; no world)"))
        bad = _acted_once_common(rows)
        rep.checks.append(Check(CHECKS[1], not bad, "; ".join(bad[:5]) if bad else "no message taken twice"))
        rep.checks.append(Check(CHECKS[2], None, "no world in this run"))
    c, lat = _failures_then_schedule(rows)
    rep.checks.append(c)
    rep.failure_to_schedule_s = lat


def _last_world_spots(db: Path) -> list | None:
    """The spots' contents in the world's last pose snapshot (None without one)."""
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        row = con.execute("SELECT body FROM messages WHERE kind = 'world_state' ORDER BY id DESC LIMIT 1").fetchone()
    finally:
        con.close()
    spots = json.loads(row[0]).get("spots") if row else None
    return list(spots) if spots else None


def audit(run: str | Path) -> AuditReport:
    run = Path(run)
    db = run if run.suffix == ".sqlite" else run / "session.sqlite"
    rows = _rows(db)
    folder = db.parent
    scenario = _scenario(rows, folder)
    rep = AuditReport(str(folder), scenario)
    if not rows:
        rep.checks.append(Check(CHECKS[0], False, "the recording is empty"))
        return rep
    if scenario == "kitting":
        _audit_kitting(rows, rep, _last_world_spots(db))
    else:
        _audit_dispatch(rows, rep)
    rep.checks.append(_complete(db, rep))
    return rep


def _complete(db: Path, rep: AuditReport) -> Check:
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        gaps = record_gaps(con)
    finally:
        con.close()
    rep.gaps = [str(g) for g in gaps]
    if not gaps:
        return Check(CHECKS[4], True, "0 gaps: every member's publication numbers run without a hole")
    missing = sum(g.last - g.first + 1 for g in gaps)
    return Check(CHECKS[4], False, f"{len(gaps)} gaps, {missing} messages missing: " + "; ".join(rep.gaps[:5])
                 + (f"; and {len(gaps) - 5} more" if len(gaps) > 5 else ""))


def print_report(rep: AuditReport, console: Console | None = None) -> None:
    console = console or Console()
    t = Table(title=f"audit of {rep.run} ({rep.scenario}): {'passed' if rep.ok else 'VIOLATION'}")
    t.add_column("check")
    t.add_column("result")
    t.add_column("detail", overflow="fold")
    for c in rep.checks:
        t.add_row(c.name, "n/a" if c.ok is None else "ok" if c.ok else "VIOLATION", c.detail)
    console.print(t)


__all__ = ["audit", "AuditReport", "AuditError", "Check", "print_report", "CHECKS"]
