"""000 Algorithm 1 around the protocol's task board.

    monitor the human's actions, detect errors, update the board   (lines 3-5)  human_action / finished
    update the belief                                              (line 6)     _observe
    if a new schedule is needed: allocate, build tau_new, schedule (lines 7-11) decide -> planner.plan
    the robot's next action                                        (lines 12-13)

A new schedule is needed when the board changed (an action accepted or finished, a member
gone) or when the robot is idle and the time the last schedule gave for its next subtask
has come. The robot starts only once the human has taken a task for themself (Remark of
IV.D). Pure code: the planner peer feeds it messages, a test feeds it scripts."""
from __future__ import annotations

import time
from collections import Counter

from protocols import actions as A
from protocols import subtask as st

from .belief import BeliefState, ErrorObs, FollowObs
from .planner import Busy, BoardState, PlannerParams, PlanResult, RobotAction, plan
from protocols.kitting import FIX, HUMAN, PLACE, ROBOT

C = A.ActionCode
PLACING = (C.H1, C.H4, C.R1, C.R4)


class KittingLoop:
    def __init__(self, pattern: tuple[str, ...], params: PlannerParams | None = None) -> None:
        self.params = params or PlannerParams()
        self.board = st.TaskBoard.new(pattern)
        self.belief = BeliefState.initial(self.params.belief)
        self.plan: PlanResult | None = None
        self.plan_time = 0.0
        self.wake_at: float | None = None  # the robot's next subtask is due then (last plan said wait)
        self.needs_plan = True
        self.human_started = False
        self.robot_available = True
        self.counts: Counter[str] = Counter()
        self.rejected = 0
        self.misplaced = 0
        self.decision_ms: list[float] = []
        self.methods: Counter[str] = Counter()  # what produced each schedule (scheduling.METHOD_*), and if proven
        self.infeasible_plans = 0  # planned robot actions the transition table refused (should stay 0)
        self.placements: list[tuple[str, int, str | None, bool]] = []  # (role, subtask, color, right)
        self.misplacements: list[dict] = []  # every wrong block, and who took it away how
        self.assignments: list[tuple[str, str | None]] = []  # (assigning role, color): H2 and R2, for Fig. 13

    # --- lines 3-5: monitor, detect errors, update the board ---------------------------------
    def human_action(self, action: A.TeamAction, now: float) -> st.Verdict:
        """Validate and apply one human action; an infeasible one changes nothing."""
        if action.actor != "human":
            return st.Verdict(False, f"{action.code.value} is a robot action")
        if action.code is C.H2 and not self.robot_available:
            return self._refuse("the robot has left the team; assign nothing to it")
        verdict = st.check(self.board, action)
        if not verdict.feasible:
            return self._refuse(verdict.reason)
        self.board = st.start(self.board, action, now)
        self.counts[action.code.value] += 1
        if action.code is C.H2:
            self.assignments.append(("human", action.color))
        if action.code in (C.H1, C.H4):
            self.human_started = True
        if action.code is C.H2:  # F1; a wrong color is an error (M1), a right one a correct own action (M2)
            right = action.color == self.board.pattern[action.subtask - 1]
            self._observe(FollowObs.ASSIGN_TO_ROBOT, ErrorObs.CORRECT if right else ErrorObs.ERROR)
        elif action.code is C.H4:
            self._observe(FollowObs.PERFORM_ROBOT_ASSIGNMENT, None)
        elif action.code is C.H6:
            self._observe(FollowObs.REFRAIN_ROBOT_ASSIGNMENT, None)
        self.needs_plan = True
        return verdict

    def _refuse(self, reason: str) -> st.Verdict:
        self.rejected += 1
        return st.Verdict(False, reason)

    def finished(self, role: str, subtask: int, ok: bool = True) -> str | None:
        """A member reports its physical action done (or failed). Returns an error text if it had none."""
        activity = self.board.activity_of(role)
        if activity is None or activity.subtask != subtask:
            return f"the {role} has no action in progress on subtask {subtask}"
        if not ok:
            self.board = st.abort(self.board, role)
        else:
            try:
                self.board = st.finish(self.board, role)
            except ValueError as e:  # Fig. 6 has no such move any more: nothing happened on the board
                self.board = st.abort(self.board, role)
                return str(e)
            wrong = self.board.state(subtask) is st.SubtaskState.MISPLACED
            if activity.code in PLACING:
                self.placements.append((role, subtask, activity.color, not wrong))
                if wrong:
                    self.misplaced += 1
                    self.misplacements.append({"spot": self.board.label(subtask), "subtask": subtask,
                                               "color": activity.color, "placed_by": role, "fixed_by": None})
            elif activity.code in (C.H3, C.R3):
                open_ = next((m for m in reversed(self.misplacements)
                              if m["subtask"] == subtask and m["fixed_by"] is None), None)
                if open_ is not None:
                    open_["fixed_by"] = role
                    open_["how"] = ("returned by the robot on the conveyor (R3)" if activity.code is C.R3
                                    else "taken back by the human (H3)")
            # 000 Appendix C after eq. 26: M1 and M2 count for alpha_e only "if they are not assigned to the
            # human by the robot": a block the human chose (H1) does, one the robot assigned (H4) does not,
            # right or wrong (a wrong one is still returned, R3, and counted in the figures)
            if activity.code is C.H1:
                self._observe(None, ErrorObs.ERROR if wrong else ErrorObs.CORRECT)
        self.needs_plan = True
        return None

    def robot_gone(self, body_busy: bool = False) -> None:
        """The robot's member is gone: its assignments go back to the board, and its action in progress too
        unless ``body_busy`` (its body goes on with it in the world, which says how it ended: ``finished``)."""
        self.robot_available = False
        self.board = st.release(self.board, "robot", keep_activity=body_busy)
        self.needs_plan = True

    def robot_back(self) -> None:
        """The robot's member is up again (restarted) and its body idle: Algorithm 1 plans with it again."""
        self.robot_available = True
        self.needs_plan = True

    # --- line 6: the belief ------------------------------------------------------------------
    def _observe(self, follow: FollowObs | None, error: ErrorObs | None) -> None:
        self.belief = self.belief.observe(follow, error, self.params.belief)

    # --- lines 7-13: plan when needed, act -----------------------------------------------------
    def apply_robot(self, action: A.TeamAction, now: float) -> bool:
        """Apply one of the robot's own actions (decided here, or replayed from a recording)."""
        if not st.check(self.board, action).feasible:
            return False
        self.board = st.start(self.board, action, now)
        self.counts[action.code.value] += 1
        if action.code is C.R2:
            self.assignments.append(("robot", action.color))
        return True

    def decide(self, now: float) -> list[A.TeamAction]:
        """The robot's actions for now (zero-time rejections and cancellations first), already applied."""
        if self.board.done or not self.robot_available or not self.human_started:
            return []
        robot_idle = self.board.activity_of("robot") is None
        due = robot_idle and self.wake_at is not None and now >= self.wake_at
        if not (self.needs_plan or due):
            return []
        t0 = time.perf_counter()
        self.plan = plan(self._board_state(now), self.belief, self.params, self.plan)
        self.decision_ms.append((time.perf_counter() - t0) * 1000.0)
        if self.plan.schedule is not None:
            sched = self.plan.schedule
            self.methods[f"{sched.method}, {'proven optimal' if sched.proven_optimal else 'not proven'}"] += 1
        self.plan_time, self.needs_plan, self.wake_at = now, False, None
        done: list[A.TeamAction] = []
        for ra in self.plan.zero_time_actions + (self.plan.action,):
            if ra.code == "wait":
                mine = [e.start for e in (self.plan.schedule.entries if self.plan.schedule else ())
                        if e.member == ROBOT and e.start > 1e-6]
                if robot_idle and mine:
                    self.wake_at = now + max(min(mine), 1e-3)
                continue
            action = self._to_protocol(ra)
            if action.physical and self.board.activity_of("robot") is not None:
                continue
            if action in done:
                continue
            if self.apply_robot(action, now):
                done.append(action)
            else:  # the model and the board disagree: count it, and wait for the next event
                self.infeasible_plans += 1
        if done:
            self.needs_plan = True  # the board moved: the next step plans from it
        return done

    def _to_protocol(self, ra: RobotAction) -> A.TeamAction:
        color = self.board.pattern[ra.subtask - 1]
        return A.make_action(ra.code, ra.subtask, **({"color": color} if ra.code in ("R1", "R2", "R4") else {}))

    def _board_state(self, now: float) -> BoardState:
        timing = self.params.timing
        busy: dict[str, Busy] = {}
        for a in self.board.busy:
            member = HUMAN if a.member == "human" else ROBOT
            if a.code in PLACING:
                nominal = timing.duration(member, self.board.pattern[a.subtask - 1])
                busy[member] = Busy(a.subtask, PLACE, max(0.0, nominal - (now - a.started)))
            elif self.board.state(a.subtask) is st.SubtaskState.MISPLACED:
                busy[member] = Busy(a.subtask, FIX, max(0.0, timing.fix_s - (now - a.started)))
        states = {i: self.board.state(i) for i in range(1, self.board.size + 1)}
        return BoardState(self.board.pattern, states, busy)

    # --- figures -------------------------------------------------------------------------------
    def outcome(self, now: float, names: dict[str, str]) -> dict:
        """The session's outcome by member name (the keys of a kitting summary)."""
        c = self.counts
        placed_by = {names[r]: sum(1 for p in self.placements if p[0] == r and p[3]) for r in ("human", "robot")}
        by_color: dict[str, dict[str, int]] = {names[r]: {} for r in ("human", "robot")}
        assigned_color: dict[str, dict[str, int]] = {names[r]: {} for r in ("human", "robot")}
        for role, _, color, right in self.placements:
            if right:
                by_color[names[role]][color] = by_color[names[role]].get(color, 0) + 1
        for role, color in self.assignments:
            assigned_color[names[role]][color] = assigned_color[names[role]].get(color, 0) + 1
        return {
            "makespan": now,
            "all_placed_correctly": self.board.done,
            "placed_by": placed_by,
            "assigned_by": {names["human"]: c["H2"], names["robot"]: c["R2"]},
            "placed_by_color": by_color,
            "assigned_by_color": assigned_color,  # by the member who assigned
            "misplaced": [{**m, "placed_by": names[m["placed_by"]],
                           "fixed_by": names.get(m["fixed_by"]) if m["fixed_by"] else None}
                          for m in self.misplacements],
            "belief": {"alpha_f": round(self.belief.p_follow, 4), "alpha_e": round(self.belief.p_error, 4)},
            "schedule_methods": dict(self.methods),  # how many schedules each method produced
        }

    def figures(self, now: float) -> dict[str, float]:
        c = self.counts
        ms = sorted(self.decision_ms)
        return {
            "makespan": now,
            "placed_by_human": float(c["H1"] + c["H4"]),
            "placed_by_robot": float(c["R1"] + c["R4"]),
            "assigned_to_robot": float(c["H2"]),
            "assigned_to_human": float(c["R2"]),
            "rejected_by_human": float(c["H6"]),
            "rejected_by_robot": float(c["R6"]),
            "misplaced": float(self.misplaced),
            "returned_by_robot": float(c["R3"]),
            "rejected_actions": float(self.rejected),
            "mean_following": round(self.belief.p_follow, 4),
            "mean_error": round(self.belief.p_error, 4),
            "decisions": float(len(ms)),
            "infeasible_plans": float(self.infeasible_plans),
            "decision_p95_ms": round(ms[min(len(ms) - 1, int(0.95 * len(ms)))], 2) if ms else 0.0,
        }
