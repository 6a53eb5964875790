"""What a run report reads from a run folder: the summary, the members (name and kind, in team-file
order, from the recording's ``peers`` table), and the recorded messages it draws."""
from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path

from .palette import HUMAN_KINDS, ROBOT_KINDS, member_colors

# what a reader must see as it happened: rejections, faults, security drops, failures of the world
INCIDENT_KINDS = ("rejection", "fault", "dropped", "invalid", "skill_failed", "zone_violation", "estop")
PLACING = ("H1", "H4", "R1", "R4")


def spot_label(spot: int, spots: int = 5) -> str:
    """Subtask ``spot`` (1-based) as the paper names it: W<workspace>-<spot>."""
    return f"W{(spot - 1) // spots + 1}-{(spot - 1) % spots + 1}"


@dataclass
class RunRecord:
    rundir: Path
    summary: dict
    members: list[tuple[str, str]]  # (name, kind) of every peer, team-file order
    boards: list[tuple[float, str, dict]] = field(default_factory=list)
    schedules: list[tuple[float, str, dict]] = field(default_factory=list)
    beliefs: list[tuple[float, str, dict]] = field(default_factory=list)
    starts: list[tuple[float, str, dict]] = field(default_factory=list)  # ack_start
    finishes: list[tuple[float, str, dict]] = field(default_factory=list)  # ack_finish
    incidents: list[tuple[float, str, str, dict]] = field(default_factory=list)  # time, sender, kind, body
    last_time: float = 0.0

    @property
    def scenario(self) -> str:
        """``kitting`` (a task board was recorded) or ``fetchbuild`` (subtasks were dispatched)."""
        if self.boards:
            return "kitting"
        if self.starts or self.summary.get("assembly_time") is not None:
            return "fetchbuild"
        return "unknown"

    @property
    def workers(self) -> list[str]:
        """The members who do the work (humans and robots), in team-file order."""
        return [n for n, k in self.members if k in HUMAN_KINDS or k in ROBOT_KINDS]

    @property
    def colors(self) -> dict[str, str]:
        return member_colors(self.members)

    def role_names(self) -> dict[str, str]:
        """The board's roles (``human``, ``robot``) -> the team's member names."""
        humans = [n for n, k in self.members if k in HUMAN_KINDS]
        robots = [n for n, k in self.members if k in ROBOT_KINDS]
        return {"human": humans[0] if humans else "human", "robot": robots[0] if robots else "robot"}

    @property
    def end_time(self) -> float:
        """The session's end in simulated seconds (the summary's, else the last recorded message)."""
        return max(float(self.summary.get("sim_duration") or 0.0), self.last_time)


def _rows(con: sqlite3.Connection, kind: str) -> list[tuple[float, str, dict]]:
    return [(t, s, json.loads(b)) for t, s, b in
            con.execute("SELECT time, sender, body FROM messages WHERE kind = ? ORDER BY time, sender, seq", (kind,))]


def load_run(rundir: str | Path) -> RunRecord:
    rundir = Path(rundir)
    db = rundir / "session.sqlite"
    if not db.exists():
        raise FileNotFoundError(f"{db} not found: give a run folder made by `mixteam run`")
    summary_path = rundir / "summary.json"
    try:
        summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    except json.JSONDecodeError as e:
        raise ValueError(f"{summary_path} is not JSON: {e}") from None
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        try:
            peers = con.execute("SELECT name, kind FROM peers ORDER BY rowid").fetchall()
        except sqlite3.OperationalError:
            peers = []
        if not peers:
            peers = [(p["name"], p["kind"]) for p in summary.get("peers", [])]
        members = list(dict.fromkeys((n, k) for n, k in peers))  # a restarted member once
        rec = RunRecord(rundir, summary, members, _rows(con, "task_board"), _rows(con, "schedule"),
                        _rows(con, "belief"), _rows(con, "ack_start"), _rows(con, "ack_finish"))
        marks = ",".join("?" * len(INCIDENT_KINDS))
        for t, s, k, b in con.execute(f"SELECT time, sender, kind, body FROM messages WHERE kind IN ({marks}) "
                                      "ORDER BY time, sender, seq", INCIDENT_KINDS):
            try:
                body = json.loads(b)
            except (TypeError, json.JSONDecodeError):
                body = {"detail": b}
            rec.incidents.append((t, s, k, body if isinstance(body, dict) else {"detail": body}))
        rec.last_time = float(con.execute("SELECT COALESCE(MAX(time), 0) FROM messages WHERE kind != 'tick'")
                              .fetchone()[0])
    finally:
        con.close()
    return rec


def kitting_actual(rec: RunRecord) -> list[dict]:
    """Physical actions as the board saw them, from acceptance to the reported finish, by member name."""
    names = rec.role_names()
    open_: dict[tuple, dict] = {}
    done: list[dict] = []
    for t, _, b in rec.boards:
        now = {(a["member"], a["subtask"], a["code"], a["started"]): a for a in b["busy"]}
        for key in list(open_):
            if key not in now:
                done.append({**open_.pop(key), "finish": t})
        for key, a in now.items():
            if key not in open_:
                open_[key] = {"member": names.get(a["member"], a["member"]), "subtask": a["subtask"],
                              "code": a["code"], "color": a["color"], "start": a["started"]}
    done += [{**a, "finish": rec.end_time, "open": True} for a in open_.values()]
    return sorted(done, key=lambda a: (a["start"], a["member"]))


def kitting_placements(rec: RunRecord) -> list[dict]:
    """Every time a spot became occupied (placed correctly or misplaced): spot, time, state and who."""
    acts = kitting_actual(rec)
    out: list[dict] = []
    prev: list[str] | None = None
    for t, _, b in rec.boards:
        states = b["states"]
        for i, st in enumerate(states):
            if st in ("placed_correct", "misplaced") and (prev is None or prev[i] != st):
                by = next((a["member"] for a in reversed(acts) if a["subtask"] == i + 1 and a["code"] in PLACING
                           and a["finish"] <= t + 1e-9), "")
                out.append({"spot": i + 1, "label": spot_label(i + 1, b.get("spots", 5)), "time": t, "state": st,
                            "by": by, "color": (b.get("spot_colors") or [None] * len(states))[i]})
        prev = list(states)
    return out


def fetchbuild_planned(rec: RunRecord) -> list[dict]:
    if not rec.schedules:
        return []
    return [{"member": e["member"], "subtask": str(e["subtask"]), "label": e.get("label") or str(e["subtask"]),
             "start": e["start"], "finish": e["finish"]} for e in rec.schedules[0][2]["entries"]]


def fetchbuild_actual(rec: RunRecord) -> list[dict]:
    """Each dispatched subtask from its member's start acknowledgement to its finish."""
    labels = {str(e["subtask"]): e.get("label") or str(e["subtask"])
              for _, _, s in rec.schedules for e in s["entries"]}
    opened: dict[tuple[str, str], float] = {}
    for t, _, b in rec.starts:
        opened.setdefault((b["member"], str(b["subtask"])), t)
    out = []
    for t, _, b in rec.finishes:
        key = (b["member"], str(b["subtask"]))
        if key in opened:
            out.append({"member": key[0], "subtask": key[1], "label": labels.get(key[1], key[1]),
                        "start": opened.pop(key), "finish": t, "ok": b.get("ok", True)})
    out += [{"member": m, "subtask": s, "label": labels.get(s, s), "start": t0, "finish": rec.end_time, "open": True}
            for (m, s), t0 in opened.items()]
    return sorted(out, key=lambda a: (a["start"], a["member"]))
