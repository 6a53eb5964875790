"""Every message mixteam puts on the wire, and the envelope that carries it.

A body is one of the tagged Structs below (its tag is the ``kind`` field);
the envelope adds schema version, team, sender, sequence number and simulation
time. The schema is what ``mixteam protocol schema`` writes out.
"""
from __future__ import annotations

from typing import Annotated, Any, Literal

import msgspec

from .actions import (
    AssignTask, CancelAssignment, PerformAssigned, RejectAssignment, ReturnBlock, Role, SelectTask, TeamAction,
)
from .subtask import TaskBoard

from .base import Name, Seconds, Share, SubtaskRef, _Body
from .events import WORLD_EVENT_TYPES, WorldEvent
from .view import ViewFrames, ViewModel

SCHEMA_VERSION = 1


# --- planner to members ----------------------------------------------------
class Command(_Body, frozen=True, tag="command"):
    """The planner asks a member (the robot) to carry out its next Table II action."""

    member: Name
    action: TeamAction


class Rejection(_Body, frozen=True, tag="rejection"):
    """An action, or any message, was refused; nothing changed. ``reason`` says why."""

    of_sender: str
    of_seq: int
    of_kind: str
    reason: str


class Dispatch(_Body, frozen=True, tag="dispatch"):
    """IV.F of 003: the planner tells a member to start a subtask within a start window."""

    member: Name
    subtask: SubtaskRef
    earliest_start: Seconds
    latest_start: Seconds
    expected_finish: Seconds | None = None


# --- members to planner ------------------------------------------------------
class AckStart(_Body, frozen=True, tag="ack_start"):
    """A member has started a subtask (dispatched, or a physical Table II action)."""

    member: Name
    subtask: SubtaskRef


class AckFinish(_Body, frozen=True, tag="ack_finish"):
    """A member has finished a subtask; ``ok`` is false if it gave up or failed."""

    member: Name
    subtask: SubtaskRef
    ok: bool = True
    detail: str = ""


# --- what the planner publishes ------------------------------------------------
class ScheduledSubtask(msgspec.Struct, frozen=True):
    subtask: SubtaskRef
    member: Name
    start: Seconds
    finish: Seconds
    label: str = ""


class Schedule(_Body, frozen=True, tag="schedule"):
    """The current schedule: every subtask with its member, start and finish."""

    entries: tuple[ScheduledSubtask, ...]
    makespan: Seconds
    proven_optimal: bool = False
    solve_ms: Seconds = 0.0
    method: str = ""  # what produced it (kitting: "branch and bound", "HiGHS MILP", ...; see the planner)


class Belief(_Body, frozen=True, tag="belief"):
    """The planner's belief over alpha_f (following preference) and alpha_e (error-proneness) on W."""

    grid: tuple[Share, ...]
    following: tuple[Share, ...]
    error: tuple[Share, ...]
    mean_following: Share
    mean_error: Share


# --- the world: skills and physical facts ---------------------------------------------
SkillName = Literal["pick_and_place", "return_block", "place", "remove", "navigate", "fetch", "build"]


class SkillRequest(_Body, frozen=True, tag="skill_request"):
    """A member asks its embodiment (the world's simulated body, or a real robot's driver) to act.
    Sent as a query on ``skill/<member>``; the reply is a SkillReply, the end a SkillDone or SkillFailed world
    event that names the request's ``id``: every accepted request ends in exactly one of the two."""

    member: Name
    skill: SkillName
    id: Annotated[int, msgspec.Meta(ge=0)] = 0  # the member's number for this request (unique in its life)
    subtask: SubtaskRef | None = None  # the spot (kitting) or the subtask id (fetch/build: "fetch3", "build3")
    color: str | None = None  # the block color to fetch
    target: str | None = None  # a named place, for navigate; the station, for fetch and build
    seconds: Seconds | None = None  # how long the member means to take (a human body fills it with motion and work)


class SkillCancel(_Body, frozen=True, tag="skill_cancel"):
    """A member gives up on its request ``id`` (a query on ``skill/<member>``). The world stops the skill where
    physics has it (a block stays where it is) and confirms with the skill's SkillFailed, reason "cancelled";
    the reply says whether there was anything to cancel. The member acts again only after the confirmation
    (or a reply that the world never had the request), so its view never disagrees with the world's."""

    member: Name
    id: Annotated[int, msgspec.Meta(ge=0)]


class SkillReply(_Body, frozen=True, tag="skill_reply"):
    accepted: bool
    reason: str = ""
    expected_duration: Seconds = 0.0
    id: int = 0  # the request (or cancel) this answers
    known: bool = True  # for a cancel: False when the world never accepted that request (nothing will come)


class Pose(msgspec.Struct, frozen=True, array_like=True):
    name: str
    x: float
    y: float
    z: float
    yaw: float = 0.0


class WorldState(_Body, frozen=True, tag="world_state"):
    """Poses of the bodies that move (robot base, avatar, carried and placed blocks) and the light."""

    poses: tuple[Pose, ...]
    light: bool = False
    spots: tuple[str | None, ...] = ()  # the color lying on each spot, read from physics


# --- decision authority and situation awareness (the fetch/build team, 001 sections 3.1 / 5.1, 003 III.A) ---
AuthorityMode = Literal["manual", "semi", "autonomous"]  # who allocates the work (001 5.1, 003 III.A)
AUTHORITY_MODES: tuple[str, ...] = AuthorityMode.__args__  # type: ignore[attr-defined]
AllocationMode = Literal["manual", "semi", "preference"]
TaskKind = Literal["fetch", "build"]


class MemberDurations(msgspec.Struct, frozen=True, array_like=True):
    """What a member is expected to take for one subtask (the training-round time): [member, seconds]."""

    member: Name
    expected: Seconds


class AllocationItem(msgspec.Struct, frozen=True):
    """One subtask the participant may allocate, with the kind (fetch/build) and every capable member's time."""

    subtask: SubtaskRef
    kind: str = ""
    durations: tuple[MemberDurations, ...] = ()


class AllocationRequest(_Body, frozen=True, tag="allocation_request"):
    """The planner asks the participant (on ``command/<participant>``) to allocate work.

    manual: a member for every subtask; semi: the subtasks the participant will do themselves (the
    planner allocates the rest); preference: only whether they prefer to fetch or to build (the
    preference settings of 001 section 5.2). ``note`` says why a request is repeated (the reason an
    earlier allocation was rejected)."""

    member: Name
    mode: AllocationMode
    items: tuple[AllocationItem, ...] = ()
    members: tuple[Name, ...] = ()
    attempt: Annotated[int, msgspec.Meta(ge=0)] = 0
    note: str = ""


class AllocationChoice(_Body, frozen=True, tag="allocation_choice"):
    """The participant's answer (on ``action/<participant>``), sent after the decision time it took.

    ``assignments`` maps subtask -> member (manual: all of them; semi: the participant's own picks,
    each mapped to the participant; preference: empty). ``prefers``: the kind of work preferred."""

    member: Name
    mode: AllocationMode
    assignments: dict[str, Name] = {}
    prefers: TaskKind | None = None
    decision_seconds: Seconds = 0.0
    attempt: Annotated[int, msgspec.Meta(ge=0)] = 0


SagatQuestion = Literal[1, 5, 9, 13, 17]
# The subjective statements of 001 Table 1, each paired with the objective question before it (2-4 with 1, ...),
# answered on a five-point Likert format (001 section 3.1.3): 1 strongly disagree ... 5 strongly agree.
SagatStatement = Literal[2, 3, 4, 6, 7, 8, 10, 11, 12, 14, 15, 16, 18, 19, 20]
LIKERT_STATEMENTS: tuple[int, ...] = (2, 3, 4, 6, 7, 8, 10, 11, 12, 14, 15, 16, 18, 19, 20)


class SagatFreeze(_Body, frozen=True, tag="sagat_freeze"):
    """SAGAT (001 section 3.1.3): the session is frozen at ``at``, the participant's displays of the team's
    state are blanked, and the participant answers Table 1 about the team's state at that time: the objective
    ``questions`` (1 current task, 5 last completed task, 9 completed tasks, 13 future tasks, 17 who would do
    the remaining tasks if the robot were no longer available) and the Likert ``statements`` paired with them
    (2-4, 6-8, 10-12, 14-16, 18-20). Sent on ``command/<participant>``."""

    member: Name
    at: Seconds
    questions: tuple[SagatQuestion, ...] = (1, 5, 9, 13, 17)
    members: tuple[Name, ...] = ()
    statements: tuple[SagatStatement, ...] = (2, 3, 4, 6, 7, 8, 10, 11, 12, 14, 15, 16, 18, 19, 20)


class SagatResponse(msgspec.Struct, frozen=True):
    """The set of tasks the participant reports for one team member for one question."""

    question: SagatQuestion
    agent: Name
    tasks: tuple[str, ...] = ()


class SagatRating(msgspec.Struct, frozen=True):
    """The participant's rating of one Likert statement of 001 Table 1: ``value`` 1 strongly disagree,
    2 weakly disagree, 3 neutral, 4 weakly agree, 5 strongly agree. Not part of the SA score (eqs. 1-2)."""

    question: SagatStatement
    value: Annotated[int, msgspec.Meta(ge=1, le=5)]


class SagatAnswer(_Body, frozen=True, tag="sagat_answer"):
    """The participant's answers to a SagatFreeze (on ``action/<participant>``): the task sets of the
    objective questions (``responses``) and the ratings of the Likert statements (``ratings``, one per
    statement at most)."""

    member: Name
    at: Seconds
    responses: tuple[SagatResponse, ...] = ()
    ratings: tuple[SagatRating, ...] = ()


# --- time --------------------------------------------------------------------
ClockMode = Literal["realtime", "fast", "lockstep"]


class Sent(msgspec.Struct, frozen=True, array_like=True):
    """One message a member published during a tick: [sender, key, seq]."""

    sender: str
    key: str
    seq: Annotated[int, msgspec.Meta(ge=0)]


class Tick(_Body, frozen=True, tag="tick"):
    """Simulation time advanced to ``time``; in lockstep every simulated member acknowledges it.

    ``expect`` lists what the members published during the previous tick: a member
    acts on this tick only once it holds every one of those on keys it listens to,
    so no transport reordering can change a lockstep run. ``alive``: the members up
    as the clock's owner sees them (lockstep: the launcher's liveliness view; a
    lockstep member takes every join and leave from here, at the tick it came with,
    so the tick a failure is acted on does not depend on the network); None: not said."""

    tick: Annotated[int, msgspec.Meta(ge=0)]
    time: Seconds
    dt: Annotated[float, msgspec.Meta(gt=0.0)]
    mode: ClockMode
    expect: tuple[Sent, ...] = ()
    alive: tuple[str, ...] | None = None


class TickAck(_Body, frozen=True, tag="tick_ack"):
    """The member has done all its work for ``tick``; ``sent`` is what it published meanwhile."""

    tick: Annotated[int, msgspec.Meta(ge=0)]
    sent: tuple[Sent, ...] = ()


# --- session control -------------------------------------------------------------
class SessionEnd(_Body, frozen=True, tag="session_end"):
    """The session is over; ``figures`` are the scenario's own results (makespan, ...)."""

    reason: str
    figures: dict[str, float] = {}
    details: dict[str, Any] = {}  # the scenario's outcome beyond numbers (who placed what, each mistake)


class Fault(_Body, frozen=True, tag="fault"):
    """An injected failure for a member (the fault plan of a team file)."""

    member: Name
    fault: Literal["fail_task", "kill", "overrun"]  # overrun: the member's next subtask runs past its upper bound
    detail: str = ""


class EmergencyStop(_Body, frozen=True, tag="estop"):
    """Engaged: every robot's motion stops (the world holds its drives within one physics step, a moving base
    brakes at its deceleration limit), no new skill starts, the planner dispatches nothing and marks what ran
    as paused. Released: the paused skills go on from where physics left them and the planner replans."""

    engaged: bool
    reason: str = ""


class Probe(_Body, frozen=True, tag="probe"):
    """A timing probe (the protocol benchmark): echoed back unchanged."""

    n: Annotated[int, msgspec.Meta(ge=0)]
    action: TeamAction


Body = (
    SelectTask | AssignTask | ReturnBlock | PerformAssigned | CancelAssignment | RejectAssignment
    | TaskBoard | Command | Rejection | Dispatch | AckStart | AckFinish | Schedule | Belief
    | Tick | TickAck | SessionEnd | Fault | EmergencyStop | Probe | SkillRequest | SkillCancel | SkillReply | WorldEvent | WorldState
    | ViewModel | ViewFrames
    | AllocationRequest | AllocationChoice | SagatFreeze | SagatAnswer
)
BODY_TYPES: tuple[type, ...] = Body.__args__  # type: ignore[attr-defined]
KINDS: dict[str, type] = {msgspec.inspect.type_info(t).tag: t for t in BODY_TYPES}


class Envelope(msgspec.Struct, frozen=True):
    """One message on the wire: MessagePack of this Struct."""

    v: Literal[1]  # SCHEMA_VERSION
    team: Name
    sender: Name
    seq: Annotated[int, msgspec.Meta(ge=0)]
    time: Seconds
    body: Body

    @property
    def kind(self) -> str:
        return type(self.body).__struct_config__.tag  # type: ignore[return-value]


__all__ = [
    "SCHEMA_VERSION", "Envelope", "Body", "BODY_TYPES", "KINDS", "Command", "Rejection", "Dispatch",
    "AckStart", "AckFinish", "ScheduledSubtask", "Schedule", "Belief", "Tick", "TickAck", "SessionEnd",
    "Fault", "EmergencyStop", "Probe", "Sent", "SkillRequest", "SkillCancel", "SkillReply", "WorldEvent", "WORLD_EVENT_TYPES",
    "WorldState", "Pose", "ViewModel", "ViewFrames", "TaskBoard", "TeamAction", "Role", "ClockMode",
    "AuthorityMode", "AUTHORITY_MODES", "AllocationRequest", "AllocationChoice", "AllocationItem", "MemberDurations", "SagatFreeze", "SagatAnswer",
    "SagatResponse", "SagatRating", "LIKERT_STATEMENTS",
]
