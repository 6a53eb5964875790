"""The subtask state graph of Fig. 6 (000) and the task board.

A subtask is a spot of a workspace (Fig. 8: W1-W4 of five numbered spots; a spot
is filled only after the spot before it in the same workspace). The board holds
the Fig. 6 state of every subtask and what each member is doing now. Physical
actions (H1, H3, H4, R1, R3, R4) start when accepted and change the state when
the member reports the work finished; the others change it at once.

``check(board, action)`` answers "is this action feasible now, and if not, why";
``start``/``finish`` return a new board and never change the one given.
"""
from __future__ import annotations

import enum
from typing import Literal

import msgspec

from .actions import ActionCode, Color, Role, TeamAction


class SubtaskState(str, enum.Enum):
    INITIAL = "initial"
    ASSIGNED_ROBOT_CORRECT = "assigned_robot_correct"
    ASSIGNED_ROBOT_INCORRECT = "assigned_robot_incorrect"
    MISPLACED = "misplaced"
    ASSIGNED_HUMAN = "assigned_human"
    PLACED_CORRECT = "placed_correct"


S = SubtaskState
Condition = Literal["any", "correct", "wrong"]  # the action's color against the pattern


class Transition(msgspec.Struct, frozen=True):
    code: ActionCode
    source: SubtaskState
    target: SubtaskState
    when: Condition = "any"


# Fig. 6 as a table: which action moves which state to which (and on which color).
TRANSITIONS: tuple[Transition, ...] = (
    # H1 / R1: a member places a block for itself; a wrong color leaves the spot misplaced.
    Transition(ActionCode.H1, S.INITIAL, S.PLACED_CORRECT, "correct"),
    Transition(ActionCode.H1, S.INITIAL, S.MISPLACED, "wrong"),
    Transition(ActionCode.R1, S.INITIAL, S.PLACED_CORRECT, "correct"),
    Transition(ActionCode.R1, S.INITIAL, S.MISPLACED, "wrong"),
    # H2: the human assigns a spot to the robot, with the right or the wrong color.
    Transition(ActionCode.H2, S.INITIAL, S.ASSIGNED_ROBOT_CORRECT, "correct"),
    Transition(ActionCode.H2, S.INITIAL, S.ASSIGNED_ROBOT_INCORRECT, "wrong"),
    # R2: the robot assigns a spot to the human.
    Transition(ActionCode.R2, S.INITIAL, S.ASSIGNED_HUMAN),
    # H3: the human removes any block; R3: the robot returns a wrong one (by conveyor).
    Transition(ActionCode.H3, S.MISPLACED, S.INITIAL),
    Transition(ActionCode.H3, S.PLACED_CORRECT, S.INITIAL),
    Transition(ActionCode.R3, S.MISPLACED, S.INITIAL),
    # H4: the human performs the robot's assignment (and may still pick the wrong color).
    Transition(ActionCode.H4, S.ASSIGNED_HUMAN, S.PLACED_CORRECT, "correct"),
    Transition(ActionCode.H4, S.ASSIGNED_HUMAN, S.MISPLACED, "wrong"),
    # R4: the robot performs a correct assignment of the human.
    Transition(ActionCode.R4, S.ASSIGNED_ROBOT_CORRECT, S.PLACED_CORRECT),
    # H5 / R5: take back an assignment made to the other member.
    Transition(ActionCode.H5, S.ASSIGNED_ROBOT_CORRECT, S.INITIAL),
    Transition(ActionCode.H5, S.ASSIGNED_ROBOT_INCORRECT, S.INITIAL),
    Transition(ActionCode.R5, S.ASSIGNED_HUMAN, S.INITIAL),
    # H6 / R6: refuse an assignment (H6 = H4 then H3 on the tablet only, Remark IV.A.3).
    Transition(ActionCode.H6, S.ASSIGNED_HUMAN, S.INITIAL),
    Transition(ActionCode.R6, S.ASSIGNED_ROBOT_INCORRECT, S.INITIAL),
    Transition(ActionCode.R6, S.ASSIGNED_ROBOT_CORRECT, S.INITIAL),
)

PLACING = frozenset({ActionCode.H1, ActionCode.H4, ActionCode.R1, ActionCode.R4})
OCCUPIED = frozenset({S.PLACED_CORRECT, S.MISPLACED})  # a block lies on the spot
ASSIGNED = frozenset({S.ASSIGNED_HUMAN, S.ASSIGNED_ROBOT_CORRECT, S.ASSIGNED_ROBOT_INCORRECT})


class Activity(msgspec.Struct, frozen=True):
    """A physical action a member has started and not yet finished."""

    member: Role
    code: ActionCode
    subtask: int
    color: Color | None
    started: float


class Verdict(msgspec.Struct, frozen=True):
    feasible: bool
    reason: str = ""
    target: SubtaskState | None = None


class TaskBoard(msgspec.Struct, frozen=True, tag="task_board", tag_field="kind"):
    """The state of every subtask (index ``subtask - 1``) and who is busy with what."""

    pattern: tuple[Color, ...]
    states: tuple[SubtaskState, ...]
    spot_colors: tuple[Color | None, ...]  # the block lying on each spot
    assigned_colors: tuple[Color | None, ...]  # the color an assignment asked for
    busy: tuple[Activity, ...] = ()
    workspaces: int = 4
    spots: int = 5
    version: int = 0

    @classmethod
    def new(cls, pattern: tuple[str, ...] | list[str], workspaces: int = 4, spots: int = 5) -> "TaskBoard":
        if len(pattern) != workspaces * spots:
            raise ValueError(f"a pattern for {workspaces}x{spots} spots needs {workspaces * spots} colors, got {len(pattern)}")
        n = len(pattern)
        return cls(tuple(pattern), (S.INITIAL,) * n, (None,) * n, (None,) * n, (), workspaces, spots)

    # --- reading -----------------------------------------------------------
    @property
    def size(self) -> int:
        return len(self.states)

    def state(self, subtask: int) -> SubtaskState:
        return self.states[subtask - 1]

    def label(self, subtask: int) -> str:
        w, k = divmod(subtask - 1, self.spots)
        return f"W{w + 1}-{k + 1}"

    def predecessor(self, subtask: int) -> int | None:
        """The spot before this one in its workspace (Fig. 8), or None for spot 1."""
        return None if (subtask - 1) % self.spots == 0 else subtask - 1

    def activity_of(self, member: str) -> Activity | None:
        return next((a for a in self.busy if a.member == member), None)

    def activity_on(self, subtask: int) -> Activity | None:
        return next((a for a in self.busy if a.subtask == subtask), None)

    @property
    def done(self) -> bool:
        return all(s is S.PLACED_CORRECT for s in self.states) and not self.busy

    def count(self, state: SubtaskState) -> int:
        return sum(1 for s in self.states if s is state)


def _condition_met(when: Condition, board: TaskBoard, action: TeamAction) -> bool:
    if when == "any":
        return True
    correct = getattr(action, "color", None) == board.pattern[action.subtask - 1]
    return correct if when == "correct" else not correct


def check(board: TaskBoard, action: TeamAction) -> Verdict:
    """Is ``action`` feasible on ``board`` now? If not, the verdict says why."""
    code = action.code
    if not 1 <= action.subtask <= board.size:
        return Verdict(False, f"subtask {action.subtask} does not exist (the board has 1..{board.size})")
    where = board.label(action.subtask)
    mine = board.activity_of(action.actor)
    if action.physical and mine is not None:
        return Verdict(False, f"the {action.actor} is still busy with {mine.code.value} on {board.label(mine.subtask)}; one block at a time")
    other = board.activity_on(action.subtask)
    if other is not None:
        who = "the " + other.member if other.member != action.actor else "they"
        return Verdict(False, f"{who} {'is' if other.member != action.actor else 'are'} already doing {other.code.value} on {where}")
    state = board.state(action.subtask)
    rows = [t for t in TRANSITIONS if t.code == code and t.source is state]
    if not rows:
        sources = sorted({t.source.value for t in TRANSITIONS if t.code == code})
        return Verdict(False, f"{code.value} needs {where} in state {' or '.join(sources)}, but it is {state.value}")
    row = next((t for t in rows if _condition_met(t.when, board, action)), None)
    if row is None:  # only possible for a code whose every row has a color condition
        return Verdict(False, f"{code.value} on {where} has no transition for color {getattr(action, 'color', None)}")
    if code in PLACING:
        before = board.predecessor(action.subtask)
        if before is not None and board.state(before) not in OCCUPIED:
            return Verdict(False, f"spot order (Fig. 8): {board.label(before)} must hold a block before {where}")
    return Verdict(True, "", row.target)


def _with_state(board: TaskBoard, subtask: int, target: SubtaskState, action: TeamAction | Activity) -> TaskBoard:
    i = subtask - 1
    states = list(board.states)
    spot_colors = list(board.spot_colors)
    assigned = list(board.assigned_colors)
    states[i] = target
    code = action.code
    color = getattr(action, "color", None)
    if target in OCCUPIED:
        spot_colors[i] = color
    elif code in (ActionCode.H3, ActionCode.R3):
        spot_colors[i] = None
    if code in (ActionCode.H2, ActionCode.R2):
        assigned[i] = color
    elif target not in ASSIGNED:
        assigned[i] = None
    return msgspec.structs.replace(
        board, states=tuple(states), spot_colors=tuple(spot_colors), assigned_colors=tuple(assigned),
        version=board.version + 1,
    )


def start(board: TaskBoard, action: TeamAction, now: float) -> TaskBoard:
    """Apply an accepted action: a physical one becomes the member's activity, any other changes the state."""
    verdict = check(board, action)
    if not verdict.feasible:
        raise ValueError(verdict.reason)
    if action.physical:
        activity = Activity(action.actor, action.code, action.subtask, getattr(action, "color", None), now)
        return msgspec.structs.replace(board, busy=board.busy + (activity,), version=board.version + 1)
    return _with_state(board, action.subtask, verdict.target, action)


def finish(board: TaskBoard, member: str) -> TaskBoard:
    """The member's physical action is done: its subtask takes the Fig. 6 target state."""
    activity = board.activity_of(member)
    if activity is None:
        raise ValueError(f"the {member} has no action in progress to finish")
    state = board.state(activity.subtask)
    correct = activity.color == board.pattern[activity.subtask - 1]
    code = activity.code
    if state is S.INITIAL and code in (ActionCode.H4, ActionCode.R4):
        # the assignment was taken back while the block was on its way (its member went down and its work went
        # back to the board): a block placed on a free spot is a placement for oneself
        code = ActionCode.H1 if code is ActionCode.H4 else ActionCode.R1
    row = next((t for t in TRANSITIONS if t.code == code and t.source is state
                and (t.when == "any" or (t.when == "correct") == correct)), None)
    if row is None:  # the subtask moved on while the action ran in a way Fig. 6 has no move for
        raise ValueError(f"the {member}'s {activity.code.value} on {board.label(activity.subtask)} cannot finish: "
                         f"the spot is {state.value} now")
    rest = tuple(a for a in board.busy if a is not activity)
    board = msgspec.structs.replace(board, busy=rest)
    return _with_state(board, activity.subtask, row.target, activity)


def abort(board: TaskBoard, member: str) -> TaskBoard:
    """The member stopped (died, was cancelled) before finishing: nothing moved."""
    rest = tuple(a for a in board.busy if a.member != member)
    if len(rest) == len(board.busy):
        return board
    return msgspec.structs.replace(board, busy=rest, version=board.version + 1)


def release(board: TaskBoard, member: Role, keep_activity: bool = False) -> TaskBoard:
    """The member left the team: its action in progress is void and the subtasks
    assigned to it go back to the initial state. ``keep_activity``: its action in progress stays (its body
    goes on with it without the member, in a world that will say how it ended)."""
    if not keep_activity:
        board = abort(board, member)
    mine = {S.ASSIGNED_HUMAN} if member == "human" else {S.ASSIGNED_ROBOT_CORRECT, S.ASSIGNED_ROBOT_INCORRECT}
    if not any(s in mine for s in board.states):
        return board
    states = tuple(S.INITIAL if s in mine else s for s in board.states)
    assigned = tuple(None if s in mine else c for s, c in zip(board.states, board.assigned_colors))
    return msgspec.structs.replace(board, states=states, assigned_colors=assigned, version=board.version + 1)


def feasible_actions(board: TaskBoard, actor: Role) -> list[TeamAction]:
    """Every action the actor may take now (one color per subtask where color matters: the pattern's and one wrong)."""
    from .actions import COLORS, make_action

    out: list[TeamAction] = []
    for code in ActionCode:
        if code.actor != actor:
            continue
        for s in range(1, board.size + 1):
            kwargs_list: list[dict] = [{}]
            if code.number in (1, 2, 4):
                right = board.pattern[s - 1]
                wrong = next(c for c in COLORS if c != right)
                kwargs_list = [{"color": right}, {"color": wrong}]
            for kw in kwargs_list:
                a = make_action(code, s, **kw)
                if check(board, a).feasible:
                    out.append(a)
    return out
