"""The fetch/build world peer: the lab of 001 / 003 in SAPIEN physics as a member of the team
(``world.dispatch.peer``: it serves the bodies' skill interface, ``skill/<member>`` of the PR2 and the two humans'
avatars, and publishes every physical fact and the poses). A request is answered at once: accepted with the
expected duration, or refused with the reason (``check_request``).

World events (``protocols.events``, published as the world reports them): ``SkillDone`` / ``SkillFailed``
(subtask = "fetch3", the duration; the note says why it took longer than asked, the reason why it failed),
``StationEntered`` / ``StationLeft`` / ``StationQueued``, ``KitFetched`` / ``KitBuilt`` (with the build station),
``ZoneViolation`` (the zone, the two members, the depth in m).
"""
from __future__ import annotations

from typing import Mapping

import msgspec

from protocols.messages import Envelope, SkillRequest

from ..dispatch.peer import DispatchWorldPeer
from .durations import parse_subtask
from .lab import FetchBuildLab, load_fetchbuild_lab

SKILLS = ("fetch", "build")


class FetchBuildWorldSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    lab: str  # the scenario file of the lab (the team file gives it, e.g. deploy/scenarios/fetchbuild-lab.toml)
    robot: str = "robot"  # the member whose body is the simulated PR2
    humans: tuple[str, ...] = ("subject", "assistant")  # the members whose bodies are the avatars (the lab's order)
    state_every: float = 1.0  # simulated seconds between pose publications
    view_every: float = 0.2  # simulated seconds between the 3D view's frames (world.view; 0: none)


def check_request(req: SkillRequest, lab: FetchBuildLab, *, robot: str, humans: tuple[str, ...],
                  kit_state: Mapping[int, str], claimed: Mapping[int, str] = {}, busy: Mapping[str, str] = {},
                  sender: str | None = None) -> str:
    """Why the world refuses ``req`` ("" when it accepts it). ``kit_state``: kit -> at_station | carried |
    fetched | building | built; ``claimed``: kit -> the member whose accepted or running skill moves it;
    ``busy``: member -> what it is doing; ``sender``: who asked (a member moves only its own body)."""
    member = req.member
    if member != robot and member not in humans:
        return f"{member!r} has no body in this world (bodies: {', '.join((robot, *humans))})"
    if sender is not None and sender != member:
        return f"{sender!r} cannot move {member!r}'s body"
    if req.skill not in SKILLS:
        return f"the fetch/build world has no skill {req.skill!r}; it has {', '.join(SKILLS)}"
    if member == robot and req.skill != "fetch":
        return f"{member} is the PR2: it only fetches"
    try:
        kind, kit = parse_subtask(req.subtask)
    except ValueError as e:
        return str(e)
    if kind != req.skill:
        return f"a {req.skill} cannot do subtask {req.subtask!r}"
    if kit not in lab.kits:
        return f"no kit {kit} in lab {lab.name!r} (kits {lab.kits[0]}..{lab.kits[-1]})"
    if req.target is not None:
        if kind == "fetch" and req.target != lab.station_of(kit).name:
            return f"kit {kit} lies at {lab.station_of(kit).name}, not at {req.target!r}"
        if kind == "build" and req.target not in {s.name for s in lab.build_stations}:
            return f"no build station {req.target!r} (build stations: {', '.join(s.name for s in lab.build_stations)})"
    if kind == "build" and req.seconds is None:
        return "a build needs seconds: how long the member means to take"
    if member in busy:
        return f"{member} is busy with {busy[member]}"
    if kit in claimed:
        return f"kit {kit} is already being moved by {claimed[kit]}"
    state = kit_state[kit]
    if kind == "fetch" and state != "at_station":
        return f"kit {kit} is already fetched (it is {state.replace('_', ' ')})"
    if kind == "build":
        if state == "at_station":
            return f"kit {kit} is not fetched yet: build{kit} needs fetch{kit} first"
        if state == "carried":
            return f"kit {kit} is still being fetched"
        if state in ("building", "built"):
            return f"kit {kit} is already {state}"
    return ""


class FetchBuildWorldPeer(DispatchWorldPeer):
    kind, settings_type = "fetchbuild-world", FetchBuildWorldSettings
    wing = ("fetch/build", load_fetchbuild_lab, "world.fetchbuild.world:FetchBuildWorld")

    def bodies(self) -> dict:
        return {"robot": self.params.robot, "humans": tuple(self.params.humans)}

    # ---- requests ----------------------------------------------------------------------------------------------
    def _claims(self) -> tuple[dict[int, str], dict[str, str]]:
        claimed = dict(self.world.kit_reservations())
        busy = {m: f"{h.subtask}" for m in self.world.members() if (h := self.world.running(m)) is not None}
        for req, _ in self.queued:
            claimed[parse_subtask(req.subtask)[1]] = req.member
            busy[req.member] = f"{req.subtask} (starting)"
        return claimed, busy

    def check(self, env: Envelope, req: SkillRequest) -> str:
        claimed, busy = self._claims()
        p = self.params
        reason = check_request(req, self.lab, robot=p.robot, humans=tuple(p.humans), kit_state=self.world.kit_state(),
                               claimed=claimed, busy=busy, sender=env.sender)
        return reason

    def expected(self, req: SkillRequest) -> float:
        kind, kit = parse_subtask(req.subtask)
        if req.member == self.params.robot:
            return self.world.robot_fetch_seconds(kit)
        least = self.world.human_min_seconds(req.member, kind, kit)
        if req.seconds is None:
            return least + self.lab.human.inspection_s
        return max(float(req.seconds), least)

    def start(self, req: SkillRequest):
        kind, kit = parse_subtask(req.subtask)
        if kind == "fetch":
            handle = self.world.fetch(req.member, kit, req.seconds, request=req.id)
        else:  # a refusal comes back as a SkillFailed naming the request
            handle = self.world.build(req.member, kit, req.seconds, req.target, request=req.id)
        return None if handle.done else handle

