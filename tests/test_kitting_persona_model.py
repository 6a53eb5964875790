"""The simulated kitting participant's decisions on partially known spots (000 V.A.5), without a session:
a spot it leaves for the robot it neither takes nor hands over, and it does it when the robot assigns it."""
from __future__ import annotations

import random
from types import SimpleNamespace

from agents.kitting.participant import SimulatedHuman
from agents.kitting.persona import KittingPersona
from protocols import actions as A
from protocols import subtask as st
from protocols.patterns import pattern

SHEET = pattern("B")


def human(**persona) -> SimulatedHuman:
    h = SimulatedHuman.__new__(SimulatedHuman)  # the decision model only: no peer, no session
    h.persona = KittingPersona(**persona)
    h.sheet = SHEET
    h.rng = random.Random(3)
    h.left = {}
    h.params = SimpleNamespace(max_assigned_to_robot=2)
    h.now = 0.0
    return h


def board_after_first_block(*assigned: int) -> st.TaskBoard:
    b = st.TaskBoard.new(SHEET.colors)
    first = next(s for s in (1, 6, 11, 16) if s not in SHEET.decoys)
    b = st.finish(st.start(b, A.make_action("H1", first, color=SHEET.colors[first - 1]), 0.0), "human")
    for s in assigned:
        b = st.start(b, A.make_action("R2", s, color=SHEET.colors[s - 1]), 0.0)
    return b


def test_a_spot_left_for_the_robot_is_done_when_the_robot_assigns_it():
    unsure = next(s for s in (1, 6, 11, 16) if s in SHEET.decoys)
    _, sure = [s for s in (1, 6, 11, 16) if s not in SHEET.decoys][:2]  # B: W2-1 placed, W3-1 known
    leader = human(follow=0.0, assign=0.0, wait_for_robot=0.0, defer_unsure=1.0)
    assert leader.choose(board_after_first_block(unsure)).code is A.ActionCode.H4  # it relies on the robot here
    assert leader.choose(board_after_first_block(sure)).code is A.ActionCode.H6  # and leads where it knows
    guesser = human(follow=0.0, assign=0.0, wait_for_robot=0.0, defer_unsure=0.0)
    assert guesser.choose(board_after_first_block(unsure)).code is A.ActionCode.H6


def test_a_spot_left_for_the_robot_stays_left():
    """The choice is made once per spot, not again at every decision: however often it decides, a participant
    never takes or hands over a spot it left, and it does take the partially known spots it did not leave."""
    b = board_after_first_block()
    h = human(follow=0.5, assign=0.3, wait_for_robot=0.0, defer_unsure=0.5)
    chosen = set()
    for _ in range(400):
        a = h.choose(b)
        if a is not None and a.code in (A.ActionCode.H1, A.ActionCode.H2):
            chosen.add(a.subtask)
    left = {s for s, v in h.left.items() if v}
    assert left and not chosen & left
    assert chosen & SHEET.decoys.keys()  # the partially known spots it did not leave, it takes or hands over
