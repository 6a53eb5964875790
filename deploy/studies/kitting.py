"""The kitting study of 000 on simulated participants.

IV.A.2 / IV.D: each participant runs Tasks 1-3 on patterns B, C and D in one of the
six orders (balanced); V.A.3: the groups lead / collaborative-lead /
collaborative-follow / follow (17 / 20 / 4 / 3 of 48; the rest any persona). Each
participant is its group's persona with its own spread of the persona's parameters
and its own seeds. The analyses of V.B are in deploy/studies/kitting_analysis.py, the figures
in deploy/studies/kitting_figures.py."""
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

from deploy.reports.html import esc, fmt, table
from deploy.team.paths import KITTING_PERSONAS, data_path
from .base import StudyKind
from .param_tables import planner_params, section, team_of
from . import sweep as sweep_mod
from .sessions import SessionSpec, default_jobs, run_sessions
from .sweep import Sweep, sweep_points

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
    sweep: Sweep | None = None  # run the design at every point of a parameter sweep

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


def check_sweep(study: KittingStudy) -> None:
    from agents.kitting.persona import KittingPersona

    sweep_mod.check(study.sweep, data_path(study.team), KittingPersona)


def point_sessions(study: KittingStudy, people: list[dict], seed: int, k: int, point: dict) -> list[SessionSpec]:
    """The study's sessions at point k: every participant's persona with the point's values, the peers'
    params with the point's; the same seeds at every point, so points differ only in the parameters."""
    out = []
    for spec in sessions(study, people, seed):
        params = sweep_mod.apply(point, spec.params, study.participant)
        out.append(SessionSpec(name=f"x{k:03d}-{spec.name}", team_file=spec.team_file, seed=spec.seed,
                               choices=spec.choices, params=params))
    return out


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
                      jobs: int | None, console: Console | None = None, cluster: str | None = None) -> dict:
    from . import kitting_analysis, kitting_figures

    console = console or Console(stderr=True)
    study = load_kitting_study(path, raw)
    n = participants or study.participants
    seed = study.seed if seed is None else seed
    people = design(study, n, seed)
    out.mkdir(parents=True, exist_ok=True)
    what = {k: v for k, v in msgspec.to_builtins(study).items() if k != "jobs"}  # jobs may change on resume
    if study.sweep is not None:
        check_sweep(study)
    plan = json.loads(json.dumps({"study_file": str(path), "study": what, "participants": n, "seed": seed,
                                  "design": people} | ({"points": sweep_points(study.sweep)} if study.sweep else {})))
    plan_file = out / "study.json"
    if plan_file.exists() and json.loads(plan_file.read_text()) != plan:
        raise ValueError(f"{out} holds another study (its study.json differs): resume with the same file, "
                         f"--participants and --seed, or give another --out")
    plan_file.write_text(json.dumps(plan, indent=1))
    jobs = jobs or study.jobs or default_jobs()
    if study.sweep is not None:
        return run_sweep(study, path, people, n, seed, out, jobs, console, cluster)
    specs = sessions(study, people, seed)
    console.print(f"kitting study: {n} participants x {len(study.patterns)} tasks = {len(specs)} sessions, "
                  f"{jobs} at once, results in {out}")
    # a finished study run again (to redo some sessions or only the analyses) adds to its wall time
    summary_file = out / "summary.json"
    earlier = json.loads(summary_file.read_text()).get("wall_seconds", 0.0) if summary_file.exists() else 0.0
    t0 = time.time()
    summaries = run_sessions(specs, out, jobs, console=console, label="sessions", cluster=cluster)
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
        "wall_seconds": round(wall, 1), "jobs": jobs, "cluster": cluster,
        "mean_realtime_factor": round(sum(rtfs) / len(rtfs), 2) if rtfs else None,
        "participant_records": people, **analysis,
    }
    summary_file.write_text(json.dumps(summary, indent=1))
    figures = kitting_figures.draw_all(summary, out / "figures")
    summary["figure_files"] = [str(f.relative_to(out)) for f in figures]
    summary_file.write_text(json.dumps(summary, indent=1))
    print_findings(summary, console)
    return summary


def run_sweep(study: KittingStudy, path: Path, people: list[dict], n: int, seed: int, out: Path, jobs: int,
              console: Console, cluster: str | None) -> dict:
    """The design at every point of the sweep; DIR/summary.json has one row per point with its findings."""
    import copy

    from . import kitting_analysis

    points = sweep_points(study.sweep)
    by_point = [point_sessions(study, people, seed, k, pt) for k, pt in enumerate(points)]
    specs = [s for ss in by_point for s in ss]
    console.print(f"kitting sweep: {len(points)} points x {n} participants x {len(study.patterns)} tasks = "
                  f"{len(specs)} sessions, results in {out}")
    t0 = time.time()
    summaries = run_sessions(specs, out, jobs, console=console, label="sessions", cluster=cluster)
    rows = []
    for k, (point, ss) in enumerate(zip(points, by_point)):
        at = copy.deepcopy(people)
        for p in at:
            p["params"] = {**p["params"], **point["persona"]}
            mine = [s for s in ss if s.name.startswith(f"x{k:03d}-{p['id']}-")]
            p["sessions"] = [session_record(out / "sessions" / s.name, summaries[s.name], task, study.participant)
                             for task, s in enumerate(mine, start=1)]
        analysis = kitting_analysis.analyse(at, degree=study.op_degree, t0=study.op_t0)
        rows.append({"point": k, **point, "sessions": len(ss),
                     "completed": sum(summaries[s.name].get("outcome") in ("completed",) for s in ss),
                     "op_by_group": {g: v.get("mean") for g, v in analysis["fig10_op_by_group"]["groups"].items()},
                     "findings": analysis["findings"]})
    summary = {"study": "kitting", "study_file": str(path), "participants": n, "seed": seed,
               "sweep": msgspec.to_builtins(study.sweep), "sessions": len(specs),
               "completed": sum(r["completed"] for r in rows), "wall_seconds": round(time.time() - t0, 1),
               "jobs": jobs, "cluster": cluster, "points": rows}
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    t = Table(title=f"kitting sweep: {len(rows)} points, {summary['completed']} of {len(specs)} sessions completed")
    t.add_column("point")
    t.add_column("parameters")
    t.add_column("findings as the paper", justify="right")
    for r in rows:
        t.add_row(str(r["point"]), sweep_mod.describe(r),
                  f"{sum(f['holds'] for f in r['findings'])} of {len(r['findings'])}")
    console.print(t)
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


class KittingKind(StudyKind):
    """000's study: participants in persona groups, each doing the patterns in its order."""
    name = "kitting"
    title = "Kitting study (000, To Lead or to Follow?)"
    captions = {
        "fig10_op_by_group.png": ("Estimated preference by group", "000 Fig. 10",
                                  "The robot's estimate of each participant's overall preference to follow (op: the "
                                  "area from t0 under the degree-4 fit of the estimated following preference, V.B.1), "
                                  "by the persona group the participant was drawn from; bars: mean and standard error."),
        "fig11_op_by_pattern.png": ("op by pattern", "000 Fig. 11",
                                    "op per session by colour pattern, with the Kruskal-Wallis test."),
        "fig12_assigned_by_pattern.png": ("Subtasks the robot assigned, by pattern", "000 Fig. 12",
                                          "Subtasks the robot assigned to the participant (R2) per session, by "
                                          "pattern."),
        "fig13_colors.png": ("Block colours done and assigned by each member", "000 Fig. 13",
                             "Per block colour: blocks each member placed, and subtasks each assigned to the other, "
                             "per session."),
        "fig14_correlations.png": ("Estimated following preference and assignments", "000 Fig. 14",
                                   "Per participant: op (mean over tasks) against the subtasks the robot assigned to "
                                   "the participant and those the participant assigned to the robot, with Pearson's "
                                   "r."),
        "fig15_belief_traces.png": ("The robot's estimates over time", "000 Fig. 15",
                                    "Following preference and error-proneness as the robot estimated them over "
                                    "normalised time, for participants chosen across personas (one line per task)."),
    }

    def run(self, path, raw, *, participants, seed, out, jobs, console, cluster) -> dict:
        return run_kitting_study(path, raw, participants=participants, seed=seed, out=out, jobs=jobs,
                                 console=console, cluster=cluster)

    def parameters(self, study_path: Path, raw: dict) -> list[dict]:
        import dataclasses

        from agents.kitting.persona import load_kitting_personas
        from planner.kitting.peer import PlannerSettings
        from planner.kitting.planner import PlannerParams

        from deploy.team.paths import KITTING_PERSONAS

        _, team = team_of(raw, "deploy/kitting.toml")
        presets = load_kitting_personas(KITTING_PERSONAS)
        names = [*raw.get("groups", {}), *raw.get("other", ())]
        used = {n: msgspec.structs.asdict(presets[n]) for n in names if n in presets}
        name, params = planner_params(team, "planner")
        settings = msgspec.convert(params, PlannerSettings) if params is not None else PlannerSettings()
        planner = dataclasses.replace(PlannerParams(), timing=settings.timing)
        lockstep = team.clock.mode == "lockstep"
        if lockstep:  # as planner.kitting.peer runs it: bounded by work, not seconds
            planner = planner.with_work_limit(settings.lockstep_nodes)
        how = "lockstep: work limits of the planner peer's lockstep_nodes" if lockstep else team.clock.mode
        jitter = raw.get("jitter")
        return [
            section("kitting personas", "agents.kitting.persona.KittingPersona", presets=used,
                     note=f"{KITTING_PERSONAS}: the study's groups and others"
                          + (f"; each participant's values differ from its preset's by up to {jitter} (jitter)"
                             if jitter else "")),
            section("kitting planner peer", "planner.kitting.peer.PlannerSettings", msgspec.structs.asdict(settings),
                     note=f"peer {name!r} of the study's team, resolved as the launcher does"),
            section("kitting nominal timing", "protocols.kitting.KittingTiming", dataclasses.asdict(settings.timing)),
            section("kitting planner", "planner.kitting.planner.PlannerParams",
                     {f.name: getattr(planner, f.name) for f in dataclasses.fields(planner)
                      if f.name not in ("timing", "belief", "allocation", "schedule")}),
            section("kitting estimator", "planner.kitting.belief.BeliefParams", dataclasses.asdict(planner.belief)),
            section("kitting estimator grid", "planner.kitting.belief"),
            section("kitting allocation", "planner.kitting.allocation.AllocationParams",
                     dataclasses.asdict(planner.allocation), note=how),
            section("kitting scheduling", "planner.kitting.scheduling.ScheduleParams",
                     dataclasses.asdict(planner.schedule), note=how),
        ]

    def design_html(self, summary: dict, design: dict) -> str:
        spec = design.get("study", {})
        rows = [(p.get("id"), p.get("group"), p.get("persona"), " → ".join(p.get("order", [])),
                 ", ".join(f"{k} {fmt(v)}" for k, v in (p.get("params") or {}).items()))
                for p in design.get("design") or summary.get("participant_records", [])]
        head = (f"<p>{esc(summary.get('participants'))} simulated participants, seed {esc(summary.get('seed'))}, "
                f"patterns {esc(', '.join(spec.get('patterns', [])))}, groups "
                f"{esc(', '.join(f'{g} {n}' for g, n in (spec.get('groups') or {}).items()))}; each participant "
                f"its group's persona with a spread of ±{esc(spec.get('jitter', '?'))} on its parameters; team "
                f"file {esc(spec.get('team', ''))}.</p>")
        return head + table(["participant", "group", "persona", "pattern order", "persona parameters"], rows)

    def redraw(self, summary: dict, figures: Path) -> None:
        if "fig10_op_by_group" in summary:  # a sweep's summary has points, not figures
            from .kitting_figures import draw_all

            draw_all(summary, figures)
