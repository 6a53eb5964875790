"""The human member as a simulated persona: it reads the board, chooses Table II
actions with its own leading/following tendency and error rate, takes the time
the walk takes, and reports when a block is placed. A real tablet speaks the same
keys in its place."""
from __future__ import annotations

import random

import msgspec

from protocols import actions as A
from protocols import subtask as st
from protocols.messages import AckFinish, Envelope, Rejection, Tick
from protocols.peer import Peer

from planner.kitting_tasks import KittingTiming


class PersonaSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    lead: float = 0.3  # chance to assign a free spot to the robot rather than take it
    follow: float = 0.8  # chance to perform a spot the robot assigned (else reject it, H6)
    error: float = 0.1  # chance to pick a wrong color
    think: float = 1.0  # s between decisions
    max_assigned_to_robot: int = 2  # outstanding H2 assignments before taking spots oneself
    verdict_timeout: float = 30.0  # s without an answer to an action before deciding again
    planner: str = "planner"
    timing: KittingTiming = msgspec.field(default_factory=KittingTiming)  # the scenario's durations

    def __post_init__(self) -> None:
        for name in ("lead", "follow", "error"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"persona {name} must be within [0, 1]")


class SimulatedHuman(Peer):
    kind = "human"
    settings_type = PersonaSettings

    def setup(self) -> None:
        self.rng = random.Random(f"{self.settings.seed}:{self.name}")
        self.board: st.TaskBoard | None = None
        self.pending: A.TeamAction | None = None  # sent, verdict not seen yet
        self.pending_version = -1
        self.sent_at = 0.0
        self.working: st.Activity | None = None  # the physical action the board says I am doing
        self.finished: st.Activity | None = None  # the last one I reported done
        self.done_at = 0.0
        self.next_decision = 0.0
        self.subscribe(self.keys.board, self.on_board)
        self.subscribe(self.keys.command(self.name), self.on_command)

    def on_board(self, env: Envelope) -> None:
        board = env.body
        if not isinstance(board, st.TaskBoard) or (self.board and board.version < self.board.version):
            return
        self.board = board
        mine = board.activity_of("human")
        if mine is not None and mine != self.working and mine != self.finished:
            # the board is the truth: the planner accepted this as my action, so I am doing it
            t = self.params.timing
            took = t.human_handling_s if mine.code is A.ActionCode.H3 else t.human_duration(mine.color)
            self.working, self.done_at = mine, mine.started + took
        if self.pending is not None and board.version > self.pending_version:
            if not self.pending.physical or (mine is not None and mine.subtask == self.pending.subtask):
                self.pending = None  # applied (a rejection comes on the command key otherwise)

    def on_command(self, env: Envelope) -> None:
        if isinstance(env.body, Rejection):
            self.log.info("my %s was rejected: %s", env.body.of_kind, env.body.reason)
            self.pending = None
            self.next_decision = self.now + self.params.think

    def on_tick(self, tick: Tick) -> None:
        if self.working is not None and self.now >= self.done_at:
            self.publish(self.keys.action(self.name), AckFinish(member=self.name, subtask=self.working.subtask))
            self.working, self.finished = None, self.working
            self.next_decision = self.now + self.params.think
            return
        if self.pending is not None and self.now - self.sent_at > self.params.verdict_timeout:
            self.log.info("no answer to my %s for %.0f s: deciding again", self.pending.code.value,
                          self.params.verdict_timeout)
            self.pending = None
        if self.working or self.pending or self.board is None or self.now < self.next_decision:
            return
        action = self.choose(self.board)
        if action is not None:
            self.pending, self.pending_version, self.sent_at = action, self.board.version, self.now
            self.publish(self.keys.action(self.name), action)
        self.next_decision = self.now + self.params.think

    def _color(self, board: st.TaskBoard, s: int) -> str:
        right = board.pattern[s - 1]
        if self.rng.random() < self.params.error:
            return self.rng.choice([c for c in A.COLORS if c != right])
        return right

    def choose(self, board: st.TaskBoard) -> A.TeamAction | None:
        """The persona's next action on the board it last saw (possibly stale: the planner judges)."""
        S = st.SubtaskState
        p = self.params
        mine = [s for s in range(1, board.size + 1) if board.state(s) is S.ASSIGNED_HUMAN and not board.activity_on(s)]
        for s in mine:
            if self.rng.random() < p.follow:
                a = A.make_action("H4", s, color=self._color(board, s))
                if st.check(board, a).feasible:
                    return a
            else:
                return A.make_action("H6", s)
        free = [s for s in range(1, board.size + 1) if board.state(s) is S.INITIAL and not board.activity_on(s)]
        if not free:
            # nothing left to place: re-check the work against the pattern sheet and take back a wrong block
            wrong = [s for s in range(1, board.size + 1) if board.state(s) is S.MISPLACED and not board.activity_on(s)]
            return A.make_action("H3", self.rng.choice(wrong)) if wrong else None
        given = sum(1 for s in board.states if s in (S.ASSIGNED_ROBOT_CORRECT, S.ASSIGNED_ROBOT_INCORRECT))
        if given < p.max_assigned_to_robot and self.rng.random() < p.lead:
            s = self.rng.choice(free)
            return A.make_action("H2", s, color=self._color(board, s))
        placeable = [s for s in free if st.check(board, A.make_action("H1", s, color=board.pattern[s - 1])).feasible]
        if not placeable:
            return None
        s = self.rng.choice(placeable)
        return A.make_action("H1", s, color=self._color(board, s))
