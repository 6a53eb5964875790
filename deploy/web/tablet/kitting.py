"""What the kitting tablet shows and what its controls send (000 Fig. 7, section IV.B).

The view is built from what the team publishes: the planner's task board (the Fig. 6 state of every spot
and who is busy with what), its schedule (what comes next for each member), the world's warning light,
and the sheet the participant was given (the partially known pattern of 000 IV.A.1: a spot with two
colors on the sheet stays unknown on the tablet until a block lies on it or the robot names its color).
Whether an action H1-H6 is enabled, and why not, is ``protocols.subtask.check``: the transition table."""
from __future__ import annotations

from typing import Any

from protocols import actions as A
from protocols import subtask as st
from protocols.messages import Schedule
from protocols.patterns import Pattern

HUMAN_CODES = ("H1", "H2", "H3", "H4", "H5", "H6")


class FrameError(ValueError):
    """A page's frame that cannot become an action; the message is the reason the page shows."""


def spot_label(board: st.TaskBoard, subtask: int) -> str:
    return board.label(subtask)


def parse_spot(board: st.TaskBoard, spot: Any) -> int:
    """``"W2-3"`` (or a subtask number) -> the subtask id on ``board``."""
    if isinstance(spot, int) and not isinstance(spot, bool):
        if 1 <= spot <= board.size:
            return spot
        raise FrameError(f"spot {spot} does not exist (1..{board.size})")
    if not isinstance(spot, str):
        raise FrameError("'spot' must name a spot such as 'W1-3'")
    try:
        w, k = spot.upper().lstrip("W").split("-")
        w, k = int(w), int(k)
    except ValueError:
        raise FrameError(f"spot {spot!r} is not of the form W<workspace>-<spot>, e.g. 'W1-3'") from None
    if not (1 <= w <= board.workspaces and 1 <= k <= board.spots):
        raise FrameError(f"spot {spot!r} does not exist: W1-W{board.workspaces}, spots 1-{board.spots}")
    return (w - 1) * board.spots + k


def known_color(board: st.TaskBoard, sheet: Pattern, s: int) -> str | None:
    """The color the participant knows spot ``s`` needs: the sheet's only color, the block placed right on
    it, or None (two colors on the sheet and nothing placed yet)."""
    if board.state(s) is st.SubtaskState.PLACED_CORRECT:
        return board.spot_colors[s - 1]
    choices = sheet.choices(s) if s <= len(sheet.colors) else ()
    return choices[0] if len(choices) == 1 else None


def default_color(board: st.TaskBoard, sheet: Pattern, code: str, s: int) -> str | None:
    """The block color an action uses unless the person picks another: H4 the robot's assigned color,
    H1/H2 the known color (None when the sheet leaves it open: the page asks)."""
    if code == "H4":
        return board.assigned_colors[s - 1] or known_color(board, sheet, s)
    if code in ("H1", "H2"):
        return known_color(board, sheet, s)
    return None


def make(board: st.TaskBoard, sheet: Pattern, code: str, s: int, color: str | None) -> A.TeamAction:
    number = int(code[1])
    if number in (1, 2, 4):
        color = color or default_color(board, sheet, code, s)
        if color is None:
            raise FrameError(f"{code} on {board.label(s)}: the sheet shows two colors there; pick the block's color")
        if color not in A.COLORS:
            raise FrameError(f"unknown color {color!r}; the blocks are {', '.join(A.COLORS)}")
        return A.make_action(code, s, color=color)
    return A.make_action(code, s)


def action_from_frame(board: st.TaskBoard | None, sheet: Pattern, frame: dict) -> A.TeamAction:
    """A page's ``{"type": "action", "code": "H1", "spot": "W1-3", "color": "pink"}`` as a Table II action."""
    if board is None:
        raise FrameError("no task board yet: the planner has not published one")
    code = frame.get("code")
    if not isinstance(code, str) or code.upper() not in {c.value for c in A.ActionCode}:
        raise FrameError(f"unknown action code {code!r}; the participant's actions are {', '.join(HUMAN_CODES)}")
    code = code.upper()
    if code not in HUMAN_CODES:
        raise FrameError(f"{code} is the robot's action ({A.DESCRIPTIONS[A.ActionCode(code)]}); "
                         f"the participant's are {', '.join(HUMAN_CODES)}")
    color = frame.get("color")
    if color is not None and not isinstance(color, str):
        raise FrameError("'color' must be a color name")
    return make(board, sheet, code, parse_spot(board, frame.get("spot")), color)


def controls(board: st.TaskBoard, sheet: Pattern, pending: str = "") -> dict[str, dict[str, dict]]:
    """For every spot and H1-H6: enabled or not, the reason why not (the transition table's), and the
    color it would use. ``pending``: an action still waiting for the planner's answer disables all."""
    out: dict[str, dict[str, dict]] = {}
    for s in range(1, board.size + 1):
        row = {}
        for code in HUMAN_CODES:
            color = default_color(board, sheet, code, s)
            probe = color or board.pattern[s - 1]  # feasibility does not depend on the color (Fig. 6)
            verdict = st.check(board, A.make_action(code, s, color=probe) if int(code[1]) in (1, 2, 4)
                               else A.make_action(code, s))
            why = verdict.reason if not verdict.feasible else (
                f"waiting for the planner's answer to {pending}" if pending else "")
            row[code] = {"enabled": not why, "why": why, "color": color,
                         "title": A.DESCRIPTIONS[A.ActionCode(code)]}
        out[board.label(s)] = row
    return out


def _activity(board: st.TaskBoard, member: str) -> dict | None:
    a = board.activity_of(member)
    if a is None:
        return None
    return {"code": a.code.value, "spot": board.label(a.subtask), "color": a.color, "since": a.started,
            "text": f"{a.code.value} {A.DESCRIPTIONS[a.code].lower()} on {board.label(a.subtask)}"
                    + (f" ({a.color})" if a.color else "")}


def next_up(schedule: Schedule | None, member: str, now: float, busy_spot: str | None) -> dict | None:
    """The schedule's next entry for ``member`` (not what it is doing now)."""
    if schedule is None:
        return None
    for e in sorted(schedule.entries, key=lambda e: e.start):
        if e.member == member and e.finish > now and not (busy_spot and e.label.endswith(busy_spot)):
            return {"label": e.label, "start": round(e.start, 1), "finish": round(e.finish, 1)}
    return None


def view(board: st.TaskBoard | None, sheet: Pattern, *, schedule: Schedule | None, light: bool, now: float,
         human: str, robot: str, pending: str = "") -> dict:
    """The whole kitting page state (one JSON frame)."""
    if board is None:
        return {"scenario": "kitting", "time": now, "board": None}
    workspaces = []
    for w in range(board.workspaces):
        spots = []
        for k in range(board.spots):
            s = w * board.spots + k + 1
            act = board.activity_on(s)
            spots.append({"spot": board.label(s), "subtask": s, "state": board.state(s).value,
                          "known": known_color(board, sheet, s), "choices": list(sheet.choices(s)),
                          "on_spot": board.spot_colors[s - 1], "assigned": board.assigned_colors[s - 1],
                          "busy": f"{act.code.value} by the {act.member}" if act else None})
        workspaces.append(spots)
    mine, robots = _activity(board, "human"), _activity(board, "robot")
    return {
        "scenario": "kitting", "time": round(now, 2), "version": board.version,
        "workspaces": workspaces, "light": light,
        "robot": robots, "mine": mine,
        "next": {"participant": next_up(schedule, human, now, mine and mine["spot"]),
                 "robot": next_up(schedule, robot, now, robots and robots["spot"])},
        "controls": controls(board, sheet, pending),
        "placed": board.count(st.SubtaskState.PLACED_CORRECT), "size": board.size,
        "colors": list(A.COLORS),
    }
