"""The one palette of every figure and page: block colours, members, Fig. 6 states, persona groups.

A member's colour follows its role (robots blue-grey, the participant purple, further humans in
other warm colours), taken in team-file order, so that the same member has the same colour in the
run report, the study figures and the live view (which gets this palette as JSON)."""
from __future__ import annotations

# The four block colours of 000 Table I, drawn as colours a reader takes for those names.
BLOCK_COLORS: dict[str, str] = {"orange": "#f28e2b", "pink": "#e377c2", "green": "#59a14f", "blue": "#4e79a7"}
NO_BLOCK = "#9c9c9c"

# 000 Fig. 6: the state of a subtask (spot), with the words a reader understands.
STATE_COLORS: dict[str, str] = {
    "initial": "#e6e6e6", "assigned_human": "#f1ce63", "assigned_robot_correct": "#a0cbe8",
    "assigned_robot_incorrect": "#ff9d9a", "misplaced": "#d62728", "placed_correct": "#59a14f",
}
STATE_NAMES: dict[str, str] = {
    "initial": "open", "assigned_human": "assigned to the participant",
    "assigned_robot_correct": "assigned to the robot (right colour)",
    "assigned_robot_incorrect": "assigned to the robot (wrong colour)", "misplaced": "misplaced",
    "placed_correct": "placed correctly",
}

# The persona groups of 000 V.A.3 (Figs. 10, 14).
GROUP_COLORS: dict[str, str] = {"lead": "#4e79a7", "collaborative-lead": "#76b7b2", "collaborative-follow": "#edc948",
                                "follow": "#e15759", "other": "#9c9c9c"}
OTHER_GROUP = "#bab0ac"

# Members by role, in order of appearance in the team file.
HUMAN_COLORS = ("#8e44ad", "#d35400", "#b07aa1", "#9d7660")
ROBOT_COLORS = ("#34495e", "#1f77b4", "#17becf", "#7f7f7f")
ROBOT_KINDS = frozenset({"fetch", "pr2", "robot"})
HUMAN_KINDS = frozenset({"human", "fb-human", "tablet"})

# Fetch/build subtasks (001, 003): a fetch is drawn hatched in its member's colour, a build solid.
FETCH_HATCH = "///"


def block_color(name: str | None) -> str:
    return BLOCK_COLORS.get(name or "", NO_BLOCK)


def member_colors(members: list[tuple[str, str]]) -> dict[str, str]:
    """``[(name, kind), ...]`` in team-file order -> ``{name: colour}`` for the members who do the work
    (humans and robots; the planner, world and recorder get none)."""
    out: dict[str, str] = {}
    h = r = 0
    for name, kind in members:
        if kind in ROBOT_KINDS:
            out[name] = ROBOT_COLORS[r % len(ROBOT_COLORS)]
            r += 1
        elif kind in HUMAN_KINDS:
            out[name] = HUMAN_COLORS[h % len(HUMAN_COLORS)]
            h += 1
    return out


def group_color(group: str) -> str:
    return GROUP_COLORS.get(group, OTHER_GROUP)


def as_json() -> dict:
    """What the live view's page draws with."""
    return {"blocks": BLOCK_COLORS, "no_block": NO_BLOCK, "states": STATE_COLORS, "state_names": STATE_NAMES,
            "groups": GROUP_COLORS, "humans": list(HUMAN_COLORS), "robots": list(ROBOT_COLORS)}
