"""The decision-authority study of 003 (IV.H, V.B) over simulated participants.

Every participant works under the three authority conditions (manual, semi-autonomous, autonomous)
in one of the 3! = 6 orders, the orders balanced over the participants (participant i takes order
i mod 6). Each session is a full team run (deploy/study.py) in DIR/sessions/<name>/; a session whose
summary.json says it completed is not run again, so an interrupted study resumes. DIR/summary.json holds every session's figures and, per condition,
assembly and rescheduling time with the paper's tests: the repeated-measures ANOVA (003 V.B), the
Friedman test, and one-sided paired t-tests and Wilcoxon signed-rank tests between conditions.

    mixteam study deploy/fetchbuild-study.toml [--participants N] [--seed S] [--out DIR] [--jobs J]
"""
from __future__ import annotations

import itertools
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import msgspec

from protocols.messages import AUTHORITY_MODES

from .paths import data_path
from .sweep import Sweep

CONDITIONS = AUTHORITY_MODES
MEASURES = ("assembly_time", "rescheduling_time")


class StudyFile(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    study: str = "fetchbuild"
    team: str = "deploy/fetchbuild-nominal.toml"
    description: str = ""
    participants: int = 12
    seed: int = 1
    preference: str = "neutral"
    personas: tuple[str, ...] = ("average",)
    conditions: tuple[str, ...] = CONDITIONS
    clock: str | None = None  # lockstep | fast | realtime (default: the team file's)
    out: str = "runs/fetchbuild-study"
    participant: str = "subject"  # the team file's simulated participant (a sweep's persona values go to it)
    sweep: Sweep | None = None  # run the design at every point of a parameter sweep (deploy/sweep.py)

    def __post_init__(self) -> None:
        if self.study != "fetchbuild":
            raise ValueError(f"not a fetch/build study (study = {self.study!r})")
        if sorted(self.conditions) != sorted(CONDITIONS):
            raise ValueError(f"conditions must be {CONDITIONS} in any order")
        if self.participants < 1:
            raise ValueError("participants must be >= 1")


def load_study(path: str | Path) -> StudyFile:
    path = Path(path)
    try:
        return msgspec.convert(tomllib.loads(path.read_text()), StudyFile)
    except (OSError, tomllib.TOMLDecodeError, msgspec.ValidationError, ValueError) as e:
        raise ValueError(f"{path}: {e}") from None


def sessions(study: StudyFile, participants: int, seed: int) -> list[dict]:
    """Every session of the study: participant, trial number, condition, persona, seed, folder name."""
    orders = list(itertools.permutations(study.conditions))
    out = []
    for i in range(participants):
        order = orders[i % len(orders)]
        persona = study.personas[i % len(study.personas)]
        for trial, cond in enumerate(order, 1):
            out.append({"participant": i + 1, "trial": trial, "condition": cond, "persona": persona,
                        "seed": seed * 1000 + i + 1, "order": list(order),
                        "name": f"p{i + 1:02d}-t{trial}-{cond}"})
    return out


def _row(s: dict, data: dict, folder: Path) -> dict:
    """One session's row of the study: its design and the measures of its summary.json."""
    keep = ("assembly_time", "rescheduling_time", "idle_time", "fiwa", "utilization", "sa_score",
            "participant_decision_seconds", "planner_seconds", "planned_makespan", "allocation_fallback")
    return {**s, "outcome": data.get("outcome"), "reason": data.get("reason", ""), "folder": str(folder),
            **{k: data[k] for k in keep if k in data}, "reschedules": len(data.get("reschedules", []))}


def _describe(x: list[float]) -> dict:
    import numpy as np

    a = np.asarray(x, dtype=float)
    return {"n": int(a.size), "mean": float(a.mean()) if a.size else math.nan,
            "sd": float(a.std(ddof=1)) if a.size > 1 else 0.0, "median": float(np.median(a)) if a.size else math.nan}


def _clean(v: float) -> float | None:
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else float(v)


def rm_anova(table) -> dict:
    """One-way repeated-measures ANOVA over a (subjects x conditions) table: F, its degrees of freedom, p."""
    import numpy as np
    from scipy import stats

    y = np.asarray(table, dtype=float)
    n, k = y.shape
    grand = y.mean()
    ss_cond = n * ((y.mean(axis=0) - grand) ** 2).sum()
    ss_subj = k * ((y.mean(axis=1) - grand) ** 2).sum()
    ss_err = ((y - grand) ** 2).sum() - ss_cond - ss_subj
    df1, df2 = k - 1, (k - 1) * (n - 1)
    if df2 <= 0 or ss_err <= 1e-12:
        return {"F": None, "df": [df1, df2], "p": None}
    F = (ss_cond / df1) / (ss_err / df2)
    return {"F": float(F), "df": [df1, df2], "p": float(stats.f.sf(F, df1, df2))}


def analyse(rows: list[dict], conditions=CONDITIONS) -> dict:
    """Per condition and measure: descriptives, RM-ANOVA, Friedman, one-sided paired tests (the first
    condition of each pair lower), on participants who completed all three conditions."""
    from scipy import stats

    out: dict[str, Any] = {}
    done = [r for r in rows if r.get("outcome") == "completed"]
    by_p: dict[int, dict[str, dict]] = {}
    for r in done:
        by_p.setdefault(r["participant"], {})[r["condition"]] = r
    complete = sorted(p for p, c in by_p.items() if set(c) >= set(conditions))
    for measure in MEASURES:
        table = [[by_p[p][c][measure] for c in conditions] for p in complete]
        res: dict[str, Any] = {"participants": len(complete),
                               "conditions": {c: _describe([t[j] for t in table]) for j, c in enumerate(conditions)}}
        if len(complete) >= 2:
            res["rm_anova"] = rm_anova(table)
            try:
                chi, p = stats.friedmanchisquare(*[[t[j] for t in table] for j in range(len(conditions))])
                res["friedman"] = {"chi2": _clean(chi), "p": _clean(p)}
            except ValueError as e:
                res["friedman"] = {"chi2": None, "p": None, "note": str(e)}
            pairs = {}
            for lo, hi in (("autonomous", "semi"), ("autonomous", "manual"), ("semi", "manual")):
                a = [t[conditions.index(lo)] for t in table]
                b = [t[conditions.index(hi)] for t in table]
                tt = stats.ttest_rel(a, b, alternative="less")
                entry = {"t": _clean(tt.statistic), "df": len(a) - 1, "p": _clean(tt.pvalue)}
                try:
                    w = stats.wilcoxon(a, b, alternative="less")
                    entry["wilcoxon"] = {"W": _clean(w.statistic), "p": _clean(w.pvalue)}
                except ValueError as e:
                    entry["wilcoxon"] = {"W": None, "p": None, "note": str(e)}
                pairs[f"{lo} < {hi}"] = entry
            res["paired"] = pairs
        means = {c: res["conditions"][c]["mean"] for c in conditions}
        res["lowest"] = min(means, key=lambda c: means[c]) if complete else None
        out[measure] = res
    out["direction_matches_003"] = all(out[m]["lowest"] == "autonomous" for m in MEASURES)
    return out


def run_fetchbuild_study(study_file: str | Path, participants: int | None = None, seed: int | None = None,
              out: str | Path | None = None, jobs: int | None = None, console=None, cluster: str | None = None) -> dict:
    """Run (or resume) the study of ``study_file`` and write DIR/summary.json and DIR/figures/;
    returns that summary."""
    from rich.console import Console

    from .sessions import SessionSpec, default_jobs, run_sessions, session_dir

    study = load_study(study_file)
    n = participants if participants is not None else study.participants
    seed = seed if seed is not None else study.seed
    root = Path(out if out is not None else study.out)
    root.mkdir(parents=True, exist_ok=True)
    console = console or Console(stderr=True)
    plan = sessions(study, n, seed)
    team = data_path(study.team)
    specs = [SessionSpec(name=s["name"], team_file=str(team), seed=s["seed"], clock_mode=study.clock,
                         choices={"authority": s["condition"], "preference": study.preference, "persona": s["persona"]})
             for s in plan]
    jobs = jobs or default_jobs()
    if study.sweep is not None:
        return run_fetchbuild_sweep(study, study_file, plan, specs, n, seed, root, jobs, console, cluster)
    console.print(f"fetch/build study: {n} participants x {len(study.conditions)} conditions = {len(plan)} "
                  f"sessions, {jobs} at once -> {root}")
    summaries = run_sessions(specs, root, jobs, console=console, label="sessions", cluster=cluster)
    rows = [_row(s, summaries[s["name"]], session_dir(root, spec)) for s, spec in zip(plan, specs)]
    summary = {"study": "fetchbuild", "study_file": str(study_file), "team": study.team, "seed": seed,
               "participants": n, "preference": study.preference, "personas": list(study.personas),
               "sessions": rows, "failed": [r["name"] for r in rows if r.get("outcome") != "completed"],
               "analysis": analyse(rows)}
    summary["figure_files"] = [str(draw_measures(summary, root / "figures" / "authority.png").relative_to(root))]
    (root / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    _print(console, summary)
    return summary


def run_fetchbuild_sweep(study: StudyFile, study_file, plan: list[dict], specs: list, n: int, seed: int,
                         root: Path, jobs: int, console, cluster: str | None) -> dict:
    """The design at every point of the sweep; DIR/summary.json has one row per point: its values, and per
    measure the mean of each condition and the RM-ANOVA p, and whether the direction is 003's."""
    from dataclasses import replace

    from agents.fetchbuild.persona import FetchBuildPersona
    from rich.table import Table

    from . import sweep as sweep_mod
    from .sessions import run_sessions, session_dir
    from .teamfile import load_team

    team = data_path(study.team)
    sweep_mod.check(study.sweep, team, FetchBuildPersona)
    mine = [p for p in load_team(team).peers if p.name == study.participant]
    if not mine:
        raise ValueError(f"the study's participant {study.participant!r} is not a peer of {study.team}")
    points = sweep_mod.sweep_points(study.sweep)
    at = [[replace(spec, name=f"x{k:03d}-{spec.name}", params=sweep_mod.apply(
        pt, spec.params, study.participant, mine[0].params.get("overrides", {}))) for spec in specs]
        for k, pt in enumerate(points)]
    console.print(f"fetch/build sweep: {len(points)} points x {len(specs)} sessions -> {root}")
    summaries = run_sessions([s for ss in at for s in ss], root, jobs, console=console, label="sessions",
                             cluster=cluster)
    rows = []
    for k, (pt, ss) in enumerate(zip(points, at)):
        got = [_row(s, summaries[spec.name], session_dir(root, spec)) for s, spec in zip(plan, ss)]
        a = analyse(got)
        measures = {m: {"means": {c: _clean(a[m]["conditions"][c]["mean"]) for c in CONDITIONS},
                        "rm_anova_p": a[m].get("rm_anova", {}).get("p"), "lowest": a[m]["lowest"]} for m in MEASURES}
        rows.append({"point": k, **pt, "sessions": len(ss),
                     "completed": sum(r.get("outcome") == "completed" for r in got), **measures,
                     "direction_matches_003": a["direction_matches_003"]})
    summary = {"study": "fetchbuild", "study_file": str(study_file), "team": study.team, "seed": seed,
               "participants": n, "sweep": msgspec.to_builtins(study.sweep), "cluster": cluster, "points": rows}
    (root / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    t = Table(title=f"fetch/build sweep: {len(rows)} points")
    for col in ("point", "parameters", "assembly time by condition", "autonomous lowest (003)"):
        t.add_column(col)
    for r in rows:
        t.add_row(str(r["point"]), sweep_mod.describe(r), ", ".join(
            f"{c} {v:.0f}" if v is not None else f"{c} -" for c, v in r["assembly_time"]["means"].items()),
            "yes" if r["direction_matches_003"] else "no")
    console.print(t)
    return summary


def draw_measures(summary: dict, path: Path) -> Path:
    """Assembly and rescheduling time per condition (boxes over the participants), as 003 Figs. 3-4."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = [r for r in summary["sessions"] if r.get("outcome") == "completed"]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    for ax, m in zip(axes, MEASURES):
        data = [[r[m] for r in done if r["condition"] == c and r.get(m) is not None] for c in CONDITIONS]
        ax.boxplot(data, tick_labels=list(CONDITIONS), showmeans=True)
        a = summary["analysis"][m]
        p = a.get("rm_anova", {}).get("p")
        ax.set_title(m.replace("_", " ") + (f" (RM-ANOVA p = {p:.3g})" if p is not None else ""), fontsize=10)
        ax.set_ylabel("seconds")
    fig.suptitle(f"decision authority: {summary['participants']} simulated participants")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _print(console, summary: dict) -> None:
    from rich.table import Table

    t = Table(title=f"fetch/build study: {summary['participants']} participants")
    t.add_column("measure")
    for c in CONDITIONS:
        t.add_column(c, justify="right")
    t.add_column("RM-ANOVA / Friedman p", justify="right")
    for m in MEASURES:
        a = summary["analysis"][m]
        cells = [f"{a['conditions'][c]['mean']:.1f} ± {a['conditions'][c]['sd']:.1f}" for c in CONDITIONS]
        pa = a.get("rm_anova", {}).get("p")
        pf = a.get("friedman", {}).get("p")
        t.add_row(m, *cells, f"{pa:.3g} / {pf:.3g}" if pa is not None and pf is not None else "-")
    console.print(t)
    console.print(f"direction as in 003 (autonomous lowest in both): {summary['analysis']['direction_matches_003']}")
