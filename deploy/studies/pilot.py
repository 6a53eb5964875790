"""The pilot study of 004 (IV.A-C, V.A) over simulated participants: time to complete both kits after Kooka's failure
under the two conditions, with 004's test.

Between subjects, as in 004: each participant works in one condition (autonomous: the engine reallocates, 004's
condition 1; manual: the participant chooses one of the two options, 004's condition 2), the conditions balanced and
the assignment drawn from the seed. Each participant is the study's persona with its own values drawn around the
preset (``[jitter]``: a log-normal factor of that coefficient of variation per field) and its own seed. Every session
is a full physics session of deploy/pilot.toml in DIR/sessions/<participant>-<condition>/ (resumable), and
``mixteam audit`` is run on each.

The analysis is 004 IV.C's: the F test for equal variances, then the one-tailed two-sample t-test (manual slower
than autonomous) with equal variances (Welch's when the F test rejects them at 0.05, which 004 did not need), next to
004's 436 +- 19.1 s and 598.8 +- 47.5 s (n = 4 each, p < 0.001; F test p = 0.08). None of those numbers is an input:
the times come from the sessions, the direction from the participants' choices and decision times.

    mixteam study deploy/pilot-study.toml [--participants N] [--seed S] [--out DIR] [--jobs J]
"""
from __future__ import annotations

import json
import math
import random
import tomllib
from pathlib import Path
from typing import Any

from deploy.team.paths import data_path
from .base import StudyKind

PAPER = {"autonomous": {"mean": 436.0, "sd": 19.1, "n": 4}, "manual": {"mean": 598.8, "sd": 47.5, "n": 4},
         "t_test_p": "< 0.001", "f_test_p": 0.08}
CONDITIONS = ("autonomous", "manual")
FIELDS = ("study", "description", "team", "participants", "seed", "persona", "jitter", "out", "clock")


def load_pilot_study(path: Path) -> dict[str, Any]:
    raw = tomllib.loads(Path(path).read_text())
    unknown = sorted(set(raw) - set(FIELDS))
    if unknown:
        raise ValueError(f"{path}: unknown keys {unknown}; a pilot study file has {', '.join(FIELDS)}")
    n = int(raw.get("participants", 8))
    if n < 4 or n % 2:
        raise ValueError(f"{path}: participants must be even and at least 4 (two per condition), got {n}")
    return {"team": raw.get("team", "deploy/pilot.toml"), "participants": n, "seed": int(raw.get("seed", 1)),
            "persona": raw.get("persona", "participant"), "jitter": dict(raw.get("jitter", {})),
            "out": raw.get("out", "runs/pilot-study"), "clock": raw.get("clock")}


def design(study: dict, n: int, seed: int) -> list[dict]:
    """Participant i: its condition (balanced, shuffled by the seed), its persona values, its seed."""
    rng = random.Random(seed)
    conds = [CONDITIONS[i % 2] for i in range(n)]
    rng.shuffle(conds)
    plan = []
    for i, cond in enumerate(conds):
        over = {}
        for f, cv in sorted(study["jitter"].items()):
            s2 = math.log(1 + float(cv) ** 2)
            over[f] = rng.lognormvariate(-s2 / 2, math.sqrt(s2))  # a factor on the preset's value, mean 1
        plan.append({"name": f"P{i + 1:02d}-{cond}", "participant": f"P{i + 1:02d}", "condition": cond,
                     "factors": over, "seed": seed * 1000 + i})
    return plan


def _overrides(persona: str, factors: dict[str, float], personas_file: Path) -> dict[str, float]:
    from agents.personas import load_presets
    from agents.pilot.persona import PilotPersona

    base = load_presets(personas_file, PilotPersona)[persona]
    out = {}
    for f, k in factors.items():
        if not hasattr(base, f):
            raise ValueError(f"jitter names {f!r}, not a field of a pilot persona")
        out[f] = round(getattr(base, f) * k, 4)
    return out


def analyse(rows: list[dict]) -> dict:
    """Per condition: n, mean, sd of completion time and decision time; the F test; the one-tailed t-test."""
    from scipy import stats

    out: dict[str, Any] = {"by_condition": {}}
    x = {c: [r["completion_time"] for r in rows if r["condition"] == c and r.get("completion_time") is not None]
         for c in CONDITIONS}
    for c in CONDITIONS:
        v = x[c]
        dec = [r["decision_time"] for r in rows if r["condition"] == c and r.get("decision_time") is not None]
        out["by_condition"][c] = {"n": len(v), "mean": _mean(v), "sd": _sd(v), "decision_time_mean": _mean(dec),
                                  "paper_mean": PAPER[c]["mean"], "paper_sd": PAPER[c]["sd"]}
    a, m = x["autonomous"], x["manual"]
    if len(a) >= 2 and len(m) >= 2 and _sd(a) and _sd(m):
        f = _sd(m) ** 2 / _sd(a) ** 2
        p_f = 2 * min(stats.f.cdf(f, len(m) - 1, len(a) - 1), stats.f.sf(f, len(m) - 1, len(a) - 1))
        equal = p_f >= 0.05
        t = stats.ttest_ind(m, a, equal_var=equal, alternative="greater")
        out["f_test"] = {"F": f, "p": float(p_f), "equal_variances": equal}
        out["t_test"] = {"t": float(t.statistic), "p_one_tailed": float(t.pvalue),
                         "kind": "Student (equal variances)" if equal else "Welch (the F test rejected equal variances)",
                         "hypothesis": "manual takes longer than autonomous (004 IV)"}
        out["direction_as_004"] = _mean(m) > _mean(a)
    options: dict[str, int] = {}
    for r in rows:
        if r["condition"] == "manual":
            options[r.get("option") or "none"] = options.get(r.get("option") or "none", 0) + 1
    out["manual_options"] = options
    lat = sorted(r["failure_to_schedule_wall"] for r in rows if r.get("failure_to_schedule_wall") is not None
                 and r["condition"] == "autonomous")
    if lat:
        out["autonomous_failure_to_schedule_wall"] = {"median": lat[len(lat) // 2], "max": lat[-1]}
    out["audit_passed"] = sum(1 for r in rows if r.get("audit_ok")), len(rows)
    return out


def _mean(v):
    return sum(v) / len(v) if v else None


def _sd(v):
    if len(v) < 2:
        return None
    mu = _mean(v)
    return math.sqrt(sum((a - mu) ** 2 for a in v) / (len(v) - 1))


def run_pilot_study(path: Path, *, participants: int | None = None, seed: int | None = None, out: Path | None = None,
                    jobs: int | None = None, console=None, cluster: str | None = None) -> dict:
    from rich.console import Console

    from deploy.record.audit import audit
    from deploy.team.paths import PILOT_PERSONAS
    from .sessions import SessionSpec, default_jobs, run_sessions, session_dir

    study = load_pilot_study(path)
    n = participants if participants is not None else study["participants"]
    if n < 4 or n % 2:
        raise ValueError(f"--participants must be even and at least 4, got {n}")
    seed = seed if seed is not None else study["seed"]
    root = Path(out if out is not None else study["out"])
    root.mkdir(parents=True, exist_ok=True)
    console = console or Console(stderr=True)
    plan = design(study, n, seed)
    team = data_path(study["team"])
    specs = [SessionSpec(name=s["name"], team_file=str(team), seed=s["seed"], clock_mode=study["clock"],
                         choices={"authority": s["condition"]},
                         params={"human": {"persona": study["persona"],
                                           "overrides": _overrides(study["persona"], s["factors"], PILOT_PERSONAS)}})
             for s in plan]
    console.print(f"pilot study (004): {n} participants, {n // 2} per condition, {jobs or default_jobs()} at once "
                  f"-> {root}")
    summaries = run_sessions(specs, root, jobs or default_jobs(), console=console, label="sessions", cluster=cluster)
    rows = []
    for s, spec in zip(plan, specs):
        sm = summaries.get(s["name"], {})
        fig = sm.get("figures", sm)
        folder = session_dir(root, spec)
        try:
            rep = audit(folder)
            ok, lost, dup = rep.ok, rep.lost, rep.duplicated
        except ValueError:
            ok, lost, dup = False, [], []
        end = _session_end(folder)
        rows.append({"name": s["name"], "condition": s["condition"], "outcome": sm.get("outcome"),
                     "completion_time": fig.get("completion_time"), "decision_time": fig.get("decision_time"),
                     "failure_to_schedule_wall": fig.get("failure_to_schedule_wall"),
                     "failure_to_schedule_sim": fig.get("failure_to_schedule_sim"),
                     "option": end.get("option", ""), "overrides": specs[plan.index(s)].params["human"]["overrides"],
                     "audit_ok": ok, "lost": lost, "duplicated": dup})
    summary = {"study": "pilot", "study_file": str(path), "team": study["team"], "seed": seed, "participants": n,
               "paper": PAPER, "sessions": rows, "failed": [r["name"] for r in rows if r["outcome"] != "completed"],
               "analysis": analyse([r for r in rows if r["outcome"] == "completed"])}
    (root / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    _print(console, summary)
    return summary


def _session_end(folder: Path) -> dict:
    import sqlite3

    try:
        con = sqlite3.connect(f"file:{folder / 'session.sqlite'}?mode=ro", uri=True)
        row = con.execute("SELECT body FROM messages WHERE kind = 'session_end' ORDER BY id DESC LIMIT 1").fetchone()
        con.close()
        return json.loads(row[0]).get("details", {}) if row else {}
    except (sqlite3.Error, ValueError):
        return {}


def _print(console, summary: dict) -> None:
    from rich.table import Table

    a = summary["analysis"]
    t = Table(title="pilot study (004 IV.A): time to complete both kits")
    for c in ("condition", "n", "mean +- sd (s)", "004 (s)", "decision (s)"):
        t.add_column(c)
    for c in CONDITIONS:
        b = a["by_condition"][c]
        ms = f"{b['mean']:.0f} +- {b['sd']:.0f}" if b["sd"] is not None else (f"{b['mean']:.0f}" if b["mean"] else "-")
        dec = f"{b['decision_time_mean']:.0f}" if b["decision_time_mean"] is not None else "-"
        t.add_row(c, str(b["n"]), ms, f"{PAPER[c]['mean']:g} +- {PAPER[c]['sd']:g}", dec)
    console.print(t)
    if "t_test" in a:
        console.print(f"F test p = {a['f_test']['p']:.3f} (004: 0.08); one-tailed {a['t_test']['kind']} t = "
                      f"{a['t_test']['t']:.2f}, p = {a['t_test']['p_one_tailed']:.4f} (004: < 0.001); manual options "
                      f"{a['manual_options']}; audit passed {a['audit_passed'][0]}/{a['audit_passed'][1]}")


class PilotKind(StudyKind):
    """004's pilot study, between participants over two conditions; its own summary and table."""
    name = "pilot"
    reported = False
    runner = staticmethod(run_pilot_study)
