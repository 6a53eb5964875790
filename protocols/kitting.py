"""Task model of the kitting study (000, Sec. IV.A-B, Fig. 8, Fig. 9, Table I).

Twenty placement subtasks tau_1..tau_20 fill four workspaces W1..W4 of five ordered spots each:
subtask ``i`` is spot ``(i - 1) % 5 + 1`` of workspace ``(i - 1) // 5 + 1``. Spot k of a workspace must be
filled before spot k + 1; workspaces are independent (Fig. 8, with dummy start tau_0 and finish tau_21).

Every subtask requires one block colour (from the pattern). Its nominal durations t_i^h and t_i^r depend on
whether that colour lies on the member's near or far table (Sec. IV.A):

    human: orange, green near;  pink, blue far        robot: pink, green near;  orange, blue far

(The text of Sec. IV.A is followed here; the column order of the extracted Table I looks swapped.)
The human's duration is walking time at 1.3 m/s (Sec. IV.B) over the round trip plus a handling time; the
robot's duration per table is an input (the world's robot motion will supply measured values later).

Allocation creates extra subtasks (tau_new, Fig. 9): an "assign" subtask (the robot tells the human, through
the GUI, to do subtask i) before each subtask allocated to the human, and a "fix" subtask (the robot returns
a wrong block on the conveyor) before the correct placement of each misplaced spot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

from .actions import COLORS
from .subtask import SubtaskState  # the Fig. 6 states: one definition for the whole project

N_WORKSPACES = 4
SPOTS_PER_WORKSPACE = 5
N_SUBTASKS = N_WORKSPACES * SPOTS_PER_WORKSPACE  # tau_1 .. tau_20
SUBTASK_IDS = tuple(range(1, N_SUBTASKS + 1))
START_ID = 0  # dummy tau_0 (Fig. 8)
FINISH_ID = N_SUBTASKS + 1  # dummy tau_21 (Fig. 8)

HUMAN = "human"
ROBOT = "robot"
MEMBERS = (HUMAN, ROBOT)

NEAR = "near"
FAR = "far"

# Which table (near / far from the shared area) holds each colour for each member (Sec. IV.A).
TABLE_OF_COLOR: Mapping[str, Mapping[str, str]] = {
    HUMAN: {"orange": NEAR, "green": NEAR, "pink": FAR, "blue": FAR},
    ROBOT: {"pink": NEAR, "green": NEAR, "orange": FAR, "blue": FAR},
}


STATE_VALUES = frozenset(s.value for s in SubtaskState)


def workspace_of(subtask: int) -> int:
    """Workspace index 1..4 of subtask 1..20."""
    _check_id(subtask)
    return (subtask - 1) // SPOTS_PER_WORKSPACE + 1


def spot_of(subtask: int) -> int:
    """Spot number 1..5 of subtask 1..20 inside its workspace."""
    _check_id(subtask)
    return (subtask - 1) % SPOTS_PER_WORKSPACE + 1


def chain_predecessor(subtask: int) -> int | None:
    """The subtask that must be placed before ``subtask`` (spot k-1 of the same workspace), or None for spot 1."""
    return None if spot_of(subtask) == 1 else subtask - 1


def chain_successor(subtask: int) -> int | None:
    return None if spot_of(subtask) == SPOTS_PER_WORKSPACE else subtask + 1


def _check_id(subtask: int) -> None:
    if not (1 <= subtask <= N_SUBTASKS):
        raise ValueError(f"subtask id must be in 1..{N_SUBTASKS}, got {subtask!r}")


@dataclass(frozen=True)
class KittingTiming:
    """Nominal durations (seconds). Defaults marked *chosen* are ours; the paper gives only the walking speed.

    - human_speed_mps = 1.3: the paper (Sec. IV.B, average walking speed).
    - human_distance_m: round-trip walking distance shared area -> table -> shared area. *chosen*
      (2 m near, 6 m far), to be replaced by the lab layout.
    - human_handling_s: pick, scan the marker on the tablet, place. *chosen* (3 s).
    - robot_duration_s: the robot's average pick-and-place time from its near / far table. The paper measured
      these but does not give them; *chosen* placeholders (25 s near, 45 s far: Fetch is slower than the human,
      Sec. V.A.4). The world / robot motion supplies the real ones.
    - assign_s: the robot's time to assign a subtask to the human through the GUI. Appendix B assumes zero;
      *chosen* 1 s so that the assignment is a visible robot action in the schedule (0 is allowed).
    - fix_s: the robot's time to return a wrong block from the shared area onto the conveyor. *chosen* 15 s.
    """

    human_speed_mps: float = 1.3
    human_distance_m: Mapping[str, float] = field(default_factory=lambda: {NEAR: 2.0, FAR: 6.0})
    human_handling_s: float = 3.0
    robot_duration_s: Mapping[str, float] = field(default_factory=lambda: {NEAR: 25.0, FAR: 45.0})
    assign_s: float = 1.0
    fix_s: float = 15.0

    def human_duration(self, color: str) -> float:
        """t_i^h for a subtask of this colour."""
        table = TABLE_OF_COLOR[HUMAN][_check_color(color)]
        return self.human_distance_m[table] / self.human_speed_mps + self.human_handling_s

    def robot_duration(self, color: str) -> float:
        """t_i^r for a subtask of this colour."""
        table = TABLE_OF_COLOR[ROBOT][_check_color(color)]
        return float(self.robot_duration_s[table])

    def duration(self, member: str, color: str) -> float:
        return self.human_duration(color) if member == HUMAN else self.robot_duration(color)


def _check_color(color: str) -> str:
    if color not in TABLE_OF_COLOR[HUMAN]:
        raise ValueError(f"unknown colour {color!r}; expected one of {COLORS}")
    return color


@dataclass(frozen=True)
class Subtask:
    """One placement subtask tau_i with its required colour and nominal durations."""

    id: int
    workspace: int
    spot: int
    color: str
    t_human: float  # t_i^h
    t_robot: float  # t_i^r
    predecessor: int | None  # chain predecessor (P(tau_{i-1}, tau_i) = 1), None for spot 1


def make_subtasks(pattern: Sequence[str], timing: KittingTiming | None = None) -> tuple[Subtask, ...]:
    """The 20 subtasks of Fig. 8 for a colour pattern (pattern[i - 1] is the colour of subtask i)."""
    timing = timing or KittingTiming()
    if len(pattern) != N_SUBTASKS:
        raise ValueError(f"a pattern has {N_SUBTASKS} colours, got {len(pattern)}")
    return tuple(
        Subtask(
            id=i,
            workspace=workspace_of(i),
            spot=spot_of(i),
            color=_check_color(pattern[i - 1]),
            t_human=timing.human_duration(pattern[i - 1]),
            t_robot=timing.robot_duration(pattern[i - 1]),
            predecessor=chain_predecessor(i),
        )
        for i in SUBTASK_IDS
    )


# ----------------------------------------------------------------------------------------------------------
# tau_new: the subtasks the schedule orders once an allocation is fixed (Fig. 9)

PLACE = "place"  # place the correct block on a spot (tau_i)
ASSIGN = "assign"  # the robot assigns tau_i to the human (tau_i^a, cyan in Fig. 9)
FIX = "fix"  # the robot returns the wrong block on spot i (tau_i^e, red in Fig. 9)


@dataclass(frozen=True)
class ScheduledTask:
    """A node of tau_new: ``kind`` of subtask ``subtask`` done by ``member`` in ``duration`` seconds.

    ``preds`` are indices into the tau_new tuple of the nodes that must finish before this one starts (eq. 16).
    ``in_progress`` nodes are already being executed: they start at time 0 and ``duration`` is the remaining time.
    """

    kind: str
    subtask: int
    member: str
    duration: float
    preds: tuple[int, ...] = ()
    in_progress: bool = False

    @property
    def key(self) -> tuple[str, int]:
        return (self.kind, self.subtask)


def build_tau_new(
    remaining: Sequence[int],
    allocation: Mapping[int, str],
    subtasks: Sequence[Subtask],
    timing: KittingTiming,
    *,
    needs_assign: Mapping[int, bool],
    misplaced: frozenset[int] | set[int] = frozenset(),
    in_progress: Mapping[tuple[str, int], float] | None = None,
) -> tuple[ScheduledTask, ...]:
    """Create tau_new (Algorithm 1 line 10) from the remaining placement subtasks and their allocation.

    - ``remaining``: ids of subtasks whose correct placement is still to be done (in progress included).
    - ``allocation[i]``: member placing subtask i.
    - ``needs_assign[i]``: True if subtask i is allocated to the human and the robot still has to tell them
      (adds an ASSIGN node before it; its predecessors are those of the placement, the spot's FIX included, so
      the robot can only assign a subtask that the human could start, as in Fig. 9's tau_7^a).
    - ``misplaced``: spots holding a wrong block: a FIX node (robot) precedes the spot's placement.
    - ``in_progress``: {(kind, subtask): remaining seconds} for nodes a member is executing now.
    Precedence: the chain spot k -> spot k+1 among remaining placements (completed spots impose nothing).
    """
    in_progress = dict(in_progress or {})
    by_id = {s.id: s for s in subtasks}
    remaining_set = set(remaining)
    nodes: list[ScheduledTask] = []
    index: dict[tuple[str, int], int] = {}

    def add(node: ScheduledTask) -> int:
        index[node.key] = len(nodes)
        nodes.append(node)
        return index[node.key]

    for i in sorted(remaining_set):  # increasing id: chain predecessors are added first
        st = by_id[i]
        member = allocation[i]
        place_preds: list[int] = []
        pred = st.predecessor
        if pred is not None and pred in remaining_set:
            place_preds.append(index[(PLACE, pred)])
        if i in misplaced:
            fix_key = (FIX, i)
            prog = fix_key in in_progress
            place_preds.append(
                add(ScheduledTask(FIX, i, ROBOT, in_progress.get(fix_key, timing.fix_s), (), prog))
            )
        if member == HUMAN and needs_assign.get(i, False):
            # the robot assigns a spot once the human could start it, and a wrong block is off it first:
            # R2 needs the spot in the initial state (Fig. 6), so the fix precedes the assignment
            assign_preds = tuple(place_preds)
            place_preds.append(add(ScheduledTask(ASSIGN, i, ROBOT, timing.assign_s, assign_preds)))
        key = (PLACE, i)
        prog = key in in_progress
        dur = in_progress.get(key, st.t_human if member == HUMAN else st.t_robot)
        add(ScheduledTask(PLACE, i, member, dur, () if prog else tuple(place_preds), prog))
    return tuple(nodes)
