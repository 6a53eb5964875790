"""Figures 10-15 of 000, drawn from a kitting study's summary. Constrained layout everywhere (no text
over text), the colours of deploy/reports/palette.py."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: studies run headless
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from .kitting_analysis import COLORS  # noqa: E402
from deploy.reports.palette import BLOCK_COLORS, GROUP_COLORS, group_color  # noqa: E402


def _test_text(kw: dict) -> str:
    return "" if kw.get("H") is None else f"Kruskal-Wallis H({kw['df']}) = {kw['H']:.2f}, p = {kw['p']:.3f}"


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _wrap(name: str) -> str:
    """A group's name on two lines (collaborative-\nfollow), so that five fit side by side."""
    return name.replace("-", "-\n", 1)


def fig10(summary: dict, path: Path) -> Path:
    groups = summary["fig10_op_by_group"]["groups"]
    order = list(GROUP_COLORS)  # the paper's order, from leading to following
    names = sorted((g for g in groups if groups[g]["n"]), key=lambda g: order.index(g) if g in order else len(order))
    fig, ax = plt.subplots(figsize=(7, 4.2), layout="constrained")
    means = [groups[g]["mean"] for g in names]
    bars = ax.bar([_wrap(g) for g in names], means, yerr=[groups[g]["sem"] for g in names], capsize=4,
                  color=[group_color(g) for g in names])
    for bar, g in zip(bars, names):
        ax.text(bar.get_x() + bar.get_width() / 2, 0.02, f"n = {groups[g]['n']}", ha="center", fontsize=8)
    ax.set_ylabel("estimated overall preference op (to follow)")
    ax.set_xlabel("participants' actual preference (persona group)")
    ax.set_title("Fig. 10: estimated preference by group")
    ax.set_ylim(0, max(0.85, max(means, default=0) + 0.1))
    return _save(fig, path)


def _by_pattern(block: dict, ylabel: str, title: str, path: Path) -> Path:
    pats = block["patterns"]
    names = [k for k in pats if pats[k]["n"]]
    fig, ax = plt.subplots(figsize=(5.5, 4), layout="constrained")
    ax.boxplot([pats[k]["values"] for k in names], tick_labels=names, showmeans=True)
    ax.set_xlabel("pattern")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{title}\n{_test_text(block['kruskal'])}", fontsize=10)
    return _save(fig, path)


def fig13(summary: dict, path: Path) -> Path:
    per = summary["fig13_colors"]["per_session"]
    labels = {"done_by_participant": "done by participant", "done_by_robot": "done by robot",
              "assigned_by_robot": "assigned by robot (to participant)",
              "assigned_by_participant": "assigned by participant (to robot)"}
    fig, ax = plt.subplots(figsize=(8, 4.4), layout="constrained")
    x = np.arange(len(COLORS))
    w = 0.2
    hatches = ("", "//", "..", "xx")
    for i, (key, label) in enumerate(labels.items()):
        ax.bar(x + (i - 1.5) * w, [per[key].get(c, 0) for c in COLORS], w, label=label,
               color=[BLOCK_COLORS[c] for c in COLORS], edgecolor="black", hatch=hatches[i])
    ax.set_xticks(x, COLORS)
    ax.set_ylabel("blocks per session")
    ax.set_title("Fig. 13: block colors done and assigned by each member")
    keys = [Patch(facecolor="white", edgecolor="black", hatch=h) for h in hatches]  # the bars' colour is the block's
    fig.legend(keys, list(labels.values()), loc="outside lower center", ncol=2, fontsize=8, frameon=False)
    return _save(fig, path)


def fig14(summary: dict, path: Path) -> Path:
    d = summary["fig14_correlations"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6), layout="constrained")
    panels = (("assigned_by_robot_to_participant", "robot_assigned_vs_op", "subtasks the robot assigned to the participant"),
              ("assigned_by_participant_to_robot", "participant_assigned_vs_op", "subtasks the participant assigned to the robot"))
    x = np.asarray(d["op"], dtype=float)
    for ax, (ykey, ckey, ylabel) in zip(axes, panels):
        y = np.asarray(d[ykey], dtype=float)
        for g in dict.fromkeys(d["group"]):
            sel = [i for i, gg in enumerate(d["group"]) if gg == g]
            ax.scatter(x[sel], y[sel], label=g, color=group_color(g), s=22)
        c = d[ckey]
        if c["pearson_r"] is not None:
            k, b = np.polyfit(x, y, 1)
            xs = np.linspace(x.min(), x.max(), 20)
            ax.plot(xs, k * xs + b, color="black", lw=1)
            ax.set_title(f"r = {c['pearson_r']:.2f} (p = {c['pearson_p']:.3g})", fontsize=10)
        else:
            ax.set_title("r undefined (too few participants or no spread)", fontsize=10)
        ax.set_xlabel("estimated following preference op\n(mean over tasks)")
        ax.set_ylabel(ylabel.replace(" to the", "\nto the") + " (all tasks)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels) or 1, fontsize=8, frameon=False)
    fig.suptitle("Fig. 14: estimated following preference and assignments")
    return _save(fig, path)


def _trace_axes(ax_f, ax_e, person: dict) -> None:
    for task in person["tasks"]:
        tr, ms = task["trace"], task["makespan"] or 1.0
        if not tr:
            continue
        t = [0.0] + [p[0] / ms for p in tr] + [1.0]
        f = [tr[0][1]] + [p[1] for p in tr] + [tr[-1][1]]
        e = [tr[0][2]] + [p[2] for p in tr] + [tr[-1][2]]
        ax_f.step(t, f, where="post", label=f"T{task['task']} ({task['pattern']})")
        ax_e.step(t, e, where="post")
    for ax, name in ((ax_f, "following"), (ax_e, "error-prone")):
        ax.set_ylim(0, 1)
        ax.set_ylabel(name, fontsize=8)
        ax.tick_params(labelsize=7)


def fig15(summary: dict, path: Path, per_participant: Path | None = None) -> list[Path]:
    """A grid of participants chosen across groups and personas, and one file per participant."""
    traces = summary["fig15_traces"]
    chosen, seen = [], {}
    for pid, p in traces.items():  # up to two of each persona, in the design's order
        if seen.get(p["persona"], 0) < 2:
            chosen.append(pid)
            seen[p["persona"]] = seen.get(p["persona"], 0) + 1
    chosen = chosen[:10]
    cols = min(5, max(1, len(chosen)))
    rows = (len(chosen) + cols - 1) // cols
    fig, axes = plt.subplots(2 * rows, cols, figsize=(3.2 * cols, 3.6 * rows + 0.6), squeeze=False, sharex=True,
                             layout="constrained")
    for k, pid in enumerate(chosen):
        r, c = divmod(k, cols)
        _trace_axes(axes[2 * r][c], axes[2 * r + 1][c], traces[pid])
        axes[2 * r][c].set_title(f"{pid}: {traces[pid]['persona']}", fontsize=9)
        axes[2 * r][c].legend(fontsize=6)
    for k in range(len(chosen), rows * cols):
        r, c = divmod(k, cols)
        axes[2 * r][c].axis("off")
        axes[2 * r + 1][c].axis("off")
    fig.suptitle("Fig. 15: the robot's estimates of following preference\nand error-proneness (normalised time)",
                 fontsize=10 if cols < 3 else 12)
    out = [_save(fig, path)]
    if per_participant is not None:
        for pid, person in traces.items():
            f, (a1, a2) = plt.subplots(2, 1, figsize=(5, 4), sharex=True, layout="constrained")
            _trace_axes(a1, a2, person)
            a1.set_title(f"{pid} ({person['group']}, {person['persona']})", fontsize=9)
            a1.legend(fontsize=7)
            a2.set_xlabel("normalised completion time")
            out.append(_save(f, per_participant / f"{pid}.png"))
    return out


def draw_all(summary: dict, folder: Path) -> list[Path]:
    files = [fig10(summary, folder / "fig10_op_by_group.png"),
             _by_pattern(summary["fig11_op_by_pattern"], "estimated overall preference op",
                         "Fig. 11: op by pattern", folder / "fig11_op_by_pattern.png"),
             _by_pattern(summary["fig12_assigned_by_robot_by_pattern"], "subtasks the robot assigned (R2)",
                         "Fig. 12: assigned by the robot, by pattern", folder / "fig12_assigned_by_pattern.png"),
             fig13(summary, folder / "fig13_colors.png"),
             fig14(summary, folder / "fig14_correlations.png")]
    files += fig15(summary, folder / "fig15_belief_traces.png", folder / "traces")
    return files
