"""How far each member's messages lagged the team's clock, read from a recording.

A message's lag is the clock's time when the recorder heard it (the last tick it had heard) minus the time the
message is stamped with (its sender's clock when it sent it). Zero means the sender kept up with the clock; a
member that falls behind (a busy machine, a slow step) stamps its messages with a time the clock has left. A
message stamped ahead of the recorder's clock (the world's events, published just before their tick) counts
as 0."""
from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np

NOT_MEMBER_KINDS = ("tick", "member_up", "member_down", "dropped", "invalid")
LAG_WARN_S = 2.0  # a p95 lag above this many simulated seconds: the team could not keep its pace
PACE_WARN = 0.75  # fast mode: a realtime factor below this share of the speed asked


def session_lags(db: Path) -> dict[str, dict[str, float]]:
    """sender -> {lag_p50_s, lag_p95_s, lag_max_s, messages}; the clock's own ticks are not counted."""
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        rows = con.execute("SELECT time, sender, kind FROM messages ORDER BY id").fetchall()
    finally:
        con.close()
    clock, lags = 0.0, {}
    for t, sender, kind in rows:
        if kind == "tick":
            clock = max(clock, t)
        elif kind not in NOT_MEMBER_KINDS and sender:
            lags.setdefault(sender, []).append(max(0.0, clock - t))
    out = {}
    for sender, xs in sorted(lags.items()):
        a = np.asarray(xs)
        out[sender] = {"lag_p50_s": round(float(np.percentile(a, 50)), 3), "lag_p95_s": round(float(np.percentile(a, 95)), 3),
                       "lag_max_s": round(float(a.max()), 3), "messages": int(a.size)}
    return out


def pace_warnings(summary: dict) -> list[str]:
    """What ``mixteam run`` warns about: members that lagged the clock, a fast session well below its speed."""
    out = []
    lag = summary.get("lag") or {}
    slow = {m: v for m, v in lag.items() if isinstance(v, dict) and v.get("lag_p95_s", 0.0) > LAG_WARN_S}
    if slow:
        out.append("the team could not keep its pace: " + ", ".join(
            f"{m} lagged the clock by {v['lag_p95_s']:g} s (p95; max {v['lag_max_s']:g} s)" for m, v in slow.items()))
    clock, factor = summary.get("clock", {}), summary.get("realtime_factor")
    if clock.get("mode") == "fast" and factor and factor < PACE_WARN * clock.get("speed", 1.0):
        out.append(f"the session ran at x{factor:g} real time of the x{clock['speed']:g} asked: "
                   f"the world's physics (which owns the clock) could not go faster on this machine")
    return out
