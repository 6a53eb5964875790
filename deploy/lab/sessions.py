"""The task sessions of a lab study, run by the console: the step's team file with the design's condition, the
participant's member on the tablet page (its own login token from the launcher), the experimenter's live view;
each on a thread of the console with the real launcher. A session with a SAGAT probe that ``ends`` is concluded
by the experimenter's session end once the participant's answers are in the recording (001 6.2.1: "the
experiment concluded following administration of the questionnaire"). The session's place is in the database:
a console that stops leaves it "interrupted" and the participant on the step (see StudyDB.interrupted)."""
from __future__ import annotations

import io
import json
import sqlite3
import threading
import time
from pathlib import Path

import msgspec
from rich.console import Console

from deploy.run.estop_command import send_estop
from deploy.run.launcher import LaunchError, Launcher
from deploy.studies.lab import LabStudy
from deploy.studies.labdb import LabError
from deploy.studies.procedure import Session
from deploy.team.paths import data_path
from deploy.team.teamfile import TeamFileError, load_team, with_choices

TABLET_SCENARIOS = ("kitting", "kitting-lite", "fetchbuild")  # what the tablet page serves (deploy/web/tablet)
SAGAT_END = "the session concluded after the SAGAT probe (001 6.2.1)"
SAGAT_GRACE_S = 10.0  # wall s the planner has to score the answers and end the session itself (question 17 scored)


class Running:
    def __init__(self, sid: str, pid: str, key: str, folder: Path, launcher: Launcher, step: Session):
        self.sid, self.pid, self.key, self.folder, self.launcher, self.step = sid, pid, key, folder, launcher, step
        self.thread: threading.Thread | None = None
        self.log = io.StringIO()

    def tablet_url(self) -> str | None:
        f = self.folder / "tablets" / f"{self.step.participant}.json"
        try:
            info = json.loads(f.read_text())
        except (OSError, ValueError):
            return None
        return info.get("login_url") or info.get("url")

    def live_url(self) -> str | None:
        try:
            return (self.folder / "live.url").read_text().strip() or None
        except OSError:
            return None


def team_for(study: LabStudy, step: Session, condition: str, host: str, simulated: bool = False):
    """The step's team file with its condition set and the participant on the tablet page (``simulated``: a dry
    run's participant: the team's own simulated member stays, on the team file's clock)."""
    try:
        team = load_team(data_path(step.team))
    except (TeamFileError, OSError, ValueError) as e:
        raise LabError(f"session {step.id!r}: {e}") from None
    if not simulated and team.scenario not in TABLET_SCENARIOS:
        raise LabError(f"session {step.id!r}: the {team.scenario} team has no tablet page yet (the tablet serves "
                       f"{' and '.join(TABLET_SCENARIOS)}): a person cannot play {step.participant!r} in it")
    if condition:
        try:
            team = with_choices(team, **{study.proc.design.factor: condition})
        except ValueError as e:
            raise LabError(f"session {step.id!r}, condition {condition!r}: {e}") from None
    if step.sagat is not None:
        team = msgspec.structs.replace(team, scenario_params={**team.scenario_params, "sagat_at": step.sagat.at,
                                                              "sagat_ends": step.sagat.ends})  # the planner ends it
    if not any(p.name == step.participant and not p.external for p in team.peers):
        raise LabError(f"session {step.id!r}: the team has no member {step.participant!r} to put on the tablet")
    if simulated:  # its persona answers what it has a model for (the SAGAT probe from its memory)
        return team, msgspec.structs.replace(team.clock, **({"max_time": step.max_time} if step.max_time else {}))
    params = {"body": step.body, "host": host, "port": 0, "login": "on" if step.secure else "auto"}
    peers = tuple(msgspec.structs.replace(p, kind="tablet", params=params, lockstep=False)
                  if p.name == step.participant else p for p in team.peers)
    team = msgspec.structs.replace(team, peers=peers)
    if step.secure:
        team = msgspec.structs.replace(team, security=msgspec.structs.replace(team.security, enabled="on"))
    clock = msgspec.structs.replace(team.clock, mode=step.clock, speed=step.speed,
                                    **({"max_time": step.max_time} if step.max_time else {}))
    return team, clock


class Sessions:
    """The console's running sessions (one per participant at most)."""

    def __init__(self, study: LabStudy, host: str = "127.0.0.1", on_change=None):
        self.study, self.host = study, host
        self.on_change = on_change or (lambda: None)
        self.running: dict[str, Running] = {}
        self._lock = threading.Lock()

    def of(self, pid: str) -> Running | None:
        with self._lock:
            return self.running.get(pid)

    def start(self, pid: str) -> str:
        now = self.study.current(pid)
        if now is None or not isinstance(now.step, Session):
            raise LabError(f"{pid} is not at a session step" + (f" (on {now.key!r})" if now else ""))
        with self._lock:
            if pid in self.running:
                raise LabError(f"{pid}'s session is running already")
        simulated = bool(self.study.db.participant(pid)["simulated"])
        team, clock = team_for(self.study, now.step, now.condition, self.host, simulated)
        n = len([s for s in self.study.db.sessions(pid) if s["step"] == now.key]) + 1
        folder = self.study.sessions_dir / f"{pid}-{now.key}-{n}"
        live = f"{self.host}:0" if clock.mode != "lockstep" else None
        log = io.StringIO()
        try:
            launcher = Launcher(team, folder, clock=clock, console=Console(file=log, width=160), progress=False,
                                live=live)
        except (LaunchError, ValueError) as e:
            raise LabError(f"the session cannot start: {e}") from None
        sid = self.study.db.session_started(pid, now.key, now.condition, folder)
        run = Running(sid, pid, now.key, folder, launcher, now.step)
        run.log = log
        with self._lock:
            self.running[pid] = run
        run.thread = threading.Thread(target=self._run, args=(run,), name=f"session-{sid}", daemon=True)
        run.thread.start()
        if now.step.sagat is not None and now.step.sagat.ends and not simulated:  # a dry run plays on: Q17 scored
            threading.Thread(target=self._conclude_after_sagat, args=(run,), daemon=True).start()
        self.on_change()
        return sid

    def _run(self, run: Running) -> None:
        summary, status, outcome = None, "failed", ""
        try:
            result = run.launcher.run()
            summary = result.summary
            outcome = f"{result.outcome}: {result.reason}"
            status = "ended"
        except Exception as e:  # noqa: BLE001 - a session's failure is the experimenter's to see, not the console's end
            outcome = f"failed: {e}"
        if summary is None and (run.folder / "summary.json").exists():
            summary = json.loads((run.folder / "summary.json").read_text())
        self.study.db.session_ended(run.sid, status, outcome, summary)
        with self._lock:
            self.running.pop(run.pid, None)
        if status == "ended":
            try:
                self.study.advance(run.pid, run.key)
            except LabError:
                pass  # withdrawn meanwhile, or moved on by the experimenter
        self.on_change()

    def _conclude_after_sagat(self, run: Running) -> None:
        db = run.folder / "session.sqlite"
        while run.thread is not None and run.thread.is_alive():
            if db.exists():
                try:
                    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5)
                    try:
                        answered = con.execute("SELECT 1 FROM messages WHERE kind = 'sagat_answer' LIMIT 1").fetchone()
                    finally:
                        con.close()
                except sqlite3.Error:
                    answered = None
                if answered:  # the planner scores it and ends the session (sagat_ends); this is the fallback
                    end = time.monotonic() + SAGAT_GRACE_S
                    while run.thread.is_alive() and time.monotonic() < end:
                        time.sleep(0.2)
                    if run.thread.is_alive():
                        self.end(run.pid, SAGAT_END)
                    return
            time.sleep(0.3)

    def end(self, pid: str, reason: str = "the experimenter ended the session") -> None:
        """The experimenter's session end (the launcher takes it from the experimenter's credential)."""
        run = self.of(pid)
        if run is None:
            raise LabError(f"{pid} has no session running")
        send_session_end(run.launcher, reason)

    def estop(self, pid: str, release: bool = False) -> None:
        run = self.of(pid)
        if run is None:
            raise LabError(f"{pid} has no session running")
        if not (run.folder / "endpoint.json").exists():
            raise LabError("the session's router is not up yet")
        send_estop(str(run.folder), engaged=not release, reason="the experimenter's console")

    def stop_all(self) -> None:
        for pid in list(self.running):
            try:
                self.end(pid, "the console is stopping")
            except Exception:  # noqa: BLE001 - stop what can be stopped
                pass
        for run in list(self.running.values()):
            if run.thread is not None:
                run.thread.join(60)


def send_session_end(launcher: Launcher, reason: str) -> None:
    import zenoh

    from protocols import codec
    from protocols.keys import TeamKeys
    from protocols.messages import SessionEnd
    from protocols.session import ZenohSettings, open_session

    if not launcher.endpoint:
        raise LabError("the session's router is not up yet")
    keys = TeamKeys(launcher.team.team)
    tk = launcher.team_keys
    s = open_session(ZenohSettings(mode="client", connect=(launcher.endpoint,),
                                   credential=str(tk.credential("experimenter")) if tk else "",
                                   root_ca=str(tk.ca) if tk and launcher.tls else ""))
    try:
        env = codec.make(keys.team, "experimenter", int(time.time()), 0.0, SessionEnd(reason=reason))
        s.put(keys.session, codec.encode(env), congestion_control=zenoh.CongestionControl.BLOCK)
        time.sleep(0.3)
    finally:
        s.close()


def dry_run(study: LabStudy, sessions: Sessions, pid: str) -> None:
    """Take a simulated participant through the whole procedure: its sessions run with the team's simulated
    member, every other step is left unanswered and marked "not simulated" (LabStudy.skip_simulated)."""
    while (now := study.current(pid)) is not None:
        if isinstance(now.step, Session):
            sessions.start(pid)
            run = sessions.of(pid)
            if run is not None and run.thread is not None:
                run.thread.join()
            if study.current(pid) == now:  # the session failed: the experimenter sees it, the dry run stops
                return
        else:
            study.skip_simulated(pid, now.key)
        sessions.on_change()


__all__ = ["dry_run", "Sessions", "Running", "team_for", "send_session_end", "SAGAT_END", "TABLET_SCENARIOS"]
