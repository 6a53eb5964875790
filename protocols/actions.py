"""The action sets of Table II (000): H1-H6 and R1-R6.

The two members have the same six actions, so each action is one Struct with an
``actor`` (human or robot); its Table II ``code`` is a field, filled in from the
class and the actor, and checked when decoded.
"""
from __future__ import annotations

import enum
from typing import Annotated, ClassVar, Literal

import msgspec
from msgspec.structs import force_setattr

Color = Literal["orange", "pink", "green", "blue"]
COLORS: tuple[str, ...] = ("orange", "pink", "green", "blue")

Role = Literal["human", "robot"]
SubtaskId = Annotated[int, msgspec.Meta(ge=1, le=10_000)]
BlockId = Annotated[str, msgspec.Meta(min_length=1, max_length=64)]


class ActionCode(str, enum.Enum):
    H1 = "H1"  # selecting a task for themselves
    H2 = "H2"  # assigning a task to the robot
    H3 = "H3"  # returning a block from the shared workspace
    H4 = "H4"  # performing a task assigned by the robot
    H5 = "H5"  # canceling a task assigned to the robot
    H6 = "H6"  # rejecting a task assigned by the robot (Remark: H4 then H3, not physically)
    R1 = "R1"  # selecting a task for itself
    R2 = "R2"  # assigning a task to the human
    R3 = "R3"  # returning a wrong block from the shared workspace
    R4 = "R4"  # performing a correct task assigned by the human
    R5 = "R5"  # canceling a task assigned to the human
    R6 = "R6"  # rejecting a task assigned by the human

    @property
    def actor(self) -> Role:
        return "human" if self.value[0] == "H" else "robot"

    @property
    def number(self) -> int:
        return int(self.value[1])


class _Action(msgspec.Struct, frozen=True, tag_field="kind", kw_only=True):
    """Base of the Table II actions: who acts, on which subtask (a spot), and the code."""

    actor: Role
    subtask: SubtaskId
    code: ActionCode | None = None

    number: ClassVar[int]  # the Table II row of the action
    physical: ClassVar[bool]  # does the action take physical work (a block moved)?

    def __post_init__(self) -> None:
        expected = ActionCode(f"{'H' if self.actor == 'human' else 'R'}{type(self).number}")
        if self.code is None:
            force_setattr(self, "code", expected)
        elif self.code != expected:
            raise ValueError(
                f"code {self.code.value} does not match {type(self).__name__} by the {self.actor} "
                f"(expected {expected.value})"
            )

    @property
    def partner(self) -> Role:
        return "robot" if self.actor == "human" else "human"


class SelectTask(_Action, frozen=True, tag="select_task"):
    """H1 / R1: the member takes a subtask for themselves and places a block of ``color``."""

    number = 1
    physical = True
    color: Color
    block: BlockId | None = None


class AssignTask(_Action, frozen=True, tag="assign_task"):
    """H2 / R2: the member assigns a subtask, with a block color, to the other member."""

    number = 2
    physical = False
    color: Color


class ReturnBlock(_Action, frozen=True, tag="return_block"):
    """H3 / R3: the member removes the block on a spot (the robot returns it by conveyor)."""

    number = 3
    physical = True
    block: BlockId | None = None


class PerformAssigned(_Action, frozen=True, tag="perform_assigned"):
    """H4 / R4: the member performs the subtask the other member assigned to them."""

    number = 4
    physical = True
    color: Color
    block: BlockId | None = None


class CancelAssignment(_Action, frozen=True, tag="cancel_assignment"):
    """H5 / R5: the member takes back a subtask they had assigned to the other member."""

    number = 5
    physical = False


class RejectAssignment(_Action, frozen=True, tag="reject_assignment"):
    """H6 / R6: the member refuses a subtask the other member assigned to them.

    For the human this is, by the Remark of IV.A.3, H4 then H3 on the tablet only.
    """

    number = 6
    physical = False


TeamAction = SelectTask | AssignTask | ReturnBlock | PerformAssigned | CancelAssignment | RejectAssignment
ACTION_TYPES: tuple[type, ...] = (
    SelectTask, AssignTask, ReturnBlock, PerformAssigned, CancelAssignment, RejectAssignment,
)
ACTION_BY_NUMBER: dict[int, type] = {t.number: t for t in ACTION_TYPES}

DESCRIPTIONS: dict[ActionCode, str] = {
    ActionCode.H1: "Selecting a task for themselves",
    ActionCode.H2: "Assigning a task to the robot",
    ActionCode.H3: "Returning a block from the shared workspace",
    ActionCode.H4: "Performing a task assigned by the robot",
    ActionCode.H5: "Canceling a task assigned to the robot",
    ActionCode.H6: "Rejecting a task assigned by the robot",
    ActionCode.R1: "Selecting a task for itself",
    ActionCode.R2: "Assigning a task to the human",
    ActionCode.R3: "Returning a wrong block from the shared workspace",
    ActionCode.R4: "Performing a correct task assigned by the human",
    ActionCode.R5: "Canceling a task assigned to the human",
    ActionCode.R6: "Rejecting a task assigned by the human",
}


def make_action(code: ActionCode | str, subtask: int, **fields) -> TeamAction:
    """Build the action of a Table II code, e.g. ``make_action("H2", 7, color="pink")``."""
    code = ActionCode(code)
    return ACTION_BY_NUMBER[code.number](actor=code.actor, subtask=subtask, code=code, **fields)
