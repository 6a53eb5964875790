"""Algorithm 1 on scripted humans: what the robot estimates and does."""
from __future__ import annotations

import msgspec

from planner.kitting.belief import BeliefState
from planner.kitting.planner import BoardState, plan
from planner.kitting.loop import KittingLoop
from protocols import actions as A
from protocols.subtask import SubtaskState

from .scripted import PATTERN, careless, follower, leader, run


def codes(actions) -> list[str]:
    return [a.code.value for a in actions]


def test_a_leading_human_is_estimated_leading_and_gets_fewer_assignments():
    lead_loop, lead_end, lead_actions = run(leader)
    follow_loop, follow_end, follow_actions = run(follower)
    assert lead_loop.board.done and follow_loop.board.done
    assert lead_loop.belief.p_follow < 0.5 < 0.7 <= follow_loop.belief.p_follow + 1e-9
    assert lead_loop.counts["H2"] >= 3
    assert codes(lead_actions).count("R2") < codes(follow_actions).count("R2")
    assert codes(lead_actions).count("R4") >= 3  # it did the spots it was given


def test_repeated_mistakes_raise_the_error_belief_and_every_wrong_block_is_returned():
    sloppy, _, sloppy_actions = run(careless(0.6), seed=3)
    tidy, _, tidy_actions = run(careless(0.0), seed=3)
    assert sloppy.board.done and tidy.board.done
    assert sloppy.misplaced >= 10 and tidy.misplaced == 0
    assert codes(sloppy_actions).count("R3") == sloppy.misplaced  # each one back on the conveyor
    assert codes(tidy_actions).count("R3") == 0
    assert sloppy.belief.p_error > tidy.belief.p_error + 0.3


def test_an_error_prone_human_is_given_more_of_the_work_to_be_guided_through():
    """Eq. 10: the robot's cost grows with alpha_e, so allocation hands the human more subtasks
    (each one an R2 assignment: the robot guides rather than lets the human choose)."""
    board = BoardState(PATTERN, {i: SubtaskState.INITIAL for i in range(1, 21)})
    accurate = BeliefState.initial()
    sloppy = accurate
    for _ in range(8):
        sloppy = sloppy.observe(None, "M1")
    assert sloppy.p_error > 0.6
    to_human = {name: sum(m == "human" for m in plan(board, b).allocation.values())
                for name, b in (("accurate", accurate), ("sloppy", sloppy))}
    assert to_human["sloppy"] > to_human["accurate"]


def test_the_robot_waits_for_the_human_to_start():
    loop = KittingLoop(PATTERN)
    assert loop.decide(0.0) == []
    loop.human_action(A.make_action("H2", 6, color=PATTERN[5]), 0.0)  # an assignment is not a start
    assert loop.decide(0.5) == []
    loop.human_action(A.make_action("H1", 1, color=PATTERN[0]), 1.0)
    assert loop.decide(1.0)


def test_a_wrong_assignment_is_rejected_by_the_robot():
    loop = KittingLoop(PATTERN)
    loop.human_action(A.make_action("H1", 1, color=PATTERN[0]), 0.0)
    loop.human_action(A.make_action("H2", 6, color="orange" if PATTERN[5] != "orange" else "blue"), 0.0)
    assert loop.board.state(6) is SubtaskState.ASSIGNED_ROBOT_INCORRECT
    actions = loop.decide(0.0)
    assert actions[0].code is A.ActionCode.R6 and actions[0].subtask == 6
    assert loop.board.state(6) is SubtaskState.INITIAL


def test_infeasible_actions_leave_the_board_and_belief_unchanged():
    loop = KittingLoop(PATTERN)
    loop.human_action(A.make_action("H1", 1, color=PATTERN[0]), 0.0)
    busy = A.make_action("R1", 11, color=PATTERN[10])  # the robot at work on W3-1
    assert loop.apply_robot(busy, 0.0)
    board, belief, counts = loop.board, loop.belief, dict(loop.counts)
    for action in (A.make_action("H1", 3, color=PATTERN[2]),  # spot order of W1
                   A.make_action("H1", busy.subtask, color=PATTERN[busy.subtask - 1]),  # the robot is on it
                   A.make_action("H4", 7, color=PATTERN[6]),  # nothing was assigned to the human
                   A.make_action("H1", 6, color=PATTERN[5])):  # the human is still carrying a block
        verdict = loop.human_action(action, 2.0)
        assert not verdict.feasible and verdict.reason
    assert msgspec.structs.asdict(loop.board) == msgspec.structs.asdict(board)
    assert loop.belief is belief and dict(loop.counts) == counts
    assert loop.rejected == 4


def test_only_the_humans_own_choices_count_for_alpha_e():
    """000 Appendix C after eq. 26: right and wrong actions count for alpha_e "if they are not assigned to the
    human by the robot". A block placed on the robot's assignment (H4), right or wrong, leaves alpha_e alone;
    the same wrong block chosen by the human (H1) raises it, a right one lowers it."""
    def after(code: str, right: bool) -> KittingLoop:
        loop = KittingLoop(PATTERN)
        color = PATTERN[0] if right else next(c for c in A.COLORS if c != PATTERN[0])
        if code == "H4":
            assert loop.apply_robot(A.make_action("R2", 1, color=PATTERN[0]), 0.0)
        assert loop.human_action(A.make_action(code, 1, color=color), 0.0).feasible
        assert loop.finished("human", 1) is None
        assert (loop.board.state(1) is SubtaskState.MISPLACED) is not right
        return loop

    prior = BeliefState.initial().p_error
    for right in (True, False):
        followed = after("H4", right)
        assert followed.belief.error_history == () and followed.belief.p_error == prior
    assert after("H1", False).belief.p_error > prior > after("H1", True).belief.p_error
    assert after("H4", False).misplaced == 1  # still a mistake on the board, returned and counted
