"""The Fig. 6 transition table: every action in every state, with the reason when infeasible."""
from __future__ import annotations

import msgspec
import pytest

from protocols.actions import ActionCode, make_action
from protocols.subtask import SubtaskState as S
from protocols.subtask import TaskBoard, abort, check, feasible_actions, finish, start

from .samples import PATTERN

# Written from the text of Fig. 6 and Table II, independently of protocols.subtask.TRANSITIONS:
# (code, source state) -> target with the pattern's color, target with a wrong color.
EXPECTED = {
    ("H1", S.INITIAL): (S.PLACED_CORRECT, S.MISPLACED),
    ("R1", S.INITIAL): (S.PLACED_CORRECT, S.MISPLACED),
    ("H2", S.INITIAL): (S.ASSIGNED_ROBOT_CORRECT, S.ASSIGNED_ROBOT_INCORRECT),
    ("R2", S.INITIAL): (S.ASSIGNED_HUMAN, S.ASSIGNED_HUMAN),
    ("H3", S.MISPLACED): (S.INITIAL, S.INITIAL),
    ("H3", S.PLACED_CORRECT): (S.INITIAL, S.INITIAL),
    ("R3", S.MISPLACED): (S.INITIAL, S.INITIAL),
    ("H4", S.ASSIGNED_HUMAN): (S.PLACED_CORRECT, S.MISPLACED),
    ("R4", S.ASSIGNED_ROBOT_CORRECT): (S.PLACED_CORRECT, S.PLACED_CORRECT),
    ("H5", S.ASSIGNED_ROBOT_CORRECT): (S.INITIAL, S.INITIAL),
    ("H5", S.ASSIGNED_ROBOT_INCORRECT): (S.INITIAL, S.INITIAL),
    ("R5", S.ASSIGNED_HUMAN): (S.INITIAL, S.INITIAL),
    ("H6", S.ASSIGNED_HUMAN): (S.INITIAL, S.INITIAL),
    ("R6", S.ASSIGNED_ROBOT_CORRECT): (S.INITIAL, S.INITIAL),
    ("R6", S.ASSIGNED_ROBOT_INCORRECT): (S.INITIAL, S.INITIAL),
}
WITH_COLOR = {1, 2, 4}


def board_with(state: S, subtask: int = 1) -> TaskBoard:
    b = TaskBoard.new(PATTERN)
    states = list(b.states)
    states[subtask - 1] = state
    return msgspec.structs.replace(b, states=tuple(states))


def action(code: str, subtask: int = 1, correct: bool = True):
    n = int(code[1])
    if n not in WITH_COLOR:
        return make_action(code, subtask)
    right = PATTERN[subtask - 1]
    return make_action(code, subtask, color=right if correct else next(c for c in ("orange", "blue") if c != right))


def apply(board: TaskBoard, a) -> TaskBoard:
    board = start(board, a, 1.0)
    return finish(board, a.actor) if a.physical else board


@pytest.mark.parametrize("state", list(S), ids=lambda s: s.value)
@pytest.mark.parametrize("code", [c.value for c in ActionCode])
@pytest.mark.parametrize("correct", [True, False], ids=["right_color", "wrong_color"])
def test_every_action_in_every_state(code, state, correct):
    board = board_with(state)
    a = action(code, correct=correct)
    verdict = check(board, a)
    expected = EXPECTED.get((code, state))
    if expected is None:
        assert not verdict.feasible
        assert state.value in verdict.reason and code in verdict.reason
        with pytest.raises(ValueError):
            start(board, a, 1.0)
    else:
        assert verdict.feasible, verdict.reason
        target = expected[0] if correct else expected[1]
        after = apply(board, a)
        assert after.state(1) is target
        assert after.busy == ()
        assert board.state(1) is state  # the original board is never changed


def test_spot_order_of_fig8():
    board = TaskBoard.new(PATTERN)
    v = check(board, action("H1", 2))
    assert not v.feasible and "W1-1 must hold a block before W1-2" in v.reason
    assert check(board, action("H1", 6)).feasible  # spot 1 of W2: workspaces are independent
    assert check(board, action("H2", 2)).feasible  # assigning ahead is allowed; placing is not
    board = apply(board, action("H1", 1, correct=False))  # a misplaced block still fills the spot
    assert check(board, action("R1", 2)).feasible


def test_one_block_at_a_time_and_what_the_other_is_doing():
    board = start(TaskBoard.new(PATTERN), action("H1", 1), 0.0)
    v = check(board, action("H1", 6))
    assert not v.feasible and "the human is still busy with H1 on W1-1" in v.reason
    assert check(board, action("H2", 6)).feasible  # the tablet works while walking
    v = check(board, action("R1", 1))
    assert not v.feasible and "the human is already doing H1 on W1-1" in v.reason

    board = apply(TaskBoard.new(PATTERN), action("H2", 1))
    board = start(board, action("R4", 1), 3.0)
    v = check(board, action("H5", 1))
    assert not v.feasible and "robot" in v.reason  # cannot cancel what the robot is doing


def test_out_of_range_subtask():
    v = check(TaskBoard.new(PATTERN), make_action("H5", 21))
    assert not v.feasible and "does not exist" in v.reason


def test_finish_and_abort():
    board = start(TaskBoard.new(PATTERN), action("R1", 1), 0.0)
    with pytest.raises(ValueError):
        finish(board, "human")
    assert abort(board, "robot").busy == () and abort(board, "robot").state(1) is S.INITIAL
    done = finish(board, "robot")
    assert done.state(1) is S.PLACED_CORRECT and done.spot_colors[0] == PATTERN[0]


def test_feasible_actions_at_start():
    codes = {a.code.value for a in feasible_actions(TaskBoard.new(PATTERN), "human")}
    assert codes == {"H1", "H2"}
    spots = {a.subtask for a in feasible_actions(TaskBoard.new(PATTERN), "robot") if a.code is ActionCode.R1}
    assert spots == {1, 6, 11, 16}


def test_board_done():
    board = TaskBoard.new(PATTERN)
    for s in range(1, 21):
        board = apply(board, action("R1", s))
    assert board.done and board.count(S.PLACED_CORRECT) == 20


def _running(board: TaskBoard, code: ActionCode, color: str, state: S) -> TaskBoard:
    """``board`` with the robot's ``code`` on spot 1 under way while the spot itself is at ``state``."""
    from protocols.subtask import Activity
    states = (state,) + board.states[1:]
    return msgspec.structs.replace(board, states=states, busy=(Activity("robot", code, 1, color, 0.0),))


def test_a_placement_whose_assignment_was_taken_back_meanwhile_is_a_placement_for_oneself():
    """The robot went down carrying a block to a spot the human had assigned it (R4); its work went back to the
    board, so the spot is initial again; then its body set the block down: the spot is placed (as R1), by color."""
    board = TaskBoard.new(PATTERN)
    right = finish(_running(board, ActionCode.R4, PATTERN[0], S.INITIAL), "robot")
    assert right.state(1) is S.PLACED_CORRECT and right.spot_colors[0] == PATTERN[0] and not right.busy
    other = next(c for c in ("red", "green", "blue", "yellow", "pink", "orange") if c != PATTERN[0])
    assert finish(_running(board, ActionCode.R4, other, S.INITIAL), "robot").state(1) is S.MISPLACED


def test_an_action_fig6_has_no_move_for_any_more_is_refused_with_a_reason_and_the_loop_goes_on():
    """A return (R3) of a block the human has meanwhile taken away: no Fig. 6 move from initial; finish says so
    (it raised StopIteration, which crashed the kitting planner in a fault study session), and the planner's loop
    drops the action and answers with the reason."""
    from planner.kitting.loop import KittingLoop
    board = _running(TaskBoard.new(PATTERN), ActionCode.R3, None, S.INITIAL)
    with pytest.raises(ValueError, match="cannot finish: the spot is"):
        finish(board, "robot")
    loop = KittingLoop(PATTERN)
    loop.board = board
    problem = loop.finished("robot", 1, True)
    assert problem and "cannot finish" in problem and loop.board.activity_of("robot") is None
