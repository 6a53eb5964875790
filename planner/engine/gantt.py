"""Gantt chart of a schedule (matplotlib, Agg backend): one row per member, bars coloured by
resource, the start window of the flexible schedule drawn as a thin line before each bar."""
from __future__ import annotations

from pathlib import Path


def plot_gantt(problem, schedule, path: str | Path, title: str | None = None) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    subs = {t.id: t for t in problem.subtasks}
    members = list(problem.members)
    res = sorted({t.resource for t in problem.subtasks if t.resource})
    cmap = plt.get_cmap("tab10")
    colour = {r: cmap(k % 10) for k, r in enumerate(res)}
    fig, ax = plt.subplots(figsize=(max(6.0, min(24.0, 0.12 * len(subs) + 6)), 0.6 * len(members) + 1.5))
    small = len(subs) <= 60
    for a in schedule.assignments:
        y = members.index(a.member)
        r = subs[a.subtask].resource
        ax.barh(y, a.finish - a.start, left=a.start, height=0.6,
                color=colour.get(r, (0.6, 0.6, 0.75)), edgecolor="black", linewidth=0.4)
        if a.earliest_start is not None and a.latest_start is not None and a.latest_start > a.earliest_start:
            ax.plot([a.earliest_start, a.latest_start], [y + 0.36, y + 0.36], color="grey", lw=1)
        if small:
            ax.text((a.start + a.finish) / 2, y, a.subtask, ha="center", va="center", fontsize=6)
    ax.set_yticks(range(len(members)), members)
    ax.invert_yaxis()
    ax.set_xlabel("time")
    ax.set_title(title or f"{problem.name}: makespan {schedule.makespan:g} "
                 f"(lower bound {schedule.lower_bound:g}, {schedule.status})")
    if res:
        from matplotlib.patches import Patch
        ax.legend(handles=[Patch(color=colour[r], label=r) for r in res], loc="lower right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
