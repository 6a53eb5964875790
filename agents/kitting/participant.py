"""The human member as a simulated participant. A persona (agents.kitting.persona) decides
over H1-H6 from the board it last saw, with its own following preference, the
memory of the pattern the study gives (the partially known sheet: two colors on
some spots, recall imperfect there), fatigue and late performance drops; it takes
the time the walk takes and reports when a block is placed. A real tablet speaks
the same keys in its place."""
from __future__ import annotations

import random
from typing import Any


from protocols.patterns import Pattern, pattern
from protocols import actions as A
from protocols import subtask as st
from protocols.messages import AckFinish, Envelope, Rejection, Tick
from protocols.peer import Peer

from ..body import BodySettings, SkillClient
from .persona import KittingPersona, kitting_persona

S = st.SubtaskState


class ParticipantSettings(BodySettings, frozen=True, forbid_unknown_fields=True):
    persona: str = "collaborative-follow"  # a preset of the ``personas`` file
    overrides: dict[str, Any] = {}  # persona fields to change, e.g. {"follow": 0.3}
    personas: str = ""  # the presets file (the launcher gives deploy/personas.toml unless the team file names one)
    pattern: str | None = None  # default: the scenario's pattern
    think: float = 1.0  # s between decisions
    max_assigned_to_robot: int = 2  # outstanding H2 assignments before taking spots oneself
    verdict_timeout: float = 30.0  # s without an answer to an action before deciding again
    robot: str = "fetch"  # the robot member: once its liveliness token is gone I neither wait for it nor assign to it


class SimulatedHuman(Peer):
    kind = "human"
    settings_type = ParticipantSettings
    robot_up = True  # the robot's liveliness token is up (on_member)

    def setup(self) -> None:
        p = self.params
        if not p.personas:
            raise ValueError("no presets file: give params.personas (the launcher fills in deploy/personas.toml)")
        self.persona: KittingPersona = kitting_persona(p.persona, p.overrides, p.personas)
        self.sheet: Pattern = pattern(p.pattern or self.settings.scenario.get("pattern", "A"))
        self.rng = random.Random(f"{self.settings.seed}:{self.name}")
        self.board: st.TaskBoard | None = None
        self.pending: A.TeamAction | None = None  # sent, verdict not seen yet
        self.pending_version = -1
        self.sent_at = 0.0
        self.working: st.Activity | None = None  # the physical action the board says I am doing
        self.finished: st.Activity | None = None  # the last one I reported done
        self.done_at: float | None = None  # nominal body: when the current action ends
        self.next_decision = 0.0
        self.left: dict[int, bool] = {}  # partially known spot -> left for the robot (leaves_to_robot)
        self.body = SkillClient(self, self._report_done)
        self.watch_members()  # the robot gone: do it all myself; a world gone: the skill in progress goes with it
        self.subscribe(self.keys.board, self.on_board)
        self.subscribe(self.keys.command(self.name), self.on_command)
        if self.params.body == "world":
            self.subscribe(self.keys.world_event, self.on_world)
        self.log.info("persona %s on pattern %s", self.persona.name, self.sheet.name)

    # --- what I hear ----------------------------------------------------------------------------
    def on_board(self, env: Envelope) -> None:
        board = env.body
        if not isinstance(board, st.TaskBoard) or (self.board and board.version < self.board.version):
            return
        self.board = board
        mine = board.activity_of("human")
        if mine is not None and mine != self.working and mine != self.finished:
            # the board is the truth: the planner accepted this as my action, so I am doing it
            self.working = mine
            self._start_body(mine)
        if self.pending is not None and board.version > self.pending_version:
            if not self.pending.physical or (mine is not None and mine.subtask == self.pending.subtask):
                self.pending = None  # applied (a rejection comes on the command key otherwise)

    def _start_body(self, work: st.Activity) -> None:
        """Move: the world's avatar walks and carries (skill/<me>), or the nominal time passes."""
        if self.params.body == "nominal":
            t = self.params.timing
            took = t.human_handling_s if work.code is A.ActionCode.H3 else t.human_duration(work.color)
            self.done_at = work.started + took
            return
        self.done_at = None
        skill = "remove" if work.code is A.ActionCode.H3 else "place"
        why = self.body.start(skill, subtask=work.subtask, color=work.color)
        if why:
            self._report_done(False, why)

    def on_member(self, member: str, alive: bool) -> None:
        if member == self.params.robot:
            self.robot_up = alive  # (a person sees the robot stand still and does the rest alone)
        self.body.member(member, alive)

    def on_world(self, env: Envelope) -> None:
        if self.working is not None:
            self.body.hear(env.body)

    def _report_done(self, ok: bool, detail: str) -> None:
        self.publish(self.keys.action(self.name), AckFinish(member=self.name, subtask=self.working.subtask,
                                                            ok=ok, detail=detail))
        self.working, self.finished, self.done_at = None, self.working, None
        self.next_decision = self.now + self.params.think

    def on_command(self, env: Envelope) -> None:
        if isinstance(env.body, Rejection):
            self.log.info("my %s was rejected: %s", env.body.of_kind, env.body.reason)
            self.pending = None
            self.next_decision = self.now + self.params.think

    # --- what I do ------------------------------------------------------------------------------
    def on_tick(self, tick: Tick) -> None:
        self.body.tick()
        if self.working is not None and self.done_at is not None and self.now >= self.done_at:
            self._report_done(True, "")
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

    def recalled_color(self, board: st.TaskBoard, s: int) -> str:
        """The color I believe spot ``s`` needs: the sheet's only color, or my recall of two."""
        right = board.pattern[s - 1]
        placed_share = board.count(S.PLACED_CORRECT) / board.size
        if s in self.sheet.decoys:
            return right if self.rng.random() < self.persona.recall_now(placed_share) else self.sheet.decoys[s]
        if self.rng.random() < self.persona.slip:
            return self.rng.choice([c for c in A.COLORS if c != right])
        return right

    def assigned_color(self, board: st.TaskBoard, s: int) -> str:
        """The color the robot's assignment names (the tablet shows it), unless I slip."""
        told = board.assigned_colors[s - 1] or self.recalled_color(board, s)
        if self.rng.random() < self.persona.slip:
            return self.rng.choice([c for c in A.COLORS if c != told])
        return told

    def leaves_to_robot(self, s: int) -> bool:
        """Do I leave spot ``s`` for the robot to tell me (or do)? Decided once per partially known spot, with
        chance ``defer_unsure`` (V.A.5: with more unknown spots people relied on the robot): such a spot I do
        not take or hand over myself, and I do it when the robot assigns it to me."""
        if s not in self.sheet.decoys or not self.robot_up:
            return False
        if s not in self.left:
            self.left[s] = self.rng.random() < self.persona.defer_unsure
        return self.left[s]

    def choose(self, board: st.TaskBoard) -> A.TeamAction | None:
        """The persona's next action on the board it last saw (possibly stale: the planner judges)."""
        minutes = self.now / 60.0
        p = self.persona
        mine = [s for s in range(1, board.size + 1) if board.state(s) is S.ASSIGNED_HUMAN and not board.activity_on(s)]
        for s in mine:
            # a spot I left for the robot to tell me (V.A.5) I do when it does; any other as I follow
            if self.leaves_to_robot(s) or self.rng.random() < p.following(minutes):
                a = A.make_action("H4", s, color=self.assigned_color(board, s))
                if st.check(board, a).feasible:
                    return a
            else:
                return A.make_action("H6", s)
        free = [s for s in range(1, board.size + 1) if board.state(s) is S.INITIAL and not board.activity_on(s)]
        if not free:
            # nothing left to place: re-check the work against the sheet and take back a wrong block
            wrong = [s for s in range(1, board.size + 1) if board.state(s) is S.MISPLACED and not board.activity_on(s)]
            return A.make_action("H3", self.rng.choice(wrong)) if wrong else None
        unsure = sum(1 for s in free if self.leaves_to_robot(s)) / len(free)
        wait = p.waiting(minutes) + unsure * (1.0 - p.waiting(minutes))
        started = board.count(S.PLACED_CORRECT) + board.count(S.MISPLACED) > 0
        if self.robot_up and started and self.rng.random() < wait:
            return None  # wait for the robot to say what to do (after a first own task: Remark of IV.D);
            # the more of the open spots I am unsure of, the likelier (V.A.5: Pattern B relied on the robot)
        given = sum(1 for s in board.states if s in (S.ASSIGNED_ROBOT_CORRECT, S.ASSIGNED_ROBOT_INCORRECT))
        if self.robot_up and given < self.params.max_assigned_to_robot and self.rng.random() < p.assign:
            candidates = [s for s in free if not self.leaves_to_robot(s)]  # I cannot name a color I left
            if not candidates:
                return None
            s = self.rng.choice(candidates)
            return A.make_action("H2", s, color=self.recalled_color(board, s))
        placeable = [s for s in free if st.check(board, A.make_action("H1", s, color=board.pattern[s - 1])).feasible]
        if board.count(S.PLACED_CORRECT) + board.count(S.MISPLACED) > 0:  # (the first task is mine: IV.D)
            placeable = [s for s in placeable if not self.leaves_to_robot(s)]  # V.A.5: Pattern B relied on it
        if not placeable:
            return None
        s = self.rng.choice(placeable)
        return A.make_action("H1", s, color=self.recalled_color(board, s))
