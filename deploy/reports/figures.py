"""The run report's figures: Gantt charts (labels only where they fit), the board timeline of
000 Fig. 6 states to the session's end, belief traces, and the fetch/build measures per member.
Every figure uses constrained layout and puts its legend outside the data."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from .palette import BLOCK_COLORS, FETCH_HATCH, STATE_COLORS, STATE_NAMES, block_color  # noqa: E402
from .data import RunRecord, fetchbuild_actual, fetchbuild_planned, kitting_actual, kitting_placements, \
    spot_label  # noqa: E402

DPI = 120


@dataclass
class Figure:
    path: Path
    title: str
    caption: str
    unlabelled: list[dict] = field(default_factory=list)  # bars too short for their label


def _save(fig, path: Path, pdf=None) -> Path:
    """The PNG beside the page and, given a ``PdfPages``, one page of the report's PDF."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    if pdf is not None:
        pdf.savefig(fig)
    plt.close(fig)
    return path


def _below(ax, handles, labels, ncol: int) -> None:
    """A legend under the figure's axes (constrained layout makes room for it), never over the data."""
    ax.figure.legend(handles, labels, loc="outside lower center", ncol=ncol, fontsize=8, frameon=False)


def _ink(color: str) -> str:
    """Black or white text, whichever reads on ``color``."""
    r, g, b = to_rgb(color)
    return "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"


def gantt_axes(ax, bars: list[dict], lanes: list[str], lane_colors: dict[str, str], title: str) -> list[dict]:
    """Draw ``bars`` (lane, start, finish, color, text, [hatch]) on ``lanes``; label a bar only where its
    text fits inside it. Returns the bars left without a label."""
    texts = []
    for b in bars:
        y = lanes.index(b["lane"])
        ax.barh(y, max(b["finish"] - b["start"], 1e-3), left=b["start"], height=0.6, color=b["color"],
                edgecolor="black", linewidth=0.4, hatch=b.get("hatch"))
        t = ax.text((b["start"] + b["finish"]) / 2, y, b["text"], ha="center", va="center", fontsize=7, clip_on=True,
                    color=_ink(b["color"]),
                    bbox={"boxstyle": "square,pad=0.1", "fc": b["color"], "ec": "none"} if b.get("hatch") else None)
        texts.append((t, b))
    ax.set_yticks(range(len(lanes)), lanes)
    for tick, lane in zip(ax.get_yticklabels(), lanes):
        tick.set_color(lane_colors.get(lane, "black"))
        tick.set_fontweight("bold")
    ax.set_ylim(len(lanes) - 0.5, -0.5)
    ax.set_title(title, fontsize=10, loc="left")
    ax.grid(axis="x", color="#dddddd", linewidth=0.6)
    ax.set_axisbelow(True)
    return texts


def _drop_unfit(fig, texts) -> list[dict]:
    """After layout: remove every label wider than its bar (in pixels)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    hidden = []
    for t, b in texts:
        ax = t.axes
        x0, x1 = ax.transData.transform([(b["start"], 0), (b["finish"], 0)])[:, 0]
        room = (x1 - x0) - 3
        if t.get_window_extent(renderer).width > room and b.get("short"):
            t.set_text(b["short"])  # the spot alone
        if t.get_window_extent(renderer).width > room:
            t.remove()
            hidden.append(b)
    return hidden


def _unlabelled_note(hidden: list[dict]) -> str:
    return f" {len(hidden)} bars too short for their label are listed in the table below." if hidden else ""


def kitting_gantt(rec: RunRecord, path: Path, pdf=None) -> Figure:
    lanes = rec.workers
    pattern = rec.boards[0][2]["pattern"]
    spots = rec.boards[0][2].get("spots", 5)
    fig, axes = plt.subplots(2, 1, figsize=(11, 5.2), sharex=True, layout="constrained", dpi=DPI)
    texts = []
    if rec.schedules:
        t0, _, first = rec.schedules[0]
        planned = [{"lane": e["member"], "start": e["start"], "finish": e["finish"],
                    "color": block_color(pattern[e["subtask"] - 1]), "text": e["label"],
                    "short": spot_label(e["subtask"], spots),
                    "what": "planned"} for e in first["entries"]]
        lanes = list(dict.fromkeys(lanes + [b["lane"] for b in planned]))
        texts += gantt_axes(axes[0], planned, lanes, rec.colors,
                            f"planned at t = {t0:.0f} s (first schedule; makespan {first['makespan']:.0f} s)")
    actual = [{"lane": a["member"], "start": a["start"], "finish": a["finish"], "color": block_color(a["color"]),
               "text": f"{a['code']} {spot_label(a['subtask'], spots)}",
               "short": spot_label(a["subtask"], spots), "what": "actual"} for a in kitting_actual(rec)]
    lanes = list(dict.fromkeys(lanes + [b["lane"] for b in actual]))
    if not rec.schedules:
        axes[0].set_title("planned: no schedule was recorded", fontsize=10, loc="left")
        axes[0].set_yticks([])
    texts += gantt_axes(axes[1], actual, lanes, rec.colors,
                        f"actual (makespan {rec.summary.get('makespan', rec.end_time):.0f} s)")
    axes[1].set_xlabel("simulated seconds")
    _below(axes[1], [Patch(color=c) for c in BLOCK_COLORS.values()], [f"{c} block" for c in BLOCK_COLORS], 4)
    hidden = _drop_unfit(fig, texts)
    _save(fig, path, pdf)
    return Figure(path, "Schedule: planned and actual",
                  "Each bar is one subtask in its block's colour, on the lane of the member who does it. Top: the "
                  "planner's first schedule (assign = a Table II assignment, place = a placement); bottom: what the "
                  "members did (Table II codes, H = the participant's actions, R = the robot's)."
                  + _unlabelled_note(hidden), hidden)


def fetchbuild_gantt(rec: RunRecord, path: Path, pdf=None) -> Figure:
    planned, actual = fetchbuild_planned(rec), fetchbuild_actual(rec)
    lanes = list(dict.fromkeys(rec.workers + [b["member"] for b in planned + actual]))
    colors = rec.colors

    def bars(rows, what):
        return [{"lane": r["member"], "start": r["start"], "finish": r["finish"], "text": r["label"],
                 "color": colors.get(r["member"], "#bbbbbb"), "what": what,
                 "hatch": FETCH_HATCH if r["subtask"].startswith("fetch") else None} for r in rows]

    fig, axes = plt.subplots(2, 1, figsize=(11, 5.2), sharex=True, layout="constrained", dpi=DPI)
    ms = rec.schedules[0][2]["makespan"] if rec.schedules else 0
    texts = gantt_axes(axes[0], bars(planned, "planned"), lanes, colors, f"planned (first schedule; makespan {ms:.0f} s)")
    texts += gantt_axes(axes[1], bars(actual, "actual"), lanes, colors,
                        f"actual (assembly time {rec.summary.get('assembly_time', 0):.0f} s)")
    for r in rec.summary.get("reschedules", []) or []:
        at = r.get("at") if isinstance(r, dict) else None
        if at is not None:
            for ax in axes:
                ax.axvline(at, color="#d62728", lw=1, ls="--")
    for t, _, s in rec.schedules[1:]:
        for ax in axes:
            ax.axvline(t, color="#d62728", lw=1, ls="--")
    axes[1].set_xlabel("simulated seconds")
    _below(axes[1], [Patch(facecolor="white", edgecolor="black", hatch=FETCH_HATCH), Patch(facecolor="white", edgecolor="black"),
                     plt.Line2D([], [], color="#d62728", ls="--")], ["fetch", "build", "reschedule"], 3)
    hidden = _drop_unfit(fig, texts)
    _save(fig, path, pdf)
    return Figure(path, "Schedule: planned and actual",
                  "Each bar is one subtask (hatched: fetching a part kit; solid: building it) in its member's colour. "
                  "Top: the first schedule the planner dispatched (003 IV.F); bottom: each subtask from its member's "
                  "start to its finish. Dashed lines: reschedules."
                  + _unlabelled_note(hidden), hidden)


def board_timeline(rec: RunRecord, path: Path, pdf=None) -> Figure:
    """Every spot's state from the first board to the session's end; a marker where a block was placed, in
    the placing member's colour, and the last placement named."""
    pattern = rec.boards[0][2]["pattern"]
    spots = rec.boards[0][2].get("spots", 5)
    end = max(rec.end_time, rec.boards[-1][0])
    pad = max(0.02 * end, 1.0)
    n = len(pattern)
    fig, ax = plt.subplots(figsize=(11, 0.22 * n + 2.2), layout="constrained", dpi=DPI)
    spans = list(zip(rec.boards, [b[0] for b in rec.boards[1:]] + [end + pad]))
    for i in range(n):
        for (t0, _, b), t1 in spans:
            if t1 > t0:
                ax.barh(i, t1 - t0, left=t0, height=0.8, color=STATE_COLORS[b["states"][i]], linewidth=0)
    colors = rec.colors
    placements = kitting_placements(rec)
    for p in placements:
        ax.plot(p["time"], p["spot"] - 1, marker="v" if p["state"] == "placed_correct" else "X", ms=6,
                color=colors.get(p["by"], "black"), markeredgecolor="white", markeredgewidth=0.5, zorder=3)
    if placements:
        last = placements[-1]
        ax.annotate(f"last placement: {last['label']} by {last['by'] or '?'} at {last['time']:.1f} s",
                    (last["time"], last["spot"] - 1), xytext=(-8, 0), textcoords="offset points", ha="right",
                    va="center", fontsize=8, bbox={"boxstyle": "round", "fc": "white", "ec": "#888888"})
    ax.axvline(end, color="black", lw=0.8, ls="--")
    ax.set_xlim(0, end + pad)
    ax.set_yticks(range(n), [f"{spot_label(i + 1, spots)} {pattern[i]}" for i in range(n)], fontsize=7)
    for tick, c in zip(ax.get_yticklabels(), pattern):
        tick.set_color(block_color(c))
    ax.set_ylim(n - 0.5, -0.5)
    ax.set_xlabel("simulated seconds (dashed: the session's end)")
    ax.set_title("board timeline: the Fig. 6 state of every spot", fontsize=10, loc="left")
    handles = [Patch(color=c) for c in STATE_COLORS.values()]
    handles += [plt.Line2D([], [], ls="", marker="v", color=colors.get(m, "black")) for m in rec.workers]
    _below(ax, handles, [STATE_NAMES[s] for s in STATE_COLORS] + [f"placed by {m}" for m in rec.workers], 4)
    _save(fig, path, pdf)
    last = placements[-1] if placements else None
    return Figure(path, "Board timeline",
                  "One row per spot (W<workspace>-<spot> and the colour it needs), coloured by its state (000 Fig. 6) "
                  "from the first board to the end of the session; triangles mark placements in the colour of the "
                  "member who placed the block." + (f" The last placement: {last['label']} by {last['by']} at "
                                                    f"{last['time']:.1f} s." if last else ""))


def belief_traces(rec: RunRecord, path: Path, pdf=None) -> Figure:
    fig, ax = plt.subplots(figsize=(9, 3.2), layout="constrained", dpi=DPI)
    ts = [t for t, _, _ in rec.beliefs] + [rec.end_time]
    for key, label, color in (("mean_following", "following preference E[α_f]", "#4e79a7"),
                              ("mean_error", "error-proneness E[α_e]", "#e15759")):
        ys = [b[key] for _, _, b in rec.beliefs]
        ax.step(ts, ys + ys[-1:], where="post", label=label, color=color)
    ax.set_ylim(0, 1)
    ax.set_xlim(0, rec.end_time)
    ax.set_xlabel("simulated seconds")
    ax.set_ylabel("posterior mean")
    ax.grid(color="#eeeeee")
    _below(ax, *ax.get_legend_handles_labels(), 2)
    _save(fig, path, pdf)
    return Figure(path, "Belief traces",
                  "The planner's posterior means of the participant's following preference and error-proneness "
                  "(000 Appendix C, eqs. 24-27), updated after each of the participant's actions.")


def fetchbuild_measures(rec: RunRecord, path: Path, pdf=None) -> Figure:
    s = rec.summary
    members = [m for m in rec.workers if m in (s.get("idle_time") or {})] or list(s.get("idle_time") or {})
    colors = rec.colors
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(11, 3.2), layout="constrained", dpi=DPI)
    for ax, key, title, scale in ((a1, "idle_time", "idle time (s)", 1.0), (a2, "utilization", "utilization (%)", 100.0),
                                  (a3, "fiwa_by_member", "FIWA (003 Def. 1)", 1.0)):
        vals = [(s.get(key) or {}).get(m, 0) * scale for m in members]
        ax.bar(members, vals, color=[colors.get(m, "#bbbbbb") for m in members])
        ax.set_title(title, fontsize=10)
        ax.tick_params(axis="x", labelsize=8)
    _save(fig, path, pdf)
    return Figure(path, "Measures per member",
                  "003's idle time (the assembly time minus the time the member worked), 001's utilization (eqs. "
                  "18-19: the share of the assembly time it worked) and FIWA (003 Definition 1), per member.")
