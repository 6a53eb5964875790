"""``mixteam report RUN``: a session's Gantt chart (planned and actual), belief traces
and board timeline, as PNG files and a small HTML page beside the recording."""
from __future__ import annotations

import html
import json
import sqlite3
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STATE_COLORS = {
    "initial": "#d9d9d9", "assigned_human": "#f4a261", "assigned_robot_correct": "#90caf9",
    "assigned_robot_incorrect": "#e76f51", "misplaced": "#c0392b", "placed_correct": "#2a9d8f",
}
BLOCK_COLORS = {"orange": "#f39c12", "pink": "#ff77aa", "green": "#27ae60", "blue": "#2e86de", None: "#888888"}


def _rows(con: sqlite3.Connection, kind: str) -> list[tuple[float, str, dict]]:
    return [(t, s, json.loads(b)) for t, s, b in
            con.execute("SELECT time, sender, body FROM messages WHERE kind = ? ORDER BY time, sender, seq", (kind,))]


def actual_intervals(boards: list[tuple[float, str, dict]]) -> list[dict]:
    """Physical actions as the board saw them: from acceptance to the reported finish."""
    open_: dict[tuple, dict] = {}
    done: list[dict] = []
    for t, _, b in boards:
        now = {(a["member"], a["subtask"], a["code"], a["started"]): a for a in b["busy"]}
        for key in list(open_):
            if key not in now:
                done.append({**open_.pop(key), "finish": t})
        for key, a in now.items():
            if key not in open_:
                open_[key] = {"member": a["member"], "subtask": a["subtask"], "code": a["code"],
                              "color": a["color"], "start": a["started"]}
    end = boards[-1][0] if boards else 0.0
    done += [{**a, "finish": end} for a in open_.values()]
    return done


def _gantt(ax, bars: list[dict], lanes: list[str], title: str, label) -> None:
    for b in bars:
        y = lanes.index(b["lane"])
        ax.barh(y, b["finish"] - b["start"], left=b["start"], color=b["color"], edgecolor="black", linewidth=0.4)
        if b["finish"] - b["start"] > 4:
            ax.text(b["start"] + 0.5, y, label(b), va="center", fontsize=6)
    ax.set_yticks(range(len(lanes)), lanes)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("simulated seconds")


def make_report(rundir: str | Path) -> list[Path]:
    rundir = Path(rundir)
    db = rundir / "session.sqlite"
    if not db.exists():
        raise FileNotFoundError(f"{db} not found: give a run folder made by `mixteam run`")
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    boards, schedules, beliefs = _rows(con, "task_board"), _rows(con, "schedule"), _rows(con, "belief")
    con.close()
    if not boards:
        raise ValueError(f"{db} has no task board: the report is for kitting sessions")
    summary = json.loads((rundir / "summary.json").read_text()) if (rundir / "summary.json").exists() else {}
    pattern = boards[0][2]["pattern"]
    label = lambda s: f"W{(s - 1) // 5 + 1}-{(s - 1) % 5 + 1}"  # noqa: E731
    out: list[Path] = []

    # Gantt: the first schedule (planned) and what happened (actual)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 5), sharex=True)
    if schedules:
        first = schedules[0][2]
        planned = [{"lane": e["member"], "start": e["start"], "finish": e["finish"],
                    "color": BLOCK_COLORS.get(pattern[e["subtask"] - 1]), "text": e["label"]} for e in first["entries"]]
        lanes = sorted({b["lane"] for b in planned})
        _gantt(ax1, planned, lanes, f"planned at t={schedules[0][0]:.0f} s (makespan {first['makespan']:.0f} s)",
               lambda b: b["text"])
    actual = [{"lane": a["member"], "start": a["start"], "finish": a["finish"],
               "color": BLOCK_COLORS.get(a["color"]), "text": f"{a['code']} {label(a['subtask'])}"}
              for a in actual_intervals(boards)]
    _gantt(ax2, actual, ["human", "robot"], f"actual (makespan {summary.get('makespan', boards[-1][0]):.0f} s)",
           lambda b: b["text"])
    fig.tight_layout()
    out.append(rundir / "gantt.png")
    fig.savefig(out[-1], dpi=120)
    plt.close(fig)

    # belief traces
    if beliefs:
        fig, ax = plt.subplots(figsize=(8, 3))
        ts = [t for t, _, _ in beliefs]
        ax.step(ts, [b["mean_following"] for _, _, b in beliefs], where="post", label="E[alpha_f] following preference")
        ax.step(ts, [b["mean_error"] for _, _, b in beliefs], where="post", label="E[alpha_e] error-proneness")
        ax.set_ylim(0, 1)
        ax.set_xlabel("simulated seconds")
        ax.legend(fontsize=8)
        fig.tight_layout()
        out.append(rundir / "belief.png")
        fig.savefig(out[-1], dpi=120)
        plt.close(fig)

    # board timeline: the state of every spot over time
    fig, ax = plt.subplots(figsize=(11, 4))
    end = boards[-1][0]
    for i in range(len(pattern)):
        for (t0, _, b0), nxt in zip(boards, boards[1:] + [(end, None, None)]):
            t1 = nxt[0]
            if t1 > t0:
                ax.barh(i, t1 - t0, left=t0, color=STATE_COLORS[b0["states"][i]], linewidth=0)
    ax.set_yticks(range(len(pattern)), [f"{label(i + 1)} {pattern[i]}" for i in range(len(pattern))], fontsize=6)
    ax.invert_yaxis()
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in STATE_COLORS.values()]
    ax.legend(handles, list(STATE_COLORS), fontsize=6, loc="lower right")
    ax.set_xlabel("simulated seconds")
    ax.set_title("board timeline (Fig. 6 states)", fontsize=9)
    fig.tight_layout()
    out.append(rundir / "board.png")
    fig.savefig(out[-1], dpi=120)
    plt.close(fig)

    rows = "".join(f"<tr><td>{html.escape(str(k))}</td><td>{html.escape(json.dumps(v))}</td></tr>"
                   for k, v in summary.items() if k not in ("peers",))
    images = "".join(f'<p><img src="{p.name}" style="max-width:100%"></p>' for p in out)
    page = rundir / "report.html"
    page.write_text(f"<!doctype html><meta charset='utf-8'><title>mixteam report</title>"
                    f"<h1>{html.escape(summary.get('team', 'session'))}: {html.escape(summary.get('outcome', ''))}</h1>"
                    f"{images}<table border=1 cellpadding=3>{rows}</table>")
    out.append(page)
    return out
