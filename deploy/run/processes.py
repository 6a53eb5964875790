"""A team's processes and what a run leaves: one peer's process, the run's result, the peers table of the
record, the summary printed at the end."""
from __future__ import annotations

import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from rich.console import Console
from rich.table import Table

from protocols.messages import SessionEnd

from deploy.record.recorder import open_db
from deploy.team.teamfile import PeerEntry, TeamFile


class LaunchError(RuntimeError):
    """A run could not go on; the message says which peer and why."""


@dataclass
class PeerProcess:
    entry: PeerEntry
    log_path: Path
    proc: subprocess.Popen | None = None
    started: float = 0.0
    ended: float | None = None
    exit_code: int | None = None
    expected_exit: bool = False  # ended by the fault plan or by the launcher
    instance: int = 0  # 0 for the first process of a member, n for its n-th restart

    @property
    def pid(self) -> int | None:
        return self.proc.pid if self.proc else None

    def log_tail(self, lines: int = 15) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return "(no log)"


@dataclass
class RunResult:
    outcome: str  # completed | max_time | failed
    reason: str
    summary: dict = field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        return {"completed": 0, "max_time": 3}.get(self.outcome, 1)


def scenario_outcome(team: TeamFile, session_end: SessionEnd | None) -> dict:
    """The scenario's own outcome keys (a kitting session: persona, pattern, who placed what...)."""
    out = dict(session_end.details) if session_end else {}
    people = [p for p in team.peers if p.kind in ("human", "tablet")]
    if people:  # a simulated participant's persona; a person (at a tablet, or an external peer) has none
        first = people[0]
        out.setdefault("persona", "person at the tablet" if first.kind == "tablet" else "external" if first.external
                       else first.params.get("persona", "collaborative-follow"))
    if "pattern" in team.scenario_params:
        out.setdefault("pattern", team.scenario_params["pattern"])
    return out


def write_peers(db: Path, processes: list[PeerProcess]) -> None:
    con = open_db(db)
    with con:
        con.executemany("INSERT INTO peers(name, kind, pid, started, ended, exit_code, instance) VALUES (?,?,?,?,?,?,?)",
                        [(pp.entry.name, pp.entry.kind, pp.pid, pp.started, pp.ended, pp.exit_code, pp.instance)
                         for pp in processes])
    con.close()


def print_summary(console: Console, s: dict) -> None:
    t = Table(title=f"{s['team']} / {s['scenario']}: {s['outcome']}", show_header=False)
    t.add_row("seed", str(s["seed"]))
    t.add_row("clock", f"{s['clock']['mode']} (dt {s['clock']['dt']} s)")
    t.add_row("simulated", f"{s['sim_duration']:.1f} s")
    t.add_row("wall", f"{s['wall_duration']:.1f} s, of which the session {s['run_wall_duration']:.1f} s "
                      f"(x{s['realtime_factor'] or 0:.1f} real time)")
    for k, v in s["figures"].items():
        t.add_row(k, f"{v:g}" if isinstance(v, float) else str(v))
    t.add_row("peers", ", ".join(f"{p['name']}[{p['pid']}]={p['exit_code']}" for p in s["peers"]))
    console.print(t)
    for w in s.get("pace_warnings", ()):
        console.print(f"[yellow]warning: {w}[/]")
    if s["outcome"] != "completed":
        console.print(f"[red]{s['reason']}[/]")
