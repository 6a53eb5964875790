"""A lab study's own database: ``STUDYDIR/study.sqlite``, beside the session recordings (STUDYDIR/sessions/).

Participants are known by a pseudonymous id only (P001, P002, ...): no table has a name, an e-mail or any other
identifying field. Every answer is written and committed the moment it is given (one connection per call: the
console's web thread and its session threads never share one), so a crash loses nothing and a reload resumes.
Withdrawal deletes the participant's rows from every table and their session folders."""
from __future__ import annotations

import hashlib
import json
import secrets
import shutil
import sqlite3
import time
from contextlib import contextmanager
from pathlib import Path

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS participants (
    id TEXT PRIMARY KEY, enrolled_index INTEGER NOT NULL, simulated INTEGER NOT NULL DEFAULT 0,
    conditions TEXT NOT NULL, step INTEGER NOT NULL DEFAULT 0, status TEXT NOT NULL DEFAULT 'active',
    enrolled REAL NOT NULL);
CREATE TABLE IF NOT EXISTS answers (
    participant TEXT NOT NULL, step TEXT NOT NULL, questionnaire TEXT NOT NULL, item TEXT NOT NULL,
    value TEXT, answered REAL NOT NULL, note TEXT NOT NULL DEFAULT '', PRIMARY KEY (participant, step, item));
CREATE TABLE IF NOT EXISTS steps (
    participant TEXT NOT NULL, step TEXT NOT NULL, started REAL, finished REAL, outcome TEXT,
    PRIMARY KEY (participant, step));
CREATE TABLE IF NOT EXISTS sessions (
    id TEXT PRIMARY KEY, participant TEXT NOT NULL, step TEXT NOT NULL, condition TEXT NOT NULL,
    folder TEXT NOT NULL, status TEXT NOT NULL, started REAL NOT NULL, ended REAL, outcome TEXT, summary TEXT);
CREATE TABLE IF NOT EXISTS notes (id INTEGER PRIMARY KEY, participant TEXT, text TEXT NOT NULL, at REAL NOT NULL);
CREATE TABLE IF NOT EXISTS login_codes (participant TEXT PRIMARY KEY, code_hash TEXT NOT NULL, expires REAL NOT NULL);
"""
PARTICIPANT_TABLES = ("participants", "answers", "steps", "sessions", "notes", "login_codes")
CODE_ALPHABET = "ACDEFHJKMNPQRTUVWXY3479"  # no 0/O, 1/I/L, 2/Z, 5/S, 6/G, 8/B: read off a screen without doubt


class LabError(ValueError):
    """Something the experimenter or the page asked for that cannot be done; the message says why."""


def _hash(code: str) -> str:
    return hashlib.sha256(code.strip().upper().replace("-", "").encode()).hexdigest()


class StudyDB:
    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.path = self.folder / "study.sqlite"
        self.folder.mkdir(parents=True, exist_ok=True)
        with self.connect() as con:
            con.executescript(SCHEMA)

    @contextmanager
    def connect(self):
        con = sqlite3.connect(self.path, timeout=30)
        con.row_factory = sqlite3.Row
        con.execute("PRAGMA foreign_keys = ON")
        try:
            with con:  # commits on leaving, rolls back on an error
                yield con
        finally:
            con.close()

    # --- meta -------------------------------------------------------------------------------------------
    def meta(self, key: str, default: str | None = None) -> str | None:
        with self.connect() as con:
            row = con.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return row["value"] if row else default

    def set_meta(self, key: str, value: str) -> None:
        with self.connect() as con:
            con.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, value))

    # --- participants -------------------------------------------------------------------------------------
    def enrol(self, order_of, simulated: bool = False) -> str:
        """A new participant under the next pseudonymous id; ``order_of(index)`` gives its condition order."""
        with self.connect() as con:
            n = con.execute("SELECT value FROM meta WHERE key = 'enrolled'").fetchone()
            index = int(n["value"]) if n else 0  # counts withdrawn ones too: ids and the design's blocks go on
            pid = f"{'S' if simulated else 'P'}{index + 1:03d}"
            con.execute("INSERT INTO participants (id, enrolled_index, simulated, conditions, enrolled) "
                        "VALUES (?, ?, ?, ?, ?)", (pid, index, int(simulated), json.dumps(list(order_of(index))),
                                                   time.time()))
            con.execute("INSERT OR REPLACE INTO meta VALUES ('enrolled', ?)", (str(index + 1),))
        return pid

    def participant(self, pid: str) -> dict:
        with self.connect() as con:
            row = con.execute("SELECT * FROM participants WHERE id = ?", (pid,)).fetchone()
        if row is None:
            raise LabError(f"no participant {pid!r} (withdrawn, or never enrolled)")
        d = dict(row)
        d["conditions"] = json.loads(d["conditions"])
        return d

    def participants(self) -> list[dict]:
        with self.connect() as con:
            rows = con.execute("SELECT * FROM participants ORDER BY enrolled_index").fetchall()
        return [dict(r) | {"conditions": json.loads(r["conditions"])} for r in rows]

    def next_index(self) -> int:
        return int(self.meta("enrolled", "0"))

    def set_step(self, pid: str, index: int, status: str = "active") -> None:
        with self.connect() as con:
            con.execute("UPDATE participants SET step = ?, status = ? WHERE id = ?", (index, status, pid))

    def step_started(self, pid: str, key: str) -> None:
        with self.connect() as con:
            con.execute("INSERT OR IGNORE INTO steps (participant, step, started) VALUES (?, ?, ?)",
                        (pid, key, time.time()))

    def step_finished(self, pid: str, key: str, outcome: str) -> None:
        with self.connect() as con:
            con.execute("INSERT OR IGNORE INTO steps (participant, step, started) VALUES (?, ?, ?)",
                        (pid, key, time.time()))
            con.execute("UPDATE steps SET finished = ?, outcome = ? WHERE participant = ? AND step = ?",
                        (time.time(), outcome, pid, key))

    def steps(self, pid: str | None = None) -> list[dict]:
        with self.connect() as con:
            q = "SELECT * FROM steps" + (" WHERE participant = ?" if pid else "")
            return [dict(r) for r in con.execute(q, (pid,) if pid else ())]

    # --- answers: committed one by one, as given ----------------------------------------------------------
    def answer(self, pid: str, step: str, questionnaire: str, item: str, value: str | None, note: str = "") -> None:
        """``note``: why there is no value ("not simulated: ..." in a dry run), never an invented answer."""
        with self.connect() as con:
            con.execute("INSERT OR REPLACE INTO answers VALUES (?, ?, ?, ?, ?, ?, ?)",
                        (pid, step, questionnaire, item, value, time.time(), note))

    def answers(self, pid: str | None = None, step: str | None = None) -> list[dict]:
        where, args = [], []
        for col, v in (("participant", pid), ("step", step)):
            if v is not None:
                where.append(f"{col} = ?")
                args.append(v)
        with self.connect() as con:
            return [dict(r) for r in con.execute("SELECT * FROM answers" + (" WHERE " + " AND ".join(where) if where
                                                                            else "") + " ORDER BY answered", args)]

    # --- sessions ---------------------------------------------------------------------------------------
    def session_started(self, pid: str, step: str, condition: str, folder: Path) -> str:
        with self.connect() as con:
            n = con.execute("SELECT COUNT(*) FROM sessions WHERE participant = ? AND step = ?", (pid, step)).fetchone()[0]
            sid = f"{pid}-{step}-{n + 1}"
            con.execute("INSERT INTO sessions (id, participant, step, condition, folder, status, started) "
                        "VALUES (?, ?, ?, ?, ?, 'running', ?)", (sid, pid, step, condition, str(folder), time.time()))
        return sid

    def session_ended(self, sid: str, status: str, outcome: str, summary: dict | None) -> None:
        with self.connect() as con:
            con.execute("UPDATE sessions SET status = ?, ended = ?, outcome = ?, summary = ? WHERE id = ?",
                        (status, time.time(), outcome, json.dumps(summary) if summary is not None else None, sid))

    def sessions(self, pid: str | None = None) -> list[dict]:
        with self.connect() as con:
            q = "SELECT * FROM sessions" + (" WHERE participant = ?" if pid else "") + " ORDER BY started"
            rows = [dict(r) for r in con.execute(q, (pid,) if pid else ())]
        for r in rows:
            r["summary"] = json.loads(r["summary"]) if r["summary"] else None
        return rows

    def interrupted(self) -> list[str]:
        """Sessions left 'running' by a console that stopped: marked interrupted (the participant stays at the
        session's step, the experimenter starts it again). Returns their ids."""
        with self.connect() as con:
            ids = [r["id"] for r in con.execute("SELECT id FROM sessions WHERE status = 'running'")]
            con.execute("UPDATE sessions SET status = 'interrupted', ended = ?, outcome = 'the console stopped' "
                        "WHERE status = 'running'", (time.time(),))
        return ids

    # --- notes ------------------------------------------------------------------------------------------
    def note(self, pid: str | None, text: str) -> None:
        text = text.strip()
        if not text or len(text) > 4000:
            raise LabError("a note is 1-4000 characters")
        with self.connect() as con:
            con.execute("INSERT INTO notes (participant, text, at) VALUES (?, ?, ?)", (pid, text, time.time()))

    def notes(self, pid: str | None = None) -> list[dict]:
        with self.connect() as con:
            q = "SELECT * FROM notes" + (" WHERE participant = ?" if pid else "") + " ORDER BY at"
            return [dict(r) for r in con.execute(q, (pid,) if pid else ())]

    # --- login codes --------------------------------------------------------------------------------------
    def new_code(self, pid: str, minutes: float) -> str:
        """A short code the participant types on the tablet (valid ``minutes``; a new one replaces it). Only its
        hash is stored."""
        self.participant(pid)
        code = "".join(secrets.choice(CODE_ALPHABET) for _ in range(6))
        with self.connect() as con:
            con.execute("INSERT OR REPLACE INTO login_codes VALUES (?, ?, ?)", (pid, _hash(code), time.time() + minutes * 60))
        return f"{code[:3]}-{code[3:]}"

    def code_owner(self, code: str) -> str:
        """The participant a typed code logs in; LabError when it is unknown or expired."""
        with self.connect() as con:
            row = con.execute("SELECT participant, expires FROM login_codes WHERE code_hash = ?", (_hash(code),)).fetchone()
        if row is None:
            raise LabError("unknown code: check it, or ask the experimenter for a new one")
        if row["expires"] < time.time():
            raise LabError("this code has expired: ask the experimenter for a new one")
        return row["participant"]

    # --- withdrawal ---------------------------------------------------------------------------------------
    def withdraw(self, pid: str) -> list[Path]:
        """Delete the participant from every table and their session folders; returns the folders removed."""
        sessions = self.sessions(pid)
        self.participant(pid)
        with self.connect() as con:
            for table in PARTICIPANT_TABLES:
                con.execute(f"DELETE FROM {table} WHERE {'id' if table == 'participants' else 'participant'} = ?", (pid,))
        removed = []
        root = (self.folder / "sessions").resolve()
        for s in sessions:
            folder = Path(s["folder"]).resolve()
            if folder.is_dir() and root in folder.parents:  # never anything outside the study's sessions folder
                shutil.rmtree(folder)
                removed.append(folder)
        self.vacuum()
        return removed

    def vacuum(self) -> None:
        """Overwrite the freed pages, so that a withdrawn participant's rows are not in the file either."""
        con = sqlite3.connect(self.path)
        try:
            con.execute("VACUUM")
        finally:
            con.close()


__all__ = ["StudyDB", "LabError", "PARTICIPANT_TABLES", "CODE_ALPHABET"]
