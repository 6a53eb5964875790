"""One decision of the kitting robot (000 Algorithm 1 lines 7-12), as a pure function.

    allocation (eqs. 11-14)  ->  tau_new (Fig. 9)  ->  schedule (eqs. 15-23)
        ^------ no schedule: exclude that allocation (constraint 3) and allocate again ------'
    ->  the robot's next action (Table II, R1-R6) or wait

The board is given with plain Python types: the Fig. 6 state of each subtask 1..20 (the values of
protocols/subtask.py's SubtaskState) and which member is busy with which subtask. Nothing here does I/O.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Mapping, Sequence

from .allocation import OpenSubtask, AllocationParams, AllocationResult, solve_allocation
from .belief import BeliefState, BeliefParams, ErrorObs, FollowObs
from protocols.kitting import (
    ASSIGN,
    FIX,
    HUMAN,
    PLACE,
    ROBOT,
    STATE_VALUES,
    SUBTASK_IDS,
    KittingTiming,
    ScheduledTask,
    SubtaskState,
    build_tau_new,
    chain_predecessor,
    make_subtasks,
)
from .scheduling import ScheduleParams, ScheduleResult, solve_schedule

S = SubtaskState


@dataclass(frozen=True)
class Busy:
    """A member executing ``kind`` ("place" or "fix") of ``subtask``; ``remaining_s`` None means nominal."""

    subtask: int
    kind: str = PLACE
    remaining_s: float | None = None


@dataclass(frozen=True)
class BoardState:
    """``pattern[i - 1]``: colour of subtask i; ``states[i]``: its Fig. 6 state; ``busy``: member -> Busy."""

    pattern: tuple[str, ...]
    states: Mapping[int, str]
    busy: Mapping[str, Busy] = field(default_factory=dict)

    def state(self, subtask: int) -> SubtaskState:
        return SubtaskState(str(getattr(self.states[subtask], "value", self.states[subtask])))

    def validate(self) -> None:
        if set(self.states) != set(SUBTASK_IDS):
            raise ValueError("the board needs a state for every subtask 1..20")
        for i, st in self.states.items():
            if str(getattr(st, "value", st)) not in STATE_VALUES:
                raise ValueError(f"subtask {i}: unknown state {st!r}")
        for member, b in self.busy.items():
            if member not in (HUMAN, ROBOT):
                raise ValueError(f"unknown member {member!r}")
            if b.kind not in (PLACE, FIX):
                raise ValueError(f"busy kind must be place or fix, got {b.kind!r}")
            st = self.state(b.subtask)
            if st is S.PLACED_CORRECT:
                raise ValueError(f"{member} is busy with subtask {b.subtask}, which is already placed")
            if b.kind == FIX and st is not S.MISPLACED:
                raise ValueError(f"{member} fixes subtask {b.subtask}, which is not misplaced")


@dataclass(frozen=True)
class PlannerParams:
    timing: KittingTiming = field(default_factory=KittingTiming)
    belief: BeliefParams = field(default_factory=BeliefParams)
    allocation: AllocationParams = field(default_factory=AllocationParams)
    schedule: ScheduleParams = field(default_factory=ScheduleParams)
    max_allocation_attempts: int = 5
    # the robot's time for an assignment (R2) in tau_new: 000 Appendix B assumes zero (the robot tells the human
    # on the tablet while its arm is free); None: the timing's assign_s. With zero, every assignment the schedule
    # starts at once is issued with the robot's next action, like R5 / R6.
    schedule_assign_s: float | None = 0.0

    def with_work_limit(self, nodes: int = 300, safety_s: float = 30.0) -> "PlannerParams":
        """The same planner bounded by branch-and-bound nodes instead of seconds: its answers then do not
        depend on the machine's speed or load (lockstep runs, tests)."""
        from dataclasses import replace
        return replace(self, allocation=replace(self.allocation, time_limit_s=safety_s, node_limit=nodes),
                       schedule=replace(self.schedule, time_limit_s=safety_s, node_limit=nodes))


@dataclass(frozen=True)
class RobotAction:
    """``code`` is one of R1..R6 (Table II) or "wait"; ``subtask`` the subtask it concerns (None for wait)."""

    code: str
    subtask: int | None = None
    reason: str = ""


R1_SELECT = "R1"  # select a task for itself (place a spot)
R2_ASSIGN = "R2"  # assign a task to the human
R3_RETURN = "R3"  # return a wrong block from the shared area
R4_PERFORM = "R4"  # perform a correct task assigned by the human
R5_CANCEL = "R5"  # cancel a task assigned to the human
R6_REJECT = "R6"  # reject a task assigned by the human
WAIT = "wait"


@dataclass(frozen=True)
class PlanResult:
    action: RobotAction  # the robot's next action (Algorithm 1 line 12)
    zero_time_actions: tuple[RobotAction, ...]  # pending R6/R5, then R2s scheduled now (they take no time, Appendix B)
    allocation: dict[int, str]  # subtask -> member, for every remaining subtask (busy ones included)
    allocation_result: AllocationResult | None
    schedule: ScheduleResult | None
    tau_new: tuple[ScheduledTask, ...]
    makespan: float
    proven_optimal: bool  # the schedule is proven optimal for the allocation
    allocation_optimal: bool
    attempts: int  # allocations tried (Algorithm 1 lines 8-11)
    timings: dict[str, float]  # seconds: allocation_s, schedule_s, total_s

    def schedule_table(self) -> dict[tuple[str, int], tuple[str, float, float]]:
        """(kind, subtask) -> (member, start, finish)."""
        if self.schedule is None:
            return {}
        return {(e.kind, e.subtask): (e.member, e.start, e.finish) for e in self.schedule.entries}


def _allocated_by_board(state: SubtaskState) -> str | None:
    if state is S.ASSIGNED_HUMAN:
        return HUMAN
    if state in (S.ASSIGNED_ROBOT_CORRECT, S.ASSIGNED_ROBOT_INCORRECT):
        return ROBOT
    return None


def plan(
    board: BoardState,
    belief: BeliefState,
    params: PlannerParams | None = None,
    previous: PlanResult | None = None,
) -> PlanResult:
    """Algorithm 1 lines 7-12 for the current board and belief. ``previous`` (the last PlanResult) supplies the
    switch-penalty allocation x of eq. 10 and the warm starts."""
    t0 = time.perf_counter()
    params = params or PlannerParams()
    board.validate()
    timing = params.timing
    if params.schedule_assign_s is not None:
        timing = replace(timing, assign_s=float(params.schedule_assign_s))
    subtasks = make_subtasks(board.pattern, timing)
    by_id = {s.id: s for s in subtasks}
    state = {i: board.state(i) for i in SUBTASK_IDS}
    remaining = [i for i in SUBTASK_IDS if state[i] is not S.PLACED_CORRECT]
    misplaced = {i for i in remaining if state[i] is S.MISPLACED}

    busy_place: dict[int, str] = {}  # subtask -> member placing it now
    in_progress: dict[tuple[str, int], float] = {}
    fix_member: dict[int, str] = {}
    fixed_load = {HUMAN: 0.0, ROBOT: 0.0}
    for member, b in board.busy.items():
        if b.kind == PLACE:
            busy_place[b.subtask] = member
            dur = by_id[b.subtask].t_human if member == HUMAN else by_id[b.subtask].t_robot
        else:
            fix_member[b.subtask] = member
            dur = timing.fix_s
        rem = dur if b.remaining_s is None else max(0.0, float(b.remaining_s))
        in_progress[(b.kind, b.subtask)] = rem
        fixed_load[member] += rem
    for i in misplaced:
        if i not in fix_member:
            fixed_load[ROBOT] += timing.fix_s  # the robot returns wrong blocks (R3)

    # Eq. 4, a problem-dependent constraint: a correct assignment from the human is honoured (R4), never handed
    # back, so eq. 10's c_v acts on the robot's own allocation and assignments (R5) but not on these. Our reading
    # of 000: the robot rejects (R6) wrong assignments (V.C.4), leaders who gave the robot most of the work kept
    # that strategy in every task (V.C.2), and blue spots given to the robot were done by it "at the expense of
    # longer collaboration time" (V.B.3), which eq. 10's costs alone would hand back to the faster human. Without
    # it a leading human and the robot trade a spot back and forth (H2 / R6): measured on the scripted leader of
    # tests/planner, 331 R6 in one session with c_v = 5 s and still 50 with c_v = 60 s.
    honoured = {i for i in remaining if state[i] is S.ASSIGNED_ROBOT_CORRECT and i not in busy_place}
    for i in honoured:
        fixed_load[ROBOT] += by_id[i].t_robot

    prev_alloc = previous.allocation if previous is not None else {}
    items = []
    for i in remaining:
        if i in busy_place or i in honoured:
            continue
        pred = chain_predecessor(i)
        can_start = i not in misplaced and (pred is None or state[pred] is S.PLACED_CORRECT)
        st = by_id[i]
        items.append(OpenSubtask(i, st.t_human, st.t_robot, _allocated_by_board(state[i]) or prev_alloc.get(i),
                                    can_start))
    warm = {it.subtask: prev_alloc[it.subtask] for it in items if it.subtask in prev_alloc}
    warm = warm if len(warm) == len(items) else None

    exclude: list[dict[int, str]] = []
    alloc_res: AllocationResult | None = None
    sched: ScheduleResult | None = None
    nodes: tuple[ScheduledTask, ...] = ()
    alloc_s = sched_s = 0.0
    attempts = 0
    prev_seqs = previous.schedule.sequences if previous is not None and previous.schedule is not None else None
    robot_idle = ROBOT not in board.busy
    while attempts < params.max_allocation_attempts:
        attempts += 1
        alloc_res = solve_allocation(
            items, belief.p_follow, belief.p_error, params.allocation,
            human_fixed_load=fixed_load[HUMAN], robot_fixed_load=fixed_load[ROBOT],
            exclude=exclude, warm_start=warm,
        )
        alloc_s += alloc_res.solve_s
        if not alloc_res.feasible:
            break
        allocation = dict(alloc_res.allocation)
        allocation.update(busy_place)
        allocation.update({i: ROBOT for i in honoured})
        needs_assign = {
            i: allocation[i] == HUMAN and state[i] is not S.ASSIGNED_HUMAN and i not in busy_place for i in remaining
        }
        nodes = _tau_new(remaining, allocation, subtasks, timing, needs_assign, misplaced, in_progress, fix_member)
        sched = solve_schedule(nodes, robot_must_start=robot_idle, params=params.schedule, previous=prev_seqs)
        sched_s += sched.solve_s
        if sched.feasible:
            break
        exclude.append(dict(alloc_res.allocation))  # constraint 3 of eqs. 1-4
        sched = None
    allocation = dict(alloc_res.allocation) if alloc_res is not None and alloc_res.feasible else {}
    allocation.update(busy_place)
    allocation.update({i: ROBOT for i in honoured})

    zero_time = _zero_time_actions(state, allocation) + _assignments_now(sched)
    action = _next_action(board, state, sched)
    return PlanResult(
        action=action,
        zero_time_actions=zero_time,
        allocation=allocation,
        allocation_result=alloc_res,
        schedule=sched,
        tau_new=nodes,
        makespan=sched.makespan if sched is not None else float("inf"),
        proven_optimal=bool(sched is not None and sched.proven_optimal),
        allocation_optimal=bool(alloc_res is not None and alloc_res.proven_optimal),
        attempts=attempts,
        timings={"allocation_s": alloc_s, "schedule_s": sched_s, "total_s": time.perf_counter() - t0},
    )


def _tau_new(remaining, allocation, subtasks, timing, needs_assign, misplaced, in_progress,
             fix_member) -> tuple[ScheduledTask, ...]:
    nodes = build_tau_new(remaining, allocation, subtasks, timing, needs_assign=needs_assign,
                          misplaced=frozenset(misplaced), in_progress=in_progress)
    if not fix_member:
        return nodes
    # a fix the human is doing (H3) belongs to the human
    return tuple(
        ScheduledTask(nd.kind, nd.subtask, fix_member[nd.subtask], nd.duration, nd.preds, nd.in_progress)
        if nd.kind == FIX and nd.subtask in fix_member else nd
        for nd in nodes
    )


def _zero_time_actions(state: Mapping[int, SubtaskState], allocation: Mapping[int, str]) -> tuple[RobotAction, ...]:
    out = []
    for i in sorted(allocation):
        st = state[i]
        if st is S.ASSIGNED_ROBOT_INCORRECT:  # (a correct one is honoured: see plan)
            out.append(RobotAction(R6_REJECT, i, "the human assigned a wrong colour"))
        elif st is S.ASSIGNED_HUMAN and allocation[i] == ROBOT:
            out.append(RobotAction(R5_CANCEL, i, "reallocated to the robot"))
    return tuple(out)


def _assignments_now(sched: ScheduleResult | None) -> tuple[RobotAction, ...]:
    """The zero-time assignments (R2) the schedule starts now (Appendix B: allocating takes zero seconds)."""
    if sched is None:
        return ()
    now = sorted((e for e in sched.entries if _zero_time_assign(e)), key=lambda e: (e.start, e.subtask))
    return tuple(RobotAction(R2_ASSIGN, e.subtask, "assigned now (zero time)") for e in now)


def _zero_time_assign(e) -> bool:
    return e.member == ROBOT and e.kind == ASSIGN and e.start <= 1e-6 and e.finish - e.start <= 1e-9


def _next_action(board: BoardState, state, sched: ScheduleResult | None) -> RobotAction:
    """The robot's next action that takes time (the zero-time ones are in PlanResult.zero_time_actions)."""
    if ROBOT in board.busy:
        return RobotAction(WAIT, None, f"busy with {board.busy[ROBOT].kind} of subtask {board.busy[ROBOT].subtask}")
    if sched is None:
        return RobotAction(WAIT, None, "no schedule")
    mine = sorted((e for e in sched.entries if e.member == ROBOT and not _zero_time_assign(e)),
                  key=lambda e: (e.start, e.finish))
    if not mine:
        return RobotAction(WAIT, None, "nothing allocated to the robot")
    first = mine[0]
    if first.start > 1e-6:
        return RobotAction(WAIT, None, f"next robot subtask starts at {first.start:.1f} s")
    if first.kind == ASSIGN:
        return RobotAction(R2_ASSIGN, first.subtask)
    if first.kind == FIX:
        return RobotAction(R3_RETURN, first.subtask)
    if state[first.subtask] is S.ASSIGNED_ROBOT_CORRECT:
        return RobotAction(R4_PERFORM, first.subtask)
    return RobotAction(R1_SELECT, first.subtask)


def decide(
    board: BoardState,
    belief: BeliefState,
    observations: Sequence[tuple[FollowObs | str | None, ErrorObs | str | None]] = (),
    params: PlannerParams | None = None,
    previous: PlanResult | None = None,
) -> tuple[BeliefState, PlanResult]:
    """Algorithm 1 lines 6-12: update the belief with the new human observations, then plan."""
    params = params or PlannerParams()
    t0 = time.perf_counter()
    for follow, error in observations:
        belief = belief.observe(follow, error, params.belief)
    t_belief = time.perf_counter() - t0
    result = plan(board, belief, params, previous)
    result.timings["belief_s"] = t_belief
    result.timings["decision_s"] = time.perf_counter() - t0
    return belief, result
