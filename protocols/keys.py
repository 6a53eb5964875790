"""The key-expression scheme: the only place that builds key strings.

Every key of a team lives under ``mixteam/<team>/``. Member names and team
names are single chunks (no ``/``, ``*``, ``$``, ``?`` or ``#``), so that a key
never matches more than its author meant.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

ROOT = "mixteam"
_CHUNK = re.compile(r"^[A-Za-z0-9_.\-]+$")


def check_name(name: str, what: str = "name") -> str:
    """Return ``name`` if it is a valid single key chunk, else raise ValueError."""
    if not isinstance(name, str) or not _CHUNK.match(name):
        raise ValueError(
            f"invalid {what} {name!r}: use letters, digits, '_', '-' or '.' only"
        )
    return name


@dataclass(frozen=True)
class TeamKeys:
    """All key expressions of one team."""

    team: str

    def __post_init__(self) -> None:
        check_name(self.team, "team name")

    @property
    def prefix(self) -> str:
        return f"{ROOT}/{self.team}"

    # --- member-scoped keys -------------------------------------------------
    def action(self, member: str) -> str:
        """Actions a member takes (Table II, dispatch acknowledgements)."""
        return f"{self.prefix}/action/{check_name(member, 'member name')}"

    def command(self, member: str) -> str:
        """What the planner asks of a member (commands, dispatch, rejections)."""
        return f"{self.prefix}/command/{check_name(member, 'member name')}"

    def skill(self, member: str) -> str:
        """Embodiment requests served by the world for a simulated member."""
        return f"{self.prefix}/skill/{check_name(member, 'member name')}"

    def alive(self, member: str) -> str:
        """Liveliness token of a member."""
        return f"{self.prefix}/alive/{check_name(member, 'member name')}"

    def fault(self, member: str) -> str:
        """Fault injections addressed to a member."""
        return f"{self.prefix}/fault/{check_name(member, 'member name')}"

    def audit(self, member: str) -> str:
        """A peer's reports of the messages it dropped (who sent them and why), for the recording."""
        return f"{self.prefix}/audit/{check_name(member, 'member name')}"

    def tick_ack(self, member: str) -> str:
        """A member's acknowledgement of a lockstep tick."""
        return f"{self.prefix}/clock/ack/{check_name(member, 'member name')}"

    # --- team-wide keys -----------------------------------------------------
    @property
    def board(self) -> str:
        return f"{self.prefix}/board"

    @property
    def schedule(self) -> str:
        return f"{self.prefix}/schedule"

    @property
    def belief(self) -> str:
        return f"{self.prefix}/belief"

    @property
    def world_state(self) -> str:
        return f"{self.prefix}/world/state"

    @property
    def world_event(self) -> str:
        return f"{self.prefix}/world/event"

    @property
    def view_model(self) -> str:
        """The lab's bodies and zones for a 3D viewer (``protocols.view``)."""
        return f"{self.prefix}/view/model"

    @property
    def view_frames(self) -> str:
        """The bodies' poses sampled within each tick, for a 3D viewer."""
        return f"{self.prefix}/view/frames"

    @property
    def clock(self) -> str:
        return f"{self.prefix}/clock/tick"

    @property
    def session(self) -> str:
        """Session control: the end of a session and its figures."""
        return f"{self.prefix}/session"

    @property
    def estop(self) -> str:
        return f"{self.prefix}/estop"

    # --- wildcards ----------------------------------------------------------
    @property
    def everything(self) -> str:
        return f"{self.prefix}/**"

    @property
    def all_actions(self) -> str:
        return f"{self.prefix}/action/*"

    @property
    def all_alive(self) -> str:
        return f"{self.prefix}/alive/*"

    @property
    def all_tick_acks(self) -> str:
        return f"{self.prefix}/clock/ack/*"

    def member_of(self, key: str) -> str | None:
        """The member chunk of a member-scoped key (``.../action/<member>``), else None."""
        parts = str(key).split("/")
        if len(parts) >= 4 and parts[0] == ROOT and parts[1] == self.team:
            if parts[2] in ("action", "command", "skill", "alive", "fault", "audit"):
                return parts[3]
            if parts[2:4] == ["clock", "ack"] and len(parts) == 5:
                return parts[4]
        return None


# Who publishes and who listens on each key: the protocol document is written from this.
KEY_TABLE: list[tuple[str, str, str, str]] = [
    ("action/<member>", "the member (human proxy, tablet, robot agent)",
     "planner, recorder", "Table II actions (H1-H6, R1-R6), dispatch acknowledgements (AckStart, AckFinish), "
     "the participant's AllocationChoice and SagatAnswer (fetch/build team)"),
    ("command/<member>", "planner", "that member, recorder",
     "Commands (the robot's next action), Dispatch (start a subtask within a window), Rejection of an action, "
     "AllocationRequest and SagatFreeze to the participant (fetch/build team)"),
    ("board", "planner (the only writer)", "every member, recorder", "TaskBoard: the Fig. 6 state of every subtask and who is busy with what"),
    ("schedule", "planner", "members, recorder", "Schedule: every subtask's member, start and finish"),
    ("belief", "planner", "recorder, dashboards", "Belief over following preference and error-proneness"),
    ("world/state", "world", "members, recorder", "WorldState: poses of what moves, and the light"),
    ("world/event", "world", "planner, members, recorder",
     "the world events, one kind each: skill_done / skill_failed (a skill's end), zone_violation, block_picked, "
     "block_placed, block_stored, block_on_conveyor, block_delivered, light_changed (kitting), station_entered, "
     "station_left, station_queued, kit_fetched, kit_built (fetch/build)"),
    ("view/model", "world", "3D viewers, recorder",
     "ViewModel: every body's collision shapes, the robots' joints, the separation zones (once, and with each keyframe)"),
    ("view/frames", "world", "3D viewers, recorder",
     "ViewFrames: the poses sampled within a tick (moved bodies, joint values, zone states, the light, paths ahead)"),
    ("skill/<member>", "the member (query)", "world, or a real robot's driver (queryable)",
     "SkillRequest (pick_and_place, return_block, place, remove, navigate; fetch, build) with the member's request id, "
     "answered by a SkillReply; its end comes as skill_done or skill_failed on world/event naming that id; "
     "SkillCancel(id) stops it where physics has it, confirmed by its skill_failed (reason 'cancelled')"),
    ("clock/tick", "world (on the wall clock: a tick once its physics reached that time), else the launcher",
     "every peer", "Tick: simulation time"),
    ("clock/ack/<member>", "each simulated member", "clock owner", "TickAck: the member has done all its work for a tick (lockstep)"),
    ("session", "any peer that decides the session is over", "launcher, recorder", "SessionEnd: the outcome and the scenario's figures"),
    ("fault/<member>", "launcher (fault plan), experimenter", "that member", "Fault: an injected failure"),
    ("estop", "experimenter, safety monitor", "every member", "EmergencyStop"),
    ("alive/<member>", "each member (liveliness token)", "launcher, planner, recorder", "the member is up; its DELETE means it is gone"),
    ("audit/<member>", "each peer, about itself", "recorder", "Dropped: a message the peer refused (its key, claimed sender and why)"),
]

# --- who may do what: the access-control table ---------------------------------------------------
# Roles, by what a peer is (deploy maps a team file's peer kinds onto them):
ROLES: dict[str, str] = {
    "member": "a team member that acts: a human proxy, a tablet, a robot agent",
    "planner": "the planner peer (the single writer of the board)",
    "world": "the world peer (physics, the skills of simulated bodies)",
    "recorder": "the recorder peer",
    "clock": "the launcher's clock (sender 'clock'): lockstep, a team without a world, and tick 0",
    "experimenter": "the launcher and the experimenter's console (sender 'launcher')",
    "safety": "a safety monitor",
}
PEERS = frozenset({"member", "planner", "world", "recorder", "safety"})  # roles that run a mixteam peer
EVERYONE = frozenset(ROLES)


@dataclass(frozen=True)
class KeyRule:
    """Who may publish and who may listen on one key of ``KEY_TABLE``.

    ``own``: the key names a member (``<member>``) and a publisher may use it only with
    its own name (``action/<me>``); a listener of an ``own_listen`` key hears only its own."""

    key: str
    publishers: frozenset[str]
    listeners: frozenset[str]
    message: str = "put"  # put | query (publishers ask, listeners answer) | token (liveliness)
    own: bool = False
    own_listen: bool = False

    @property
    def control(self) -> bool:
        """Published by a few roles only: a peer checks the sender's role (a second line to the ACL)."""
        return not self.own


KEY_RULES: tuple[KeyRule, ...] = (
    KeyRule("action/<member>", frozenset({"member"}), frozenset({"planner", "recorder", "member"}), own=True),
    KeyRule("command/<member>", frozenset({"planner"}), frozenset({"member", "recorder"}), own_listen=True),
    KeyRule("board", frozenset({"planner"}), EVERYONE),
    KeyRule("schedule", frozenset({"planner"}), EVERYONE),
    KeyRule("belief", frozenset({"planner"}), EVERYONE),
    KeyRule("world/state", frozenset({"world"}), EVERYONE),
    KeyRule("world/event", frozenset({"world"}), EVERYONE),
    KeyRule("view/model", frozenset({"world"}), EVERYONE),
    KeyRule("view/frames", frozenset({"world"}), EVERYONE),
    KeyRule("skill/<member>", frozenset({"member"}), frozenset({"world"}), message="query", own=True),
    KeyRule("clock/tick", frozenset({"clock", "world"}), EVERYONE),  # the world owns time once it runs
    # heard by the clock's owner: the launcher in lockstep, the world on a fast clock (it paces the members)
    KeyRule("clock/ack/<member>", frozenset({"member", "planner", "world"}), frozenset({"clock", "world", "recorder"}),
            own=True),
    # The planner ends a session it completed (SessionEnd with the figures); the experimenter ends any.
    KeyRule("session", frozenset({"planner", "experimenter"}), EVERYONE),
    KeyRule("fault/<member>", frozenset({"experimenter"}), frozenset({"member", "planner", "world", "recorder"}),
            own_listen=True),
    KeyRule("estop", frozenset({"experimenter", "safety"}), EVERYONE),
    KeyRule("alive/<member>", PEERS, EVERYONE, message="token", own=True),
    KeyRule("audit/<member>", PEERS, frozenset({"recorder", "experimenter"}), own=True),
)


def rule_for(keys: TeamKeys, key: str) -> tuple[KeyRule, str | None] | None:
    """The rule of a concrete key of ``keys``'s team and the member it names, or None (not a team key)."""
    parts = str(key).split("/")
    if len(parts) < 3 or parts[0] != ROOT or parts[1] != keys.team:
        return None
    rest = parts[2:]
    for rule in KEY_RULES:
        pattern = rule.key.split("/")
        if len(pattern) != len(rest):
            continue
        member = None
        for p, r in zip(pattern, rest):
            if p == "<member>":
                member = r
            elif p != r:
                break
        else:
            return rule, member
    return None
