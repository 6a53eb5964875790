"""The decision-authority study of 003 (IV.H, V.B) over simulated participants.

Every participant works under the three authority conditions (manual, semi-autonomous, autonomous)
in one of the 3! = 6 orders, the orders balanced over the participants (participant i takes order
i mod 6). Each session is a full team run (deploy/studies/study.py) in DIR/sessions/<name>/; a session whose
summary.json says it completed is not run again, so an interrupted study resumes. DIR/summary.json holds every session's figures and, per condition,
assembly and rescheduling time with the paper's tests: the repeated-measures ANOVA (003 V.B), the
Friedman test, and one-sided paired t-tests and Wilcoxon signed-rank tests between conditions; and, with
the SAGAT probe (``sagat_at``, 001 6.2.1: about 200 s into execution), the SA score of 001 eqs. 1-2.
``findings`` checks each direction the papers report (003 V.B, 001 7.2) and says where it comes from: it
emerged from the members' behaviour (and which persona setting turns it), it follows from the model's
structure, or it was an input.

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

from deploy.team.paths import data_path
from .base import StudyKind
from .param_tables import planner_params, section, team_of
from .sweep import Sweep

CONDITIONS = AUTHORITY_MODES
MEASURES = ("assembly_time", "rescheduling_time")  # 003 V.B
# 001 7.2, when the sessions were probed: the SA score of eq. 2 over every question asked (1, 5, 9, 13, 17), over
# those of 001 Fig. 3 (1, 5, 9, 13), and of questions 1 and 9 (the differences 001 reports)
SA_MEASURES = ("sa_score", "sa_fig3", "sa_q1", "sa_q9")
TIME_PAIRS = (("autonomous", "semi"), ("autonomous", "manual"), ("semi", "manual"))  # (lower, higher)
SA_PAIRS = (("manual", "autonomous"), ("semi", "autonomous"), ("manual", "semi"))

# The directions the papers report, each checked on the study's means: the measure, the condition that should
# be lower and the one that should be higher, the paper, and where the direction comes from ("origin"):
# "emerged" (out of the members' behaviour; ``turns_when`` is a persona setting under which it does not hold,
# tests/test_fetchbuild_directions.py runs it), "structural" (follows from how the model is built; no persona
# setting turns it) or "input" (a parameter set to the paper's result); "by objective": as ASSEMBLY_ORIGIN says
# for the sessions' planner objective. None is an input since issue 18: the
# decision times and the SAGAT answers come out of the participant's models (agents/fetchbuild/deciding.py,
# memory.py).
DIRECTIONS: tuple[dict[str, str], ...] = (
    {"measure": "rescheduling_time", "lower": "autonomous", "higher": "semi", "paper": "003 V.B (30 vs 108 s)",
     "origin": "structural",
     "mechanism": "the robot's allocating takes no simulated time; asking the participant takes at least a tick "
                  "for the request and the answer, and its decisions their time",
     "turns_when": "never by a persona: a participant whose every operation takes 0 s still answers a tick later"},
    {"measure": "rescheduling_time", "lower": "semi", "higher": "manual", "paper": "003 V.B (108 vs 315 s)",
     "origin": "emerged",
     "mechanism": "manual asks a decision per subtask among its capable members, semi only the participant's own "
                  "picks, take or leave; the same operation times in both",
     "turns_when": "manual_strategy = 'rotate', write_s = 0.5: manual written out in turn, nothing weighed"},
    {"measure": "assembly_time", "lower": "autonomous", "higher": "semi", "paper": "003 V.B (520 vs 564 s)",
     "origin": "by objective", "mechanism": "", "turns_when": ""},
    {"measure": "assembly_time", "lower": "autonomous", "higher": "manual", "paper": "003 V.B (520 vs 582 s)",
     "origin": "by objective", "mechanism": "", "turns_when": ""},
    {"measure": "sa_fig3", "lower": "manual", "higher": "autonomous",
     "paper": "001 Hypothesis 1, Fig. 3 (questions 1, 5, 9, 13)", "origin": "emerged",
     "mechanism": "what the participant allocated (and did) it knows; the rest it noticed on the display and in "
                  "the lab, and that fades",
     "turns_when": "memory_decay = 0, recall_threshold = -10, notice_idle = notice_busy = 1, false_alarm = 0: "
                   "a participant who notices and keeps everything scores alike in every mode"},
    {"measure": "sa_q1", "lower": "semi", "higher": "autonomous", "paper": "001 7.2, question 1 (0.67 vs 2.13)",
     "origin": "emerged", "mechanism": "question 1 from the starts and finishes noticed, while idle or working",
     "turns_when": "as for sa_fig3"},
    {"measure": "sa_q9", "lower": "manual", "higher": "autonomous", "paper": "001 7.2, question 9 (3.38 vs 7.88)",
     "origin": "emerged", "mechanism": "question 9 from the finishes noticed, and starts followed by a later start",
     "turns_when": "as for sa_fig3"},
)


# Where the assembly-time directions come from depends on what the robot's allocation minimises (the planner's
# ``objective``, in each session's summary).
ASSEMBLY_ORIGIN: dict[str, dict[str, str]] = {
    "makespan": {
        "origin": "structural",
        "mechanism": "the robot's allocation minimises the planned makespan over every allocation, those the "
                     "participant can make among them: the participant's (by feel, its preferred kind first) can at "
                     "best tie it in plan",
        "turns_when": "no persona setting found (tried allocation_noise 0 with couple 0 and 1, pace 0, semi_share 0)"},
    "max_workload": {
        "origin": "emerged",
        "mechanism": "the robot's allocation minimises the largest workload (003 eq. 12), not the assembly time; "
                     "whether the participant's allocation makes the team slower or faster comes out of the sessions",
        "turns_when": "it may not hold with the shipped personas: see the means (the robot's least-largest-workload "
                      "allocation can take longer than a participant's)"},
    "tercio_workload": {
        "origin": "emerged",
        "mechanism": "the robot's allocation is the least makespan of 25 allocations in the order of the largest "
                     "workload (003 IV.E's Tercio); whether the participant's allocation is slower comes out of the "
                     "sessions",
        "turns_when": "as for max_workload: the 25 allocations all lie near the optimal workload here"},
}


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
    planner: str = "planner"  # the team file's planner peer (it takes sagat_at)
    sagat_at: float | None = 200.0  # the SAGAT probe, s into execution (001 6.2.1: about 200 s); None: no probe
    sweep: Sweep | None = None  # run the design at every point of a parameter sweep (deploy/studies/sweep.py)

    def __post_init__(self) -> None:
        if self.study != "fetchbuild":
            raise ValueError(f"not a fetch/build study (study = {self.study!r})")
        if sorted(self.conditions) != sorted(CONDITIONS):
            raise ValueError(f"conditions must be {CONDITIONS} in any order")
        if self.participants < 1:
            raise ValueError("participants must be >= 1")


# Every field of the study file: (what it means, where its value comes from, the section or reason); see
# deploy/studies/explain.py (tests/test_explain.py checks that every field has an entry).
PARAMETERS: dict[str, tuple[str, str, str]] = {
    "study": ("which study the file describes", "choice", "a label"),
    "team": ("the team file every session runs", "choice", "deploy/fetchbuild-nominal.toml: the team without a world"),
    "description": ("what the study is", "choice", "a label"),
    "participants": ("simulated participants, each under the three conditions", "choice",
                     "003 V.A had 24; the shipped file runs 12 (a multiple of the 6 orders)"),
    "seed": ("seed of the sessions (participant i: seed * 1000 + i)", "choice", "any"),
    "preference": ("the preference setting in every session", "paper", "001 5.2; 003 varies authority only: neutral"),
    "personas": ("the participants' presets, in turn", "choice", "deploy/fetchbuild-personas.toml"),
    "conditions": ("the authority conditions, whose 3! orders are balanced over the participants", "paper",
                   "003 III.A and IV.H"),
    "clock": ("the sessions' clock (default the team file's)", "choice", "lockstep: reproducible from the seed"),
    "out": ("the study's folder", "choice", "a path"),
    "participant": ("the team file's simulated participant (a sweep's persona values go to it)", "choice", "a label"),
    "planner": ("the team file's planner peer (it takes sagat_at)", "choice", "a label"),
    "sagat_at": ("the SAGAT probe, s into execution (None: no probe)", "paper",
                 "001 6.2.1: at approximately 200 s into task execution; 001 ran it in its own between-participants "
                 "experiment, here it is taken in 003's sessions and the session goes on after it"),
    "sweep": ("a parameter sweep: the design at every point (deploy/studies/sweep.py)", "choice", "none by default"),
}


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
            "participant_decision_seconds", "planner_seconds", "planned_makespan", "allocation_fallback",
            "replanning", "objective")
    row = {**s, "outcome": data.get("outcome"), "reason": data.get("reason", ""), "folder": str(folder),
           **{k: data[k] for k in keep if k in data}, "reschedules": len(data.get("reschedules", []))}
    per = data.get("sagat", {}).get("per_question", {})
    for q in ("1", "9"):
        if q in per:
            row[f"sa_q{q}"] = per[q]
    if all(q in per for q in ("1", "5", "9", "13")):
        row["sa_fig3"] = sum(per[q] for q in ("1", "5", "9", "13"))
    return row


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
    probed = [m for m in SA_MEASURES if complete and all(m in by_p[p][c] for p in complete for c in conditions)]
    for measure in (*MEASURES, *probed):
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
            # one-sided, the papers' directions: 003 V.B's times lower under autonomy, 001's SA score (0 =
            # perfect) higher under it (Hypothesis 1)
            for lo, hi in (SA_PAIRS if measure in SA_MEASURES else TIME_PAIRS):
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
    objectives = sorted({str(r.get("objective", "makespan")) for r in done})
    out["objective"] = objectives[0] if len(objectives) == 1 else objectives
    out["findings"] = findings(out)
    out["direction_matches_003"] = bool(out["findings"]) and all(
        f["holds"] for f in out["findings"] if f["paper"].startswith("003"))
    sa = [f for f in out["findings"] if f["paper"].startswith("001")]
    out["direction_matches_001"] = all(f["holds"] for f in sa) if sa else None
    return out


def findings(analysis: dict) -> list[dict]:
    """Each direction of ``DIRECTIONS`` whose measure was analysed: the two conditions' means, whether it
    holds (the lower condition's mean strictly below the higher's), the paper, and its origin."""
    out = []
    objective = analysis.get("objective", "makespan")
    for d in DIRECTIONS:
        a = analysis.get(d["measure"])
        if not a or not a.get("participants"):
            continue
        if d["origin"] == "by objective":
            d = {**d, **ASSEMBLY_ORIGIN.get(objective if isinstance(objective, str) else "", {
                "origin": "emerged", "mechanism": f"the sessions' objectives differ ({objective})",
                "turns_when": "see the means"})}
        lo, hi = a["conditions"][d["lower"]]["mean"], a["conditions"][d["higher"]]["mean"]
        out.append({"finding": f"{d['measure']}: {d['lower']} < {d['higher']}", **d,
                    "means": {d["lower"]: _clean(lo), d["higher"]: _clean(hi)},
                    "holds": bool(math.isfinite(lo) and math.isfinite(hi) and lo < hi)})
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
    probe = {study.planner: {"sagat_at": study.sagat_at}} if study.sagat_at is not None else {}
    specs = [SessionSpec(name=s["name"], team_file=str(team), seed=s["seed"], clock_mode=study.clock,
                         choices={"authority": s["condition"], "preference": study.preference, "persona": s["persona"]},
                         params=probe)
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
               "sagat_at": study.sagat_at, "sessions": rows,
               "failed": [r["name"] for r in rows if r.get("outcome") != "completed"], "analysis": analyse(rows)}
    summary["findings"] = [  # as the other studies list theirs (deploy/studies/report.py shows them)
        {"finding": f["finding"], "figure": f["paper"], "holds": f["holds"], "origin": f["origin"],
         "value": ", ".join(f"{c} {v:.1f}" if v is not None else f"{c} -" for c, v in f["means"].items())}
        for f in summary["analysis"]["findings"]]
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
    from deploy.team.teamfile import load_team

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
                     "findings": [{k2: f[k2] for k2 in ("finding", "means", "holds", "origin")} for f in a["findings"]],
                     "direction_matches_003": a["direction_matches_003"],
                     "direction_matches_001": a["direction_matches_001"]})
    summary = {"study": "fetchbuild", "study_file": str(study_file), "team": study.team, "seed": seed,
               "participants": n, "sweep": msgspec.to_builtins(study.sweep), "cluster": cluster, "points": rows}
    (root / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    t = Table(title=f"fetch/build sweep: {len(rows)} points")
    for col in ("point", "parameters", "assembly time by condition", "rescheduling time by condition",
                "directions of 003", "of 001 (SA)"):
        t.add_column(col)
    for r in rows:
        t.add_row(str(r["point"]), sweep_mod.describe(r), *(", ".join(
            f"{c} {v:.0f}" if v is not None else f"{c} -" for c, v in r[m]["means"].items()) for m in MEASURES),
            "yes" if r["direction_matches_003"] else "no",
            {True: "yes", False: "no", None: "-"}[r["direction_matches_001"]])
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
    for m in (*MEASURES, *SA_MEASURES):
        a = summary["analysis"].get(m)
        if a is None:
            continue
        cells = [f"{a['conditions'][c]['mean']:.1f} ± {a['conditions'][c]['sd']:.1f}" for c in CONDITIONS]
        pa = a.get("rm_anova", {}).get("p")
        pf = a.get("friedman", {}).get("p")
        t.add_row(m, *cells, f"{pa:.3g} / {pf:.3g}" if pa is not None and pf is not None else "-")
    console.print(t)
    f = Table(title="directions of the papers")
    for col in ("finding", "paper", "holds", "origin"):
        f.add_column(col)
    for d in summary["analysis"]["findings"]:
        f.add_row(d["finding"], d["paper"], "yes" if d["holds"] else "no", d["origin"])
    console.print(f)
    console.print(f"directions as in 003: {summary['analysis']['direction_matches_003']}; "
                  f"as in 001 (SA): {summary['analysis']['direction_matches_001']}")


class FetchBuildKind(StudyKind):
    """003's study: every participant under the three authority conditions, in balanced orders."""
    name = "fetchbuild"
    title = "Fetch/build study (003, decision-making authority)"
    captions = {"authority.png": ("Assembly and rescheduling time by decision-making authority", "003 Fig. 3",
                                  "Per authority condition (manual, semi-autonomous, autonomous), the sessions' "
                                  "assembly time (003 Fig. 3) and rescheduling time (003 V.B) as box plots "
                                  "(triangles: the means), with the repeated-measures ANOVA's p.")}

    runner = staticmethod(run_fetchbuild_study)

    def parameters(self, study_path: Path, raw: dict) -> list[dict]:
        from agents.fetchbuild.persona import load_fetchbuild_personas

        from deploy.team.paths import FETCHBUILD_PERSONAS

        study = load_study(study_path)
        team_path, team = team_of({"team": study.team}, study.team)
        humans = [p for p in team.peers if p.kind == "fb-human"]
        presets_file = data_path(humans[0].params.get("personas", FETCHBUILD_PERSONAS)) if humans else FETCHBUILD_PERSONAS
        presets = load_fetchbuild_personas(presets_file)
        names = list(dict.fromkeys([*study.personas, *(p.params.get("persona", "average") for p in humans
                                                       if p.name != study.participant)]))
        used = {n: msgspec.structs.asdict(presets[n]) for n in names if n in presets}
        name, params = planner_params(team, "fetchbuild-planner")
        scenario = dict(team.scenario_params)
        values = {**params, "authority": " | ".join(study.conditions) + " (the study's conditions)",
                  "preference": study.preference, "sagat_at": study.sagat_at,
                  "prefetched": params.get("prefetched", scenario.get("prefetched", ()))}
        if isinstance(values.get("robot_seconds"), dict):
            values["robot_seconds"] = {k: round(v, 2) for k, v in values["robot_seconds"].items()}
        return [
            section("the study file", "deploy.studies.fetchbuild.StudyFile", msgspec.structs.asdict(study),
                     note=str(study_path)),
            section("fetch/build personas", "agents.fetchbuild.persona.FetchBuildPersona", presets=used,
                     note=f"{presets_file}: the study's personas ({', '.join(study.personas)}) and the team's other "
                          "human members"),
            section("fetch/build planner", "planner.fetchbuild.settings.FetchBuildPlannerSettings", values,
                     note=f"peer {name!r} of {team_path}, resolved as the launcher does"),
            section("fetch/build planner constants", "planner.fetchbuild.probe"),
        ]

    def findings_html(self, summary: dict) -> str:
        """A summary without a findings list: 003's direction per measure, from its analysis."""
        from deploy.reports.html import Raw, badge, fmt, table

        a = summary.get("analysis") or {}
        rows = []
        for key, name in (("assembly_time", "assembly time"), ("rescheduling_time", "rescheduling time")):
            m = a.get(key)
            if not m:
                continue
            means = ", ".join(f"{c} {fmt(v['mean'])}" for c, v in m["conditions"].items())
            p = (m.get("rm_anova") or {}).get("p")
            rows.append((f"003 V.B: {name} lowest under autonomous authority", "003 Fig. 3, RM-ANOVA",
                         f"{means}; p {fmt(p)}", badge(m.get("lowest") == "autonomous"), Raw("—")))
        return table(["finding", "figure or test", "value here", "holds", "emerged or set by an input"], rows,
                     cls="findings")

    def design_lede(self, summary: dict) -> str:
        from deploy.reports.html import esc

        return (f"<p>{esc(summary.get('participants'))} simulated participants "
                f"({esc(', '.join(summary.get('personas', [])))}), seed {esc(summary.get('seed'))}, preference "
                f"setting {esc(summary.get('preference'))}, the three authority conditions in balanced orders; team "
                f"file {esc(summary.get('team', ''))}.</p>")
