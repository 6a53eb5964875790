"""The kitting study of 000 on simulated participants.

IV.A.2 / IV.D: each participant runs Tasks 1-3 on patterns B, C and D in one of the
six orders (balanced); V.A.3: the groups lead / collaborative-lead /
collaborative-follow / follow (17 / 20 / 4 / 3 of 48; the rest any persona). Each
participant is its group's persona with its own spread of the persona's parameters
and its own seeds. The analyses of V.B are in deploy/kitting_analysis.py, the figures
in deploy/kitting_figures.py."""
from __future__ import annotations

import itertools
import json
import random
import sqlite3
import time
from pathlib import Path
from typing import Any

import msgspec
from rich.console import Console
from rich.table import Table

from .paths import KITTING_PERSONAS
from .sessions import SessionSpec, default_jobs, run_sessions

JITTERED = ("follow", "assign", "wait_for_robot", "recall", "defer_unsure")  # what differs within a group


class KittingStudy(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    study: str = "kitting"
    description: str = ""
    team: str = "deploy/kitting.toml"  # the session of every task
    participant: str = "participant"  # the team file's simulated participant
    participants: int = 48
    seed: int = 1
    patterns: tuple[str, ...] = ("B", "C", "D")  # Tasks 1-3 in one of their orders
    groups: dict[str, int] = msgspec.field(  # V.A.3
        default_factory=lambda: {"lead": 17, "collaborative-lead": 20, "collaborative-follow": 4, "follow": 3})
    other: tuple[str, ...] = ("error-prone", "late-drop")  # personas of the rest (group "other")
    jitter: float = 0.05  # +- spread of a participant's persona parameters around its group's
    jobs: int = 0  # sessions at once; 0: one per core
    op_degree: int = 4  # V.B.1: the polynomial fitted to the estimated preference
    op_t0: float = 0.2  # V.B.1: op is its area from t0 to 1

    def __post_init__(self) -> None:
        if self.participants < 1:
            raise ValueError("participants must be at least 1")
        if sum(self.groups.values()) > self.participants:
            raise ValueError(f"the groups hold {sum(self.groups.values())} participants, more than {self.participants}")
        if sum(self.groups.values()) < self.participants and not self.other:
            raise ValueError("name personas in `other` for the participants outside the groups")
        if not 0.0 <= self.jitter <= 0.5:
            raise ValueError("jitter must be within [0, 0.5]")
        if not 0.0 <= self.op_t0 < 1.0 or self.op_degree < 1:
            raise ValueError("op_t0 must be within [0, 1) and op_degree at least 1")


def load_kitting_study(path: Path, raw: dict[str, Any]) -> KittingStudy:
    try:
        return msgspec.convert(raw, KittingStudy)
    except (msgspec.ValidationError, ValueError) as e:
        raise ValueError(f"{path}: {e}") from None


def group_sizes(study: KittingStudy, n: int) -> dict[str, int]:
    """The study's groups scaled to n participants (largest remainder), each group kept
    while there are participants for it; 'other' takes the rest."""
    total = study.participants
    wanted = {**study.groups, "other": total - sum(study.groups.values())}
    wanted = {g: c for g, c in wanted.items() if c > 0}
    exact = {g: n * c / total for g, c in wanted.items()}
    sizes = {g: int(x) for g, x in exact.items()}
    for g in sorted(exact, key=lambda g: exact[g] - sizes[g], reverse=True)[: n - sum(sizes.values())]:
        sizes[g] += 1
    for g in wanted:  # a small study still has every group while it can
        while sizes[g] == 0 and max(sizes.values()) > 1:
            sizes[max(sizes, key=sizes.get)] -= 1
            sizes[g] += 1
    return {g: c for g, c in sizes.items() if c > 0}


def design(study: KittingStudy, n: int, seed: int) -> list[dict]:
    """Every participant: id, group, persona, pattern order and persona parameters."""
    from agents.kitting.persona import load_kitting_personas

    presets = load_kitting_personas(KITTING_PERSONAS)
    for name in [*study.groups, *study.other]:
        if name not in presets:
            raise ValueError(f"the study names persona {name!r}; presets: {', '.join(presets)}")
    orders = list(itertools.permutations(study.patterns))
    people = []
    for group, size in group_sizes(study, n).items():
        for k in range(size):
            people.append((group, study.other[k % len(study.other)] if group == "other" else group))
    out = []
    for i, (group, persona_name) in enumerate(people):
        rng = random.Random(f"{seed}:participant:{i}")
        base = presets[persona_name]
        params = {f: round(min(1.0, max(0.0, getattr(base, f) + rng.uniform(-study.jitter, study.jitter))), 3)
                  for f in JITTERED}
        out.append({"id": f"P{i + 1:02d}", "group": group, "persona": persona_name,
                    "order": list(orders[i % len(orders)]), "params": params})
    return out


def sessions(study: KittingStudy, people: list[dict], seed: int) -> list[SessionSpec]:
    return [SessionSpec(name=f"{p['id']}-T{task}-{pattern}", team_file=study.team,
                        seed=seed * 100_000 + int(p["id"][1:]) * 10 + task,
                        choices={"persona": p["persona"], "pattern": pattern},
                        params={study.participant: {"overrides": p["params"]}})
            for p in people for task, pattern in enumerate(p["order"], start=1)]


def belief_trace(db: Path) -> list[tuple[float, float, float]]:
    """(time, mean following, mean error) of every belief the planner published."""
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        rows = con.execute("SELECT time, body FROM messages WHERE kind = 'belief' ORDER BY time, id").fetchall()
    finally:
        con.close()
    out = []
    for t, body in rows:
        b = json.loads(body)
        out.append((float(t), float(b["mean_following"]), float(b["mean_error"])))
    return out


def session_record(folder: Path, summary: dict, task: int, participant: str) -> dict:
    fig = summary.get("figures", {})
    return {
        "task": task, "participant": participant, "pattern": summary.get("pattern"), "outcome": summary.get("outcome"),
        "makespan": summary.get("makespan", fig.get("makespan")),
        "wall": summary.get("wall_duration"), "realtime_factor": summary.get("realtime_factor"),
        "figures": fig, "placed_by_color": summary.get("placed_by_color", {}),
        "assigned_by_color": summary.get("assigned_by_color", {}),
        "trace": belief_trace(folder / "session.sqlite") if (folder / "session.sqlite").exists() else [],
    }


def run_kitting_study(path: Path, raw: dict, *, participants: int | None, seed: int | None, out: Path,
                      jobs: int | None, console: Console | None = None) -> dict:
    from . import kitting_analysis, kitting_figures

    console = console or Console(stderr=True)
    study = load_kitting_study(path, raw)
    n = participants or study.participants
    seed = study.seed if seed is None else seed
    people = design(study, n, seed)
    out.mkdir(parents=True, exist_ok=True)
    what = {k: v for k, v in msgspec.to_builtins(study).items() if k != "jobs"}  # jobs may change on resume
    plan = json.loads(json.dumps({"study_file": str(path), "study": what, "participants": n, "seed": seed,
                                  "design": people}))
    plan_file = out / "study.json"
    if plan_file.exists() and json.loads(plan_file.read_text()) != plan:
        raise ValueError(f"{out} holds another study (its study.json differs): resume with the same file, "
                         f"--participants and --seed, or give another --out")
    plan_file.write_text(json.dumps(plan, indent=1))
    specs = sessions(study, people, seed)
    jobs = jobs or study.jobs or default_jobs()
    console.print(f"kitting study: {n} participants x {len(study.patterns)} tasks = {len(specs)} sessions, "
                  f"{jobs} at once, results in {out}")
    # a finished study run again (to redo some sessions or only the analyses) adds to its wall time
    summary_file = out / "summary.json"
    earlier = json.loads(summary_file.read_text()).get("wall_seconds", 0.0) if summary_file.exists() else 0.0
    t0 = time.time()
    summaries = run_sessions(specs, out, jobs, console=console, label="sessions")
    wall = time.time() - t0 + earlier
    for p in people:
        p["sessions"] = [session_record(out / "sessions" / s.name, summaries[s.name], task,
                                        study.participant)
                         for task, s in enumerate((s for s in specs if s.name.startswith(p["id"] + "-")), start=1)]
    analysis = kitting_analysis.analyse(people, degree=study.op_degree, t0=study.op_t0)
    rtfs = [s["realtime_factor"] for p in people for s in p["sessions"] if s.get("realtime_factor")]
    summary = {
        "study": "kitting", "study_file": str(path), "participants": n, "seed": seed,
        "sessions": len(specs), "completed": sum(1 for s in summaries.values() if s.get("outcome") in ("completed",)),
        "wall_seconds": round(wall, 1), "jobs": jobs,
        "mean_realtime_factor": round(sum(rtfs) / len(rtfs), 2) if rtfs else None,
        "participant_records": people, **analysis,
    }
    summary_file.write_text(json.dumps(summary, indent=1))
    figures = kitting_figures.draw_all(summary, out / "figures")
    summary["figure_files"] = [str(f.relative_to(out)) for f in figures]
    summary_file.write_text(json.dumps(summary, indent=1))
    print_findings(summary, console)
    return summary


def print_findings(summary: dict, console: Console) -> None:
    t = Table(title=f"kitting study: {summary['participants']} participants, {summary['completed']} of "
                    f"{summary['sessions']} sessions completed")
    t.add_column("finding of V.B")
    t.add_column("here")
    t.add_column("as the paper", justify="center")
    for f in summary["findings"]:
        t.add_row(f["finding"], f["value"], "[green]yes[/]" if f["holds"] else "[red]no[/]")
    console.print(t)
    console.print(f"wall time {summary['wall_seconds']:.0f} s ({summary['jobs']} sessions at once), "
                  f"mean real-time factor {summary['mean_realtime_factor']}")
