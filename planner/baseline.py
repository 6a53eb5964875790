"""A baseline robot policy: fix what is wrong, do what it was given, else take the
nearest feasible spot. Not the paper's planner (that is the MILP loop of
Algorithm 1); it is what a team runs without one, and a yardstick for it."""
from __future__ import annotations

from protocols.actions import TeamAction, make_action
from protocols.subtask import SubtaskState, TaskBoard, check

NEAR_ROBOT = ("pink", "green")  # Table I as IV.A.1 states it: pink and green near the robot


def next_robot_action(board: TaskBoard) -> TeamAction | None:
    """The robot's next Table II action on ``board``, or None to wait."""
    S = SubtaskState
    candidates: list[TeamAction] = []
    for s in range(1, board.size + 1):
        state = board.state(s)
        if state is S.ASSIGNED_ROBOT_INCORRECT:
            candidates.append(make_action("R6", s))  # a wrong assignment is rejected at once
    for s in range(1, board.size + 1):
        if board.state(s) is S.MISPLACED:
            candidates.append(make_action("R3", s))
    for s in range(1, board.size + 1):
        if board.state(s) is S.ASSIGNED_ROBOT_CORRECT:
            candidates.append(make_action("R4", s, color=board.pattern[s - 1]))
    free = [s for s in range(1, board.size + 1) if board.state(s) is S.INITIAL]
    free.sort(key=lambda s: (board.pattern[s - 1] not in NEAR_ROBOT, s))
    candidates += [make_action("R1", s, color=board.pattern[s - 1]) for s in free]
    return next((a for a in candidates if check(board, a).feasible), None)
