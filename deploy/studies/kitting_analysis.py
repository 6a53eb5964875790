"""The analyses of V.B of 000, on the records of a kitting study.

Input: one record per participant (group, persona, pattern order and, per task, the
session's figures, colors and belief trace). Output: plain data for summary.json and
the figures: overall preference op per group (Fig. 10), per pattern (Fig. 11), the
robot's assignments per pattern (Fig. 12), block colors (Fig. 13), correlations
(Fig. 14), belief traces (Fig. 15), each with the paper's tests."""
from __future__ import annotations

import math
from itertools import combinations

import numpy as np
from scipy import stats

from planner.kitting.belief import BeliefState

GROUP_ORDER = ("lead", "collaborative-lead", "collaborative-follow", "follow")  # most leading first
from protocols.actions import COLORS


def overall_preference(trace, completion: float, degree: int = 4, t0: float = 0.2, samples: int = 201) -> float:
    """op = integral from t0 to 1 of f, the degree-``degree`` polynomial fitted to the estimated
    following preference over normalised completion time (V.B.1). The estimate is a step
    function (the prior until the first belief), sampled evenly so a long hold weighs its length."""
    prior = BeliefState.initial().p_follow
    t = np.linspace(0.0, 1.0, samples)
    if completion <= 0:
        return float(prior * (1.0 - t0))
    times = np.array([p[0] / completion for p in trace]) if trace else np.zeros(0)
    values = np.array([p[1] for p in trace]) if trace else np.zeros(0)
    idx = np.searchsorted(times, t, side="right") - 1  # the last belief published at or before t
    y = np.where(idx >= 0, values[np.clip(idx, 0, None)] if len(values) else prior, prior)
    f = np.polynomial.Polynomial.fit(t, y, degree)
    F = f.integ()
    return float(F(1.0) - F(t0))


def kruskal(samples: dict[str, list[float]]) -> dict:
    """Kruskal-Wallis H over the groups (those with data), with Dunn's pairwise post hoc test."""
    groups = {k: [float(x) for x in v] for k, v in samples.items() if len(v) > 0}
    out = {"H": None, "p": None, "df": max(0, len(groups) - 1), "dunn": {}}
    if len(groups) < 2:
        return out
    if len({x for v in groups.values() for x in v}) == 1:
        h, p = 0.0, 1.0  # every value the same: no difference to find
    else:
        h, p = stats.kruskal(*groups.values())
    out.update(H=_num(h), p=_num(p), dunn=dunn(groups))
    return out


def dunn(groups: dict[str, list[float]]) -> dict[str, float]:
    """Dunn's test (1964) on mean ranks with the tie correction, Bonferroni-adjusted two-sided p."""
    names = list(groups)
    data = np.concatenate([groups[g] for g in names])
    ranks = stats.rankdata(data)
    n = len(data)
    _, counts = np.unique(data, return_counts=True)
    ties = float(np.sum(counts ** 3 - counts))
    var = (n * (n + 1) / 12.0 - ties / (12.0 * (n - 1))) if n > 1 else 0.0
    mean_rank, start = {}, 0
    for g in names:
        mean_rank[g] = float(np.mean(ranks[start:start + len(groups[g])]))
        start += len(groups[g])
    pairs = list(combinations(names, 2))
    out = {}
    for a, b in pairs:
        se = math.sqrt(var * (1.0 / len(groups[a]) + 1.0 / len(groups[b]))) if var > 0 else 0.0
        z = (mean_rank[a] - mean_rank[b]) / se if se > 0 else 0.0
        out[f"{a}-{b}"] = _num(min(1.0, 2.0 * stats.norm.sf(abs(z)) * len(pairs)))
    return out


def correlation(x: list[float], y: list[float]) -> dict:
    """Pearson's r and Spearman's rho of y on x, with their p-values (None where undefined)."""
    if len(x) < 3 or np.std(x) == 0 or np.std(y) == 0:
        return {"n": len(x), "pearson_r": None, "pearson_p": None, "spearman_rho": None, "spearman_p": None}
    r, pr = stats.pearsonr(x, y)
    rho, ps = stats.spearmanr(x, y)
    return {"n": len(x), "pearson_r": _num(r), "pearson_p": _num(pr), "spearman_rho": _num(rho), "spearman_p": _num(ps)}


def describe(values: list[float]) -> dict:
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return {"n": 0, "mean": None, "sem": None, "median": None, "values": []}
    sem = float(np.std(v, ddof=1) / math.sqrt(v.size)) if v.size > 1 else 0.0
    return {"n": int(v.size), "mean": _num(v.mean()), "sem": _num(sem), "median": _num(np.median(v)),
            "values": [_num(x) for x in v]}


def _num(x) -> float | None:
    x = float(x)
    return None if math.isnan(x) else float(f"{x:.6g}")  # six significant digits: tiny p-values stay nonzero


def _completed(sessions: list[dict]) -> list[dict]:
    return [s for s in sessions if s.get("outcome") == "completed"]


def analyse(people: list[dict], degree: int = 4, t0: float = 0.2) -> dict:
    """Every aggregate behind Figs. 10-15, and whether the paper's findings hold."""
    for p in people:
        for s in p["sessions"]:
            s["op"] = (_num(overall_preference(s["trace"], s["makespan"] or 0.0, degree, t0))
                       if s.get("outcome") == "completed" else None)
        ops = [s["op"] for s in _completed(p["sessions"])]
        p["op"] = _num(np.mean(ops)) if ops else None
    groups = [g for g in GROUP_ORDER if any(p["group"] == g for p in people)]
    groups += sorted({p["group"] for p in people} - set(groups))
    patterns = sorted({s["pattern"] for p in people for s in p["sessions"]})
    done = [(p, s) for p in people for s in _completed(p["sessions"])]

    fig10 = {g: describe([p["op"] for p in people if p["group"] == g and p["op"] is not None]) for g in groups}
    op_pattern = {pt: [s["op"] for _, s in done if s["pattern"] == pt] for pt in patterns}
    r2_pattern = {pt: [s["figures"].get("assigned_to_human", 0.0) for _, s in done if s["pattern"] == pt]
                  for pt in patterns}
    # per group too: a follower's count mostly follows the pattern's layout, a leader's its own choices
    r2_group = {g: {pt: describe([s["figures"].get("assigned_to_human", 0.0) for p, s in done
                                  if p["group"] == g and s["pattern"] == pt]) for pt in patterns} for g in groups}
    # the manipulation check of V.A.5: did the pattern with most partially known spots cause most mistakes?
    mistakes = {pt: [s["figures"].get("misplaced", 0.0) for _, s in done if s["pattern"] == pt] for pt in patterns}
    op_task = {f"Task {k}": [s["op"] for _, s in done if s["task"] == k] for k in (1, 2, 3)}
    fig13 = colors(done, people)
    per_person = [p for p in people if p["op"] is not None]
    x = [p["op"] for p in per_person]
    robot_assigned = [sum(s["figures"].get("assigned_to_human", 0.0) for s in _completed(p["sessions"])) for p in per_person]
    human_assigned = [sum(s["figures"].get("assigned_to_robot", 0.0) for s in _completed(p["sessions"])) for p in per_person]
    fig14 = {
        "x": "op, mean over the participant's tasks",
        "op": x, "participant": [p["id"] for p in per_person], "group": [p["group"] for p in per_person],
        "assigned_by_robot_to_participant": robot_assigned, "assigned_by_participant_to_robot": human_assigned,
        "robot_assigned_vs_op": correlation(x, robot_assigned),
        "participant_assigned_vs_op": correlation(x, human_assigned),
    }
    analysis = {
        "fig10_op_by_group": {"groups": fig10,
                              "trend": correlation([groups.index(p["group"]) for p in per_person if p["group"] in GROUP_ORDER],
                                                   [p["op"] for p in per_person if p["group"] in GROUP_ORDER]),
                              "kruskal": kruskal({g: fig10[g]["values"] for g in groups if g in GROUP_ORDER})},
        "fig11_op_by_pattern": {"patterns": {pt: describe(v) for pt, v in op_pattern.items()}, "kruskal": kruskal(op_pattern)},
        "fig12_assigned_by_robot_by_pattern": {"patterns": {pt: describe(v) for pt, v in r2_pattern.items()},
                                               "kruskal": kruskal(r2_pattern), "by_group": r2_group},
        "mistakes_by_pattern": {"patterns": {pt: describe(v) for pt, v in mistakes.items()},
                                "kruskal": kruskal(mistakes)},
        "op_by_task": {"tasks": {k: describe(v) for k, v in op_task.items()}, "kruskal": kruskal(op_task)},
        "fig13_colors": fig13,
        "fig14_correlations": fig14,
        "fig15_traces": {p["id"]: {"group": p["group"], "persona": p["persona"],
                                   "tasks": [{"task": s["task"], "pattern": s["pattern"], "makespan": s["makespan"],
                                              "trace": s["trace"]} for s in p["sessions"]]} for p in people},
    }
    analysis["findings"] = findings(analysis)
    return analysis


def colors(done: list[tuple[dict, dict]], people: list[dict]) -> dict:
    """Fig. 13: per color, blocks placed correctly by each member and subtasks assigned by each
    (totals and per-session means); any member but the participant counts as the robot."""
    keys = ("done_by_participant", "done_by_robot", "assigned_by_robot", "assigned_by_participant")
    total = {k: {c: 0 for c in COLORS} for k in keys}
    for p, s in done:
        for member, counts in s["placed_by_color"].items():
            key = "done_by_participant" if member == s["participant"] else "done_by_robot"
            for c, k in counts.items():
                total[key][c] = total[key].get(c, 0) + k
        for member, counts in s["assigned_by_color"].items():
            key = "assigned_by_participant" if member == s["participant"] else "assigned_by_robot"
            for c, k in counts.items():
                total[key][c] = total[key].get(c, 0) + k
    n = max(1, len(done))
    return {"sessions": len(done), "total": total,
            "per_session": {k: {c: round(v / n, 3) for c, v in d.items()} for k, d in total.items()}}


def _b_highest(text: str, by_pattern: dict, fmt: str) -> list[dict]:
    """Is pattern B's mean above every other pattern's (the direction of Figs. 11 and 12)?"""
    p = {k: v for k, v in by_pattern["patterns"].items() if v["mean"] is not None}
    if "B" not in p:
        return []
    kw = by_pattern["kruskal"]
    return [{"finding": text,
             "value": ", ".join(f"{k} {v['mean']:{fmt}}" for k, v in p.items())
             + (f"; H {kw['H']:.2f}, p {kw['p']:.3f}" if kw["H"] is not None else ""),
             "holds": len(p) > 1 and all(p["B"]["mean"] > v["mean"] for k, v in p.items() if k != "B")}]


def findings(a: dict) -> list[dict]:
    """The direction of each of the paper's findings, measured here."""
    out = []
    g = a["fig10_op_by_group"]["groups"]
    means = {k: v["mean"] for k, v in g.items() if k in GROUP_ORDER and v["mean"] is not None}
    trend = a["fig10_op_by_group"]["trend"]["spearman_rho"]
    ordered = [k for k in GROUP_ORDER if k in means]
    out.append({"finding": "Fig. 10: op rises from lead to follow",
                "value": ", ".join(f"{k} {means[k]:.3f}" for k in ordered) + (f"; rho {trend:.2f}" if trend is not None else ""),
                "holds": bool(len(ordered) >= 2 and means[ordered[0]] < means[ordered[-1]] and (trend or 0) > 0)})
    for key, text, fmt in (("fig11_op_by_pattern", "Fig. 11: op higher in pattern B", ".3f"),
                           ("fig12_assigned_by_robot_by_pattern", "Fig. 12: the robot assigns more subtasks in pattern B",
                            ".2f"),
                           ("mistakes_by_pattern", "V.A.5: most mistakes in pattern B (manipulation check)", ".2f")):
        if key in a:
            out.extend(_b_highest(text, a[key], fmt))
    t = a["fig13_colors"]["total"]
    hum, rob = t["done_by_participant"], t["done_by_robot"]
    out.append({"finding": "Fig. 13: pink mostly done by the robot",
                "value": f"robot {rob.get('pink', 0)}, participant {hum.get('pink', 0)}",
                "holds": rob.get("pink", 0) > hum.get("pink", 0)})
    for c in ("orange", "blue"):
        out.append({"finding": f"Fig. 13: {c} mostly done by the participant",
                    "value": f"participant {hum.get(c, 0)}, robot {rob.get(c, 0)}",
                    "holds": hum.get(c, 0) > rob.get(c, 0)})
    f14 = a["fig14_correlations"]
    for key, sign, text in (("robot_assigned_vs_op", 1, "robot-to-participant assignments rise with op"),
                            ("participant_assigned_vs_op", -1, "participant-to-robot assignments fall with op")):
        r = f14[key]["pearson_r"]
        out.append({"finding": f"Fig. 14: {text}",
                    "value": "undefined" if r is None else f"r {r:.2f}, p {f14[key]['pearson_p']:.2g}",
                    "holds": r is not None and sign * r > 0})
    return out
