"""The planner peer: the robot's mind and the only writer of the task board.

It validates every incoming action with the Fig. 6 transition table of 000 (an
infeasible or malformed one is rejected with a reason and changes nothing), runs
000 Algorithm 1 (``loop.KittingLoop``), publishes board, belief and schedule after
every change, and sends the robot member its next command. Restarted, it rebuilds
its state from the team's recording (``recovery.rebuild``). It knows no world: the
durations come in its ``timing`` parameter (the launcher fills it from the lab)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import msgspec

from protocols import actions as A
from protocols import subtask as st
from protocols.events import SkillDone, SkillEnd, ZoneViolation
from protocols.kitting import KittingTiming
from protocols.messages import (AckFinish, AckStart, Belief, Command, EmergencyStop, Envelope, Schedule, ScheduledSubtask, SessionEnd,
                                Tick)
from protocols.patterns import make_pattern
from protocols.patterns import pattern as study_pattern
from protocols.peer import Peer

from .belief import GRID
from .loop import KittingLoop
from .physical import SpotWatch
from .planner import PlannerParams
from .recovery import rebuild


BODY_WAIT_S = 120.0  # simulated s a restarted robot waits for the world to end its dead member's last skill


class PlannerSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    human: str = "human"
    robot: str = "robot"
    pattern: tuple[A.Color, ...] | None = None  # default: the scenario's pattern (A-D), else random from the seed
    # the scenario's durations: nominal by default; the launcher fills them from the lab's motions
    timing: KittingTiming = msgspec.field(default_factory=KittingTiming)
    lockstep_nodes: int = 300  # branch-and-bound nodes per MILP in lockstep (a deterministic budget)


class PlannerPeer(Peer):
    kind = "planner"
    settings_type = PlannerSettings

    def setup(self) -> None:
        p = self.params
        scenario_pattern = self.settings.scenario.get("pattern")
        pattern = p.pattern or (study_pattern(scenario_pattern) if scenario_pattern else
                                make_pattern("random", 0, seed=self.settings.seed)).colors
        self.loop = KittingLoop(tuple(pattern), self._planner_params())
        self.roles = {p.human: "human", p.robot: "robot"}
        self.ended = False
        self._belief_sent = None
        self._replayed: set[tuple[str, int]] = set()
        self.zone_violations = 0
        for member in self.roles:  # first: what comes during recovery waits in the inbox
            self.subscribe(self.keys.action(member), self.on_action)
        self.subscribe(self.keys.world_event, self.on_world)
        self.subscribe(self.keys.world_state, self.on_world)
        self.spots = SpotWatch()  # what physics has on each spot: the word that counts
        self.subscribe(self.keys.estop, self.on_estop)
        self.estopped = False
        self._world = False  # world events heard: the bodies are simulated (or driven) by a world
        self._robot_back = False  # the robot's member is up again, waiting for its body to be idle
        self._body_busy_since: float | None = None  # when the robot died with its body still at a skill
        self.watch_members()
        if self.settings.restarted and self.settings.recording and Path(self.settings.recording).exists():
            self._recover()

    def _planner_params(self) -> PlannerParams:
        params = dataclasses.replace(PlannerParams(), timing=self.params.timing)
        # lockstep runs must not depend on the machine's speed: bound the MILPs by work, not seconds
        return params.with_work_limit(self.params.lockstep_nodes) if self.settings.lockstep else params

    def _recover(self) -> None:
        p = self.params
        r = rebuild(self.loop, self.settings.recording, self.keys, self.name, p.human, p.robot)
        self._seq = r.next_seq
        self._replayed = r.seen
        self.now = r.last_time
        self.log.info("recovered from %s: %d events replayed, board %s the last one published",
                      self.settings.recording, r.replayed, "matches" if r.matches else "DIFFERS from")
        if r.last_board is not None:  # keep version numbers rising for listeners
            self.loop.board = msgspec.structs.replace(self.loop.board, version=r.last_board.version + 1)

    # --- incoming ------------------------------------------------------------------------------
    def on_action(self, env: Envelope) -> None:
        if (env.sender, env.seq) in self._replayed:
            return  # already applied from the recording
        role = self.roles.get(env.sender)
        body = env.body
        if role is None:
            return self.reject(env, f"{env.sender!r} is not a member of this team")
        if isinstance(body, AckStart):
            return
        if isinstance(body, AckFinish):
            ok = self.spots.settle(self.loop.board.activity_of(role), body.ok, env.sender, env.time)
            if ok != body.ok:  # the world is the authority on what physically happened
                self.log.warning("%s reported %s on %s %s, the world says otherwise: going by the world", env.sender,
                                 body.subtask, "done" if body.ok else "failed", "failed" if body.ok else "done")
            problem = self.loop.finished(role, body.subtask, ok)
            if problem:
                return self.reject(env, problem)
            self._publish_state()
            if not self.loop.robot_available:
                self._publish_human_schedule()  # the plan of a one-member team, after every change
            return None
        if not isinstance(body, A.ACTION_TYPES):
            return self.reject(env, f"a {env.kind} is not an action; expected a Table II action or an acknowledgement")
        if role != "human" or body.actor != "human":
            return self.reject(env, f"{env.sender} is the {role} and cannot take the {body.actor}'s action "
                                    f"{body.code.value}" if body.actor != role else
                               "the robot's actions are decided by the planner; send acknowledgements only")
        verdict = self.loop.human_action(body, env.time)  # the human started when they said so
        if not verdict.feasible:
            return self.reject(env, verdict.reason)
        self._publish_state()

    def on_world(self, env: Envelope) -> None:
        self._world = True
        self.spots.hear(env.body)
        if isinstance(env.body, SkillEnd) and env.body.member == self.params.robot and \
                self._body_busy_since is not None:
            self._body_busy_since = None  # the dead member's last skill is over: the body is idle
            running = self.loop.board.activity_of("robot")
            if running is not None:  # how it ended, by the world's word (Fig. 6)
                ok = self.spots.settle(running, isinstance(env.body, SkillDone), self.params.robot, env.time)
                if (problem := self.loop.finished("robot", running.subtask, ok)) is not None:
                    self.log.warning("the world ended the dead robot's last skill, but: %s", problem)
                self._publish_state()
                if not self.loop.robot_available:
                    self._publish_human_schedule()
            self._take_robot_back()
        if isinstance(env.body, ZoneViolation):
            self.zone_violations += 1
            v = env.body
            self.log.error("zone violation reported by the world: %s %.3f m inside %s %s", v.member, v.depth, v.zone,
                           v.part or v.other)

    def on_estop(self, env: Envelope) -> None:
        """Engaged: nothing is dispatched, the robot's running action is paused in the world (it stays on the board
        as the robot's, paused). Released: replan from the board as physics left it."""
        if not isinstance(env.body, EmergencyStop) or env.body.engaged == self.estopped:
            return
        self.estopped = env.body.engaged
        running = self.loop.board.activity_of("robot")
        if self.estopped:
            self.log.warning("emergency stop engaged by %s: dispatching nothing%s", env.sender,
                             f"; the robot's {running.code.value} on {running.subtask} is paused" if running else "")
        else:
            self.log.warning("emergency stop released by %s: replanning", env.sender)
            self.loop.needs_plan = True

    def on_member(self, member: str, alive: bool) -> None:
        if self.roles.get(member) != "robot":
            return
        if not alive and self.loop.robot_available:
            self.log.warning("the robot %s is gone; its work and assignments return to the board", member)
            running = self.loop.board.activity_of("robot")
            if self.spots.happened(running):  # its body finished it before it died: the world's word (Fig. 6)
                self.loop.finished("robot", running.subtask, True)
            # with a world, the body may still be at the skill the member asked for: that action stays the
            # robot's until the world says how it ended, and the robot is given work again only then (or once
            # BODY_WAIT_S passed without a word)
            busy = running is not None and self._world and not self.spots.happened(running)
            self._body_busy_since = self.now if busy else None
            self.loop.robot_gone(body_busy=busy)
            self._publish_state()
            self._publish_human_schedule()
        elif alive and not self.loop.robot_available:
            self._robot_back = True
            self._take_robot_back()

    def _take_robot_back(self) -> None:
        """A restarted robot member is given work again once its body is idle (the world ended its last skill)."""
        if not self._robot_back or self.loop.robot_available:
            return
        since = self._body_busy_since
        if since is not None and self.now - since < BODY_WAIT_S:
            return
        self._robot_back, self._body_busy_since = False, None
        self.log.warning("the robot %s is back: Algorithm 1 plans with it again", self.params.robot)
        self.loop.robot_back()
        self._publish_state()

    # --- deciding --------------------------------------------------------------------------------
    def on_tick(self, tick: Tick) -> None:
        if self.ended:
            return
        if self.loop.board.done:
            self.ended = True
            names = {"human": self.params.human, "robot": self.params.robot}
            self.publish(self.keys.session, SessionEnd(reason="every subtask placed correctly",
                                                       figures=self.loop.figures(self.now),
                                                       details={**self.loop.outcome(self.now, names),
                                                                "zone_violations": self.zone_violations,
                                                                "world_disagreements": self.spots.disagreements}))
            return
        if tick.tick == 0 or self.settings.restarted and self._belief_sent is None:
            self._publish_state()
        self._take_robot_back()  # a body that never said its last skill ended is taken as idle after BODY_WAIT_S
        if self.estopped:
            return
        planned = self.loop.plan
        actions = self.loop.decide(self.now)
        if self.loop.plan is not planned:
            self._publish_schedule()
        robot = self.params.robot
        for action in actions:
            self.publish(self.keys.command(robot), Command(member=robot, action=action))
        if actions:
            self._publish_state()

    # --- publishing --------------------------------------------------------------------------------
    def _publish_state(self) -> None:
        self.publish(self.keys.board, self.loop.board)
        b = self.loop.belief
        belief = Belief(grid=tuple(float(g) for g in GRID), following=tuple(float(x) for x in b.follow),
                        error=tuple(float(x) for x in b.error), mean_following=min(1.0, max(0.0, b.p_follow)),
                        mean_error=min(1.0, max(0.0, b.p_error)))
        if belief != self._belief_sent:
            self.publish(self.keys.belief, belief)
            self._belief_sent = belief

    def _publish_human_schedule(self) -> None:
        """Without the robot the schedule is the human's alone: what is left, one after another in spot order, at
        the nominal durations (the replan of a one-member team; Algorithm 1 plans only while the robot is up)."""
        board, timing, t = self.loop.board, self.params.timing, self.now
        entries = []
        for s in range(1, board.size + 1):
            if board.state(s) is st.SubtaskState.PLACED_CORRECT or board.activity_on(s):
                continue
            d = timing.human_duration(board.pattern[s - 1])
            entries.append(ScheduledSubtask(subtask=s, member=self.params.human, start=t, finish=t + d,
                                            label=f"H1 {board.label(s)}"))
            t += d
        self.publish(self.keys.schedule, Schedule(entries=tuple(entries), makespan=t, proven_optimal=True, solve_ms=0.0,
                                                  method="the human alone, in spot order (the robot is gone)"))

    def _publish_schedule(self) -> None:
        result = self.loop.plan
        if result is None or result.schedule is None:
            return
        names = {"human": self.params.human, "robot": self.params.robot}
        board = self.loop.board
        entries = tuple(
            ScheduledSubtask(subtask=e.subtask, member=names[e.member], start=self.now + e.start,
                             finish=self.now + e.finish, label=f"{e.kind} {board.label(e.subtask)}")
            for e in sorted(result.schedule.entries, key=lambda e: (e.start, e.member)))
        self.publish(self.keys.schedule, Schedule(
            entries=entries, makespan=self.now + result.makespan, proven_optimal=result.proven_optimal,
            solve_ms=result.timings.get("total_s", 0.0) * 1000.0, method=result.schedule.method))
