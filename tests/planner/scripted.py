"""A scripted human against the pure decision loop: simulated time, nominal durations."""
from __future__ import annotations

import random
from typing import Callable

from planner.kitting.planner import PlannerParams
from planner.kitting.loop import KittingLoop
from protocols import actions as A
from protocols import subtask as st

S = st.SubtaskState
PATTERN = ("orange", "pink", "green", "blue", "green", "pink", "blue", "orange", "orange", "green",
           "blue", "pink", "green", "orange", "blue", "pink", "pink", "blue", "orange", "green")

Script = Callable[[st.TaskBoard, random.Random], "A.TeamAction | None"]


def free_spots(board: st.TaskBoard) -> list[int]:
    return [s for s in range(1, board.size + 1) if board.state(s) is S.INITIAL and not board.activity_on(s)]


def placeable(board: st.TaskBoard, code: str = "H1") -> list[int]:
    return [s for s in free_spots(board)
            if st.check(board, A.make_action(code, s, color=board.pattern[s - 1])).feasible]


def wrong(color: str) -> str:
    return next(c for c in A.COLORS if c != color)


def leader(board, rng):
    """Assigns the robot every spot it can (right colors), places the rest itself, never follows."""
    mine = [s for s in range(1, board.size + 1) if board.state(s) is S.ASSIGNED_HUMAN]
    if mine:
        return A.make_action("H6", mine[0])
    given = sum(board.state(s) in (S.ASSIGNED_ROBOT_CORRECT, S.ASSIGNED_ROBOT_INCORRECT) for s in range(1, 21))
    free = free_spots(board)
    if free and given < 3:
        s = free[0]
        return A.make_action("H2", s, color=board.pattern[s - 1])
    spots = placeable(board)
    return A.make_action("H1", spots[0], color=board.pattern[spots[0] - 1]) if spots else None


def follower(board, rng):
    """Does what the robot assigns; takes a spot itself only when nothing was assigned."""
    mine = [s for s in range(1, board.size + 1) if board.state(s) is S.ASSIGNED_HUMAN
            and st.check(board, A.make_action("H4", s, color=board.pattern[s - 1])).feasible]
    if mine:
        return A.make_action("H4", mine[0], color=board.pattern[mine[0] - 1])
    spots = placeable(board)
    return A.make_action("H1", spots[-1], color=board.pattern[spots[-1] - 1]) if spots else None


def careless(error: float) -> Script:
    """Takes spots itself (and follows assignments) with a wrong color at rate ``error``."""
    def script(board, rng):
        mine = [s for s in range(1, board.size + 1) if board.state(s) is S.ASSIGNED_HUMAN
                and st.check(board, A.make_action("H4", s, color=board.pattern[s - 1])).feasible]
        code, spots = ("H4", mine) if mine else ("H1", placeable(board))
        if not spots:
            return None
        s = rng.choice(spots)
        color = board.pattern[s - 1] if rng.random() >= error else wrong(board.pattern[s - 1])
        return A.make_action(code, s, color=color)
    return script


def run(script: Script, *, seed: int = 0, dt: float = 0.5, max_time: float = 1500.0, think: float = 1.0):
    """Drive the loop to the end; returns (loop, end time, the robot's actions in order)."""
    rng = random.Random(seed)
    loop = KittingLoop(PATTERN, PlannerParams().with_work_limit())  # the same run on any machine
    timing = loop.params.timing
    human_done_at = robot_done_at = None
    next_decision = 0.0
    robot_actions: list[A.TeamAction] = []
    now = 0.0
    while now < max_time and not loop.board.done:
        human = loop.board.activity_of("human")
        if human and human_done_at is not None and now >= human_done_at:
            loop.finished("human", human.subtask)
            human_done_at, next_decision = None, now + think
        robot = loop.board.activity_of("robot")
        if robot and robot_done_at is not None and now >= robot_done_at:
            loop.finished("robot", robot.subtask)
            robot_done_at = None
        if loop.board.activity_of("human") is None and now >= next_decision:
            action = script(loop.board, rng)
            if action is not None and loop.human_action(action, now).feasible and action.physical:
                human_done_at = now + (timing.human_handling_s if action.code is A.ActionCode.H3
                                       else timing.human_duration(action.color))
            next_decision = now + think
        for action in loop.decide(now):
            robot_actions.append(action)
            if action.physical:
                robot_done_at = now + (timing.fix_s if action.code is A.ActionCode.R3
                                       else timing.robot_duration(action.color))
        now += dt
    return loop, now, robot_actions
