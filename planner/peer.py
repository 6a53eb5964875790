"""The planner peer: the only writer of the task board. It validates every
incoming action with the Fig. 6 transition table (an infeasible or malformed one
is rejected with a reason and changes nothing), publishes the board after every
change, and sends the robot member its next command."""
from __future__ import annotations

import random
from collections import Counter

import msgspec

from protocols import actions as A
from protocols import subtask as st
from protocols.messages import AckFinish, AckStart, Command, Envelope, SessionEnd, Tick
from protocols.peer import Peer

from .baseline import next_robot_action


def random_pattern(rng: random.Random, workspaces: int = 4, spots: int = 5) -> tuple[str, ...]:
    """A pattern with the same number of blocks of each color (five each for 4x5, as in the paper)."""
    n = workspaces * spots
    colors = [A.COLORS[i % len(A.COLORS)] for i in range(n)]
    rng.shuffle(colors)
    return tuple(colors)


class PlannerSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    human: str = "human"
    robot: str = "robot"
    pattern: tuple[A.Color, ...] | None = None  # default: random from the seed, five of each color
    workspaces: int = 4
    spots: int = 5


class PlannerPeer(Peer):
    kind = "planner"
    settings_type = PlannerSettings

    def setup(self) -> None:
        p = self.params
        rng = random.Random(f"{self.settings.seed}:pattern")
        pattern = p.pattern or random_pattern(rng, p.workspaces, p.spots)
        self.board = st.TaskBoard.new(pattern, p.workspaces, p.spots)
        self.roles = {p.human: "human", p.robot: "robot"}
        self.members = {"human": p.human, "robot": p.robot}
        self.robot_alive = True
        self.human_started = False  # Remark of IV.D: the robot waits for the human's first own task
        self.counts: Counter[str] = Counter()
        self.rejected = 0
        self.misplaced = 0
        self.ended = False
        for member in self.roles:
            self.subscribe(self.keys.action(member), self.on_action)
        self.watch_members()

    # --- incoming -------------------------------------------------------------------------
    def on_action(self, env: Envelope) -> None:
        role = self.roles.get(env.sender)
        body = env.body
        if role is None:
            return self.reject(env, f"{env.sender!r} is not a member of this team")
        if isinstance(body, AckFinish | AckStart):
            return self._on_ack(env, role)
        if not isinstance(body, A.ACTION_TYPES):
            return self.reject(env, f"a {env.kind} is not an action; expected a Table II action or an acknowledgement")
        if body.actor != role:
            return self.reject(env, f"{env.sender} is the {role} and cannot take the {body.actor}'s action {body.code.value}")
        if body.code is A.ActionCode.H2 and not self.robot_alive:
            return self.reject(env, "the robot has left the team; assign nothing to it")
        self._apply(body, env)

    def _apply(self, action: A.TeamAction, env: Envelope | None = None) -> bool:
        verdict = st.check(self.board, action)
        if not verdict.feasible:
            if env is not None:
                self.rejected += 1
                self.reject(env, verdict.reason)
            else:
                self.log.warning("own action %s infeasible: %s", action.code.value, verdict.reason)
            return False
        self.board = st.start(self.board, action, self.now)
        self.counts[action.code.value] += 1
        if action.code in (A.ActionCode.H1, A.ActionCode.H4):
            self.human_started = True
        self._publish_board()
        return True

    def _on_ack(self, env: Envelope, role: str) -> None:
        body = env.body
        if isinstance(body, AckStart):
            return
        activity = self.board.activity_of(role)
        if activity is None or activity.subtask != body.subtask:
            return self.reject(env, f"the {role} has no action in progress on subtask {body.subtask}")
        if not body.ok:
            self.log.info("%s could not finish %s: %s", role, activity.code.value, body.detail)
            self.board = st.abort(self.board, role)
        else:
            before = self.board.state(activity.subtask)
            self.board = st.finish(self.board, role)
            if self.board.state(activity.subtask) is st.SubtaskState.MISPLACED and before is not st.SubtaskState.MISPLACED:
                self.misplaced += 1
        self._publish_board()

    def on_member(self, member: str, alive: bool) -> None:
        if member == self.members["robot"] and not alive and self.robot_alive:
            self.robot_alive = False
            self.log.warning("the robot %s is gone; its work in progress and its assignments return to the board", member)
            self.board = st.release(self.board, "robot")
            self._publish_board()

    # --- deciding ------------------------------------------------------------------------------
    def on_tick(self, tick: Tick) -> None:
        if self.ended:
            return
        if self.board.done:
            self.ended = True
            self.publish(self.keys.session, SessionEnd(reason="every subtask placed correctly", figures=self.figures()))
            return
        if tick.tick == 0:
            self._publish_board()
        if self.robot_alive and self.human_started and self.board.activity_of("robot") is None:
            action = next_robot_action(self.board)
            if action is not None and self._apply(action):
                self.publish(self.keys.command(self.members["robot"]), Command(member=self.members["robot"], action=action))

    def figures(self) -> dict[str, float]:
        c = self.counts
        return {
            "makespan": self.now,
            "placed_by_human": float(c["H1"] + c["H4"]),
            "placed_by_robot": float(c["R1"] + c["R4"]),
            "assigned_to_robot": float(c["H2"]),
            "assigned_to_human": float(c["R2"]),
            "misplaced": float(self.misplaced),
            "returned_by_robot": float(c["R3"]),
            "rejected_actions": float(self.rejected),
        }

    def _publish_board(self) -> None:
        self.publish(self.keys.board, self.board)
